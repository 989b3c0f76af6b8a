"""A worker thread that always runs the newest request and drops superseded ones."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")
log = logging.getLogger(__name__)


class LatestWins(Generic[T]):
    """Run ``handle(item)`` on one background thread, newest item first, older ones dropped.

    Slider callbacks arrive on viser's thread pool, many per second; each only submits
    its request. While a simulation runs, newer requests overwrite the pending one, so the
    worker never falls behind the user and never runs two simulations of one client at once.
    """

    def __init__(self, handle: Callable[[T], None], name: str = "latest-wins") -> None:
        self._handle = handle
        self._cond = threading.Condition()
        self._pending: T | None = None
        self._has_pending = False
        self._busy = False
        self._stopped = False
        self.dropped = 0
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, item: T) -> None:
        """Queue ``item``, replacing a pending one that has not started yet."""
        with self._cond:
            if self._has_pending:
                self.dropped += 1
            self._pending, self._has_pending = item, True
            self._cond.notify()

    @property
    def has_pending(self) -> bool:
        """True when a newer request waits to run."""
        with self._cond:
            return self._has_pending

    @property
    def idle(self) -> bool:
        """True when nothing runs and nothing waits."""
        with self._cond:
            return not (self._busy or self._has_pending)

    def stop(self) -> None:
        """Finish the running item, drop the pending one, end the thread."""
        with self._cond:
            self._stopped = True
            self._cond.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=10)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not (self._has_pending or self._stopped):
                    self._cond.wait()
                if self._stopped:
                    return
                item = self._pending
                self._pending, self._has_pending, self._busy = None, False, True
            try:
                self._handle(item)  # type: ignore[arg-type]
            except Exception:  # a bug in one request must not end the client's worker
                log.exception("request failed")
            finally:
                with self._cond:
                    self._busy = False
