"""The server's malloc settings (server/malloc.py): runs reuse freed memory, not fresh pages."""

from __future__ import annotations

import json
import platform
import subprocess
import sys

import pytest

#: Runs the default scenario while an earlier result is held (a dashboard's shown run, a
#: kept body) and each new one is dropped (a REST run once sent), and prints the minor page
#: faults a run took.
PROBE = """
import json, resource, sys
from server.malloc import keep_freed_memory
tuned = keep_freed_memory() if sys.argv[1] == "tuned" else None
from kdmr_core.run import run_scenario
from kdmr_core.scenario import default_scenario
s = default_scenario()
held = run_scenario(s)
run_scenario(s)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    run_scenario(s)
faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 10
print(json.dumps({"tuned": tuned, "faults": faults}))
"""


def _probe(mode: str) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True,
                         check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
                    reason="mallopt is glibc's")
def test_runs_reuse_freed_memory_once_malloc_is_told_to_keep_it() -> None:
    """glibc's defaults give such a run hundreds of page faults (its arrays fresh mappings,
    or heap trimmed and grown again); with the server's thresholds freed blocks are reused."""
    default, tuned = _probe("default"), _probe("tuned")
    assert tuned["tuned"] is True
    assert default["faults"] > 200, default
    assert tuned["faults"] < 0.1 * default["faults"], (tuned, default)
