"""The core has no web or I/O dependencies; the code is ruff clean."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_core_imports_no_web_stack() -> None:
    """Every module of kdmr_core, imported in a fresh interpreter, pulls in no web stack,
    no store and no server module."""
    code = (
        "import importlib, json, pkgutil, sys\n"
        "import kdmr_core\n"
        "names = [m.name for m in pkgutil.walk_packages(kdmr_core.__path__, 'kdmr_core.')]\n"
        "for name in names:\n"
        "    importlib.import_module(name)\n"
        "print(json.dumps({'names': names, 'modules': sorted(sys.modules)}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    found = json.loads(out.stdout)
    assert {"kdmr_core.insight", "kdmr_core.study.members", "kdmr_core.run"} <= \
        set(found["names"])
    modules = set(found["modules"])
    for banned in ("fastapi", "starlette", "uvicorn", "viser", "server", "web", "httpx",
                   "sqlite3"):
        assert banned not in modules, banned


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    result = subprocess.run([ruff, "check", "."], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_mypy_is_clean_on_the_core_and_the_server() -> None:
    mypy = shutil.which("mypy") or str(Path(sys.executable).with_name("mypy"))
    result = subprocess.run([mypy], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
