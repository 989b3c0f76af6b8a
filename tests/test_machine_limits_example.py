"""examples/machine_limits.py (the figures of docs/model.md 13-16) runs on the core alone."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "machine_limits.py"


def test_machine_limits_example_prints_the_documented_figures() -> None:
    """Every section runs, and the headline figures are the ones docs/model.md quotes."""
    done = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True,
                          timeout=300, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    for section in ("== 12.", "== 13.", "== 14.", "== 15."):
        assert section in out
    docs = (SCRIPT.parents[1] / "docs" / "model.md").read_text()
    floor = re.search(r"linear, floor: max (\+\d\.\d{3}) at 1\.000 s, min (-\d\.\d{3})", out)
    assert floor and f"**{floor[1]}**" in docs and f"**{floor[2].replace('-', '−')}**" in docs
    equivalent = re.search(r"paper-fig5-right roll: \S+ point (\d\.\d{4}), equivalent (\d\.\d{4})",
                           out)
    assert equivalent and f"| {equivalent[1]} | **{equivalent[2]}**" in docs
