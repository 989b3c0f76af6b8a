#!/usr/bin/env python3
"""Set up and run KDMR Tuner with nothing but Python 3.11+.

    python3 dev.py serve [kdmr serve options]   # venv + install, then start API and dashboard
    python3 dev.py test [pytest options]        # venv + install (+ chromium, nginx), all tests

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


#: Debian packages the tests drive: the browser tests' Chromium, the proxy tests' nginx.
SYSTEM_TOOLS = {"chromium": "/usr/bin/chromium", "nginx": "/usr/sbin/nginx"}


def ensure_system_tools() -> None:
    """Install the Debian packages of :data:`SYSTEM_TOOLS` that are missing, when we may."""
    missing = [name for name, path in SYSTEM_TOOLS.items()
               if not (shutil.which(name) or Path(path).exists())]
    if not missing:
        return
    if shutil.which("apt-get") and os.geteuid() == 0:
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        _run("apt-get", "update", env=env)
        _run("apt-get", "install", "-y", "--no-install-recommends", *missing, env=env)
    else:
        print(f"! Debian's {' and '.join(missing)} missing: the tests that drive them will "
              f"fail (apt-get install {' '.join(missing)})", file=sys.stderr)


def main(argv: list[str]) -> int:
    """Dispatch ``serve`` or ``test``."""
    if not argv or argv[0] not in {"serve", "test"}:
        print(__doc__)
        return 2
    ensure_venv()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    if argv[0] == "serve":
        return subprocess.call([str(BIN / "kdmr"), "serve", *argv[1:]], cwd=ROOT, env=env)
    ensure_system_tools()
    return subprocess.call([str(BIN / "python"), "-m", "pytest", *argv[1:]], cwd=ROOT, env=env)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
