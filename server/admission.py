"""Admission control: at most N simulations at once, a short queue, and 503 beyond it.

A simulation is CPU-bound for tens of milliseconds to seconds. Without a bound, a burst of
requests would pile up in the thread pool, every answer would get slower together, and the
server would stop answering anything in time. :class:`Admission` lets ``running`` of them
run (one per core by default), lets ``queued`` more wait for a slot, and refuses the rest at
once with :class:`ServerBusyError` (answered 503 with ``Retry-After``).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass


def cores() -> int:
    """CPU cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class ServerBusyError(RuntimeError):
    """Every simulation slot and queue place is taken; try again later.

    Attributes:
        retry_after_s: a hint for the ``Retry-After`` header [s].
    """

    def __init__(self, message: str, retry_after_s: int) -> None:
        self.retry_after_s = retry_after_s
        super().__init__(message)


@dataclass(frozen=True)
class Load:
    """A snapshot of the admission state.

    Attributes:
        running: simulations running now.
        queued: requests waiting for a slot.
        max_running: slots.
        max_queued: queue places.
    """

    running: int
    queued: int
    max_running: int
    max_queued: int


class Admission:
    """A counting gate for simulations, shared by every thread of the server.

    Args:
        max_running: simulations that may run at once (>= 1).
        max_queued: bounded requests that may wait for a slot (>= 0).
        max_wait_s: longest a queued request waits before it is refused too [s].
        retry_after_s: ``Retry-After`` hint of a refusal [s].
    """

    def __init__(self, max_running: int, max_queued: int, max_wait_s: float = 30.0,
                 retry_after_s: int = 1) -> None:
        if max_running < 1 or max_queued < 0:
            raise ValueError("max_running must be >= 1 and max_queued >= 0")
        self.max_running = max_running
        self.max_queued = max_queued
        self.max_wait_s = max_wait_s
        self.retry_after_s = retry_after_s
        self._slots = threading.Semaphore(max_running)
        self._lock = threading.Lock()
        self._admitted = 0  # bounded requests holding or waiting for a slot
        self._running = 0
        self._waiting = 0

    def load(self) -> Load:
        """How many run and wait now."""
        with self._lock:
            return Load(self._running, self._waiting, self.max_running, self.max_queued)

    @contextmanager
    def slot(self, bounded: bool = True) -> Iterator[None]:
        """Hold a simulation slot for the ``with`` block.

        Args:
            bounded: refuse at once when every slot and queue place is taken (REST
                requests); False waits for a slot however long it takes (a dashboard
                session, which has at most one request in flight anyway).

        Raises:
            ServerBusyError: bounded, and the server is saturated (or the wait timed out).
        """
        if bounded:
            with self._lock:
                if self._admitted >= self.max_running + self.max_queued:
                    raise ServerBusyError(
                        f"server busy: {self.max_running} simulations running and "
                        f"{self.max_queued} waiting; retry in {self.retry_after_s} s",
                        self.retry_after_s)
                self._admitted += 1
        try:
            with self._lock:
                self._waiting += 1
            try:
                got = self._slots.acquire(timeout=self.max_wait_s if bounded else None)
            finally:
                with self._lock:
                    self._waiting -= 1
            if not got:
                raise ServerBusyError(
                    f"server busy: no simulation slot within {self.max_wait_s:g} s; retry "
                    f"in {self.retry_after_s} s", self.retry_after_s)
            with self._lock:
                self._running += 1
            try:
                yield
            finally:
                with self._lock:
                    self._running -= 1
                self._slots.release()
        finally:
            if bounded:
                with self._lock:
                    self._admitted -= 1
