#!/usr/bin/env python3
"""Set up and run KDMR Tuner with nothing but Python 3.11+.

    python3 dev.py serve [kdmr serve options]   # venv + install, then start API and dashboard
    python3 dev.py test [pytest options]        # venv + install (+ Chromium), then every test

The virtual environment lives in ``.venv``; it is (re)installed when pyproject.toml changes.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
STAMP = VENV / ".kdmr-installed"


def _run(*cmd: str | Path, **kwargs: object) -> None:
    print("+", " ".join(map(str, cmd)), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, cwd=ROOT, **kwargs)  # type: ignore[arg-type]


def ensure_venv() -> None:
    """Create .venv and install the project with its test extras when needed."""
    if sys.version_info < (3, 11):  # noqa: UP036 - this script runs before the venv exists
        sys.exit("KDMR Tuner needs Python 3.11 or newer")
    wanted = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == wanted:
        return
    if not (BIN / "python").exists():
        _run(sys.executable, "-m", "venv", VENV)
    _run(BIN / "python", "-m", "pip", "install", "--quiet", "--upgrade", "pip")
    _run(BIN / "python", "-m", "pip", "install", "--quiet", "-e", ".[test]")
    STAMP.write_text(wanted)


def ensure_chromium() -> None:
    """Install Debian's chromium for the browser tests if it is missing and we may."""
    if shutil.which("chromium") or Path("/usr/bin/chromium").exists():
        return
    if shutil.which("apt-get") and os.geteuid() == 0:
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        _run("apt-get", "update", env=env)
        _run("apt-get", "install", "-y", "--no-install-recommends", "chromium", env=env)
    else:
        print("! Debian's chromium is missing: the browser tests will fail "
              "(apt-get install chromium)", file=sys.stderr)


def main(argv: list[str]) -> int:
    """Dispatch ``serve`` or ``test``."""
    if not argv or argv[0] not in {"serve", "test"}:
        print(__doc__)
        return 2
    ensure_venv()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    if argv[0] == "serve":
        return subprocess.call([str(BIN / "kdmr"), "serve", *argv[1:]], cwd=ROOT, env=env)
    ensure_chromium()
    return subprocess.call([str(BIN / "python"), "-m", "pytest", *argv[1:]], cwd=ROOT, env=env)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
