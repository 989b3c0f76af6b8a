"""Values kept by key in a bounded, thread-safe store, the least recently used dropped first.

For results keyed by value (numbers as bytes, frozen models) that ``functools.lru_cache``
cannot key from their arguments: a design's insight, a design's REST body. ``make`` runs
outside the lock, so two threads that miss at once both compute it (the same value); a
``make`` that raises keeps nothing.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")


class KeptByValue(Generic[V]):
    """At most ``size`` values by key (see the module docstring)."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._lock = threading.Lock()
        self._kept: OrderedDict[Hashable, V] = OrderedDict()

    def get(self, key: Hashable, make: Callable[[], V]) -> V:
        """The value kept for ``key``, else ``make()``'s, kept."""
        with self._lock:
            if key in self._kept:
                self._kept.move_to_end(key)
                return self._kept[key]
        value = make()
        with self._lock:
            self._kept[key] = value
            while len(self._kept) > self.size:
                self._kept.popitem(last=False)
        return value
