"""glibc's malloc told to keep freed memory for reuse: no page faults on every run.

A run allocates a few MB of arrays (series, traces) and frees them when the next replaces
it. glibc returns freed memory at the top of its heap to the system once more than its trim
threshold is free, and serves blocks over its mmap threshold (128 kB at first) as fresh
mappings: while anything holds the previous result (the dashboard shows it; a benchmark
keeps its first), every run's arrays came from new pages, ~720 page faults a default run
(~0.6 ms of 3.1). With the mmap threshold at 16 MiB and the trim threshold at 32 MiB, freed
blocks are reused: 7 faults a run, 2.4 ms, the same peak RSS. A body of a full-rate run
(~5 MB of JSON) is reused the same way.

Only the server's process is tuned (``kdmr serve``, and the benchmarks that measure what it
pays); Dask workers keep glibc's adaptive thresholds, which their members, holding nothing
between runs, already reuse (``server/studies/cluster.py``). On a C library other than glibc
this does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util

#: mallopt's parameters (glibc's malloc.h).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: Blocks up to this size come from the heap, not fresh mappings [bytes].
MMAP_THRESHOLD_BYTES = 16 * 2**20
#: Free memory the heap keeps before returning it to the system [bytes].
TRIM_THRESHOLD_BYTES = 32 * 2**20


def keep_freed_memory() -> bool:
    """Set this process' malloc thresholds (see the module docstring); False if not glibc."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
        libc.gnu_get_libc_version  # noqa: B018 - glibc only: raises AttributeError elsewhere
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
                and mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
