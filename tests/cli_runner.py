"""``kdmr`` in the test's own process: the console script's ``main``, not a new interpreter.

A new interpreter costs ~2 s of imports (python-control, scipy) a call; the command's code,
its argv, exit status, stdout and stderr are the same in-process. Tests of what only a fresh
process shows (numba's cache, the installed script itself) run ``kdmr`` as a subprocess.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import traceback
from collections.abc import Mapping
from pathlib import Path

from server.cli import main

KDMR = str(Path(sys.executable).with_name("kdmr"))


def kdmr(*args: str, cwd: Path,
         env: Mapping[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``kdmr ARGS`` run in ``cwd`` with ``env`` added to the environment, in this process.

    An exception ``main`` lets escape is written to stderr as its traceback with status 1,
    as the script would, so a test that no traceback is printed keeps its meaning. The
    working folder and the environment are restored afterwards.
    """
    out, err, saved, here = io.StringIO(), io.StringIO(), dict(os.environ), os.getcwd()
    code: int | str | None = 0
    os.environ.update(env or {})
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main(list(args))
            except SystemExit as exc:
                code = exc.code
            except Exception:  # noqa: BLE001 - reported as the script reports it
                traceback.print_exc()
                code = 1
    finally:
        os.chdir(here)
        os.environ.clear()
        os.environ.update(saved)
    status = code if isinstance(code, int) else (0 if code is None else 1)
    return subprocess.CompletedProcess([KDMR, *args], status, out.getvalue(), err.getvalue())
