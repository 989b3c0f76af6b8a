"""A run's JSON body with its series encoded once per run and stride.

Runs are content-addressed and never change, so the JSON of a run's series (most of a
full-rate body) is the same every time it is sent. The first body of
a run at a stride is encoded whole and kept, in a cache bounded by size (least recently used
out first); later bodies encode only the rest (links follow the reader's address, metadata
may change) and splice the kept series JSON after it. The result is byte for byte
:func:`server.api.encoding.encode` of the model (``tests/test_run_json.py``).
"""

from __future__ import annotations

import threading
from collections import OrderedDict

from server.api.encoding import encode
from server.schemas import RunResponse

#: Most bytes of encoded bodies kept (about 13 full-rate default runs).
CACHE_BYTES = 64 * 2**20

#: How a body without series ends when ``series`` is its last field.
_NO_SERIES_END = b'"series":{}}'

_lock = threading.Lock()
#: (run id, stride) -> the series' JSON, a view into the first body encoded (which it keeps).
_cache: OrderedDict[tuple[str, int], tuple[memoryview, int]] = OrderedDict()
_size = [0]


def run_json(body: RunResponse, keep: bool = True) -> bytes:
    """``encode(body)``, the series spliced from the cache when this run was encoded before.

    Args:
        body: a run's response model.
        keep: cache the series of a run not cached yet. A run just created is sent once
            and not kept: keeping a fresh body costs its POST more (fresh memory) than a
            later read saves (README, "Why some code is shaped for speed"); its first GET
            keeps it.
    """
    if not keep and not cached(body.id, body.series_stride):
        return encode(body)
    head = encode(body.model_copy(update={"series": {}}))
    if not head.endswith(_NO_SERIES_END):  # the series not last: no splice
        return encode(body)
    key = (body.id, body.series_stride)
    with _lock:
        found = _cache.get(key)
        if found is not None:
            _cache.move_to_end(key)
    if found is not None:
        return b"".join((head[:-3], found[0], b"}"))
    full = encode(body)
    start = len(head) - 3
    if full[:start] == head[:-3] and len(full) <= CACHE_BYTES:
        _remember(key, memoryview(full)[start:-1], len(full))
    return full


def _remember(key: tuple[str, int], series_json: memoryview, size: int) -> None:
    """Keep ``series_json`` (``size``: its whole body's), evicting the least recently used."""
    with _lock:
        if key in _cache:
            return
        _cache[key] = (series_json, size)
        _size[0] += size
        while _size[0] > CACHE_BYTES:
            _size[0] -= _cache.popitem(last=False)[1][1]


def cached(run_id: str, stride: int) -> bool:
    """Whether the series JSON of run ``run_id`` at ``stride`` is in the cache."""
    with _lock:
        return (run_id, stride) in _cache


def clear() -> None:
    """Forget every cached series (tests)."""
    with _lock:
        _cache.clear()
        _size[0] = 0
