"""The server's long-lived objects kept out of the garbage collector's full passes.

CPython's full (generation 2) collection walks every container object the process tracks.
After ``kdmr serve``'s imports (numpy, scipy, pydantic, FastAPI, viser) that is ~190,000
objects, and ~35,000 more once a study has started Dask: a full collection took 140-290 ms
here, with the GIL held. Every request, the dashboard and, during a study, the Dask
scheduler and client in this process (so both workers) stopped for that long; a study's
rows set one off every few studies (README, Performance). :func:`freeze_heap` moves the
objects alive now into the permanent generation, which collections skip (:func:`gc.freeze`):
a full collection then walks only what came later. Reference counting still frees a frozen
object that is dropped; only a reference cycle among frozen objects is kept for good, so
the garbage found first is collected first (~20 objects after start-up).
"""

from __future__ import annotations

import gc


def freeze_heap(collect: bool = True) -> int:
    """Collect (optionally), then freeze every object alive now; the objects frozen so far."""
    if collect:
        gc.collect()
    gc.freeze()
    return gc.get_freeze_count()
