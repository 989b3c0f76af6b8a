"""Members on the cluster: batches submitted to Dask, results streamed back in order.

A task carries a batch of members (metrics only, no series) to amortize Dask's per-task
overhead. Its size is the smaller of two: the pace's (:class:`Pace`: ~0.25 s of the
cluster's work, so a watching Study tab sees a study grow at least twice a second however
long a member takes) and a guided share of what is left (:func:`batch_size`: batches shrink
as the study nears its end, so the workers finish together). At most a few tasks per worker
are in flight, so a study of any size keeps constant memory in the server. A worker that
dies mid-task has its task rescheduled by Dask on another worker; a member is stored once
however often it ran.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from kdmr_core.study.members import MemberTask, evaluate_packed, unpack_rows
from kdmr_core.study.spec import StudyPlan
from server.studies.cluster import Cluster

#: Most members one task carries, whatever the pace: a bound on a task's result message
#: and on the work a lost worker takes with it. The pace (~0.25 s of the cluster's work)
#: is the usual limit: ~100 default members on two workers.
BATCH_MAX = 128
#: Fewest members of a guided batch (the pace may ask for fewer: long members). Each task
#: costs the server's event loop ~5-10 ms (Dask's submit, transitions, the result's gather):
#: the tail of small batches was most of a 1,000-member study's tasks (README).
BATCH_MIN = 8
#: Members of each first task, before the pace is known.
BATCH_FIRST = 4
#: Aimed time between two finished batches [s]: a Study tab sees the study grow at least
#: twice a second however long a member takes (a loaded machine, long runs).
BATCH_PERIOD_S = 0.25
#: Tasks in flight per worker: the one it runs and the next, so it never waits for the
#: server to submit.
IN_FLIGHT_PER_WORKER = 2
#: A task takes at most this share of the members left per worker and task in flight (guided
#: self-scheduling: large tasks first, small ones last, so no worker idles while another
#: finishes a long last task).
GUIDED_SHARE = 1.0


class StudyStoppedError(Exception):
    """The study was cancelled, or the server is shutting down."""


@dataclass
class Control:
    """How a running study is told to stop.

    Attributes:
        cancel: set by ``POST .../cancel``: the study ends ``cancelled``.
        shutdown: set when the server stops: the study ends ``interrupted``.
    """

    cancel: threading.Event
    shutdown: threading.Event

    @property
    def stopped(self) -> bool:
        """Either flag is set."""
        return self.cancel.is_set() or self.shutdown.is_set()


def batch_size(remaining: int, workers: int) -> int:
    """The guided size of the next task when ``remaining`` members are not submitted yet.

    ``GUIDED_SHARE`` of an equal split of what is left among the tasks in flight, between
    BATCH_MIN and BATCH_MAX (never more than is left): for 1,000 members on two workers the
    first tasks may carry 128 (250 before the cap), the last few 8.
    """
    share = GUIDED_SHARE * remaining / (max(1, workers) * IN_FLIGHT_PER_WORKER)
    return max(1, min(remaining, BATCH_MAX, max(BATCH_MIN, math.ceil(share))))


class Pace:
    """Batch sizes from the pace members finish at: ~``BATCH_PERIOD_S`` between batches.

    The pace is measured from the first finished batch on (a first study's workers start
    up before it), members per second over the whole cluster. A tune evaluates its trials
    in rounds (ask, evaluate, tell); each round is measured afresh (the time between rounds
    is the optimizer's, not the cluster's), and until it has its own measure it goes at the
    last round's pace, not BATCH_FIRST's: a robust tune's every round (16 trials x their
    draws) began with five tasks of 4.

    Args:
        cap: most members a task (BATCH_MAX).
        clock: monotonic time [s] (tests give their own).
    """

    def __init__(self, cap: int = BATCH_MAX,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.cap = cap
        self._clock = clock
        self._t0: float | None = None
        self._last = 0.0  # when the last batch finished
        self._done = 0
        self._learned: float | None = None  # members/s of the last round measured

    def finished(self, members: int) -> None:
        """A batch of ``members`` finished."""
        self._last = self._clock()
        if self._t0 is None:
            self._t0 = self._last
        else:
            self._done += members

    def next_round(self) -> None:
        """A new round of tasks begins: measure afresh, at the pace learned so far.

        The last round's pace runs up to its last finished batch, not the optimizer's time
        after it.
        """
        self._learned = self._rate(self._last) or self._learned
        self._t0, self._done = None, 0

    def _rate(self, now: float) -> float | None:
        elapsed = now - self._t0 if self._t0 is not None else 0.0
        if self._done == 0 or elapsed <= 0:
            return None
        return self._done / elapsed

    def size(self) -> int:
        """Members for the next task."""
        rate = self._rate(self._clock()) or self._learned
        if rate is None:
            return min(self.cap, BATCH_FIRST)
        return max(1, min(self.cap, int(rate * BATCH_PERIOD_S)))


def task_batches(tasks: Sequence[MemberTask], workers: int,
                 pace: Pace) -> Iterator[list[MemberTask]]:
    """``tasks`` in order, cut lazily: each batch the pace's size or the guided one if smaller.

    Lazily: a batch's size is decided when it is taken (submitted), from the pace then.
    """
    start = 0
    while start < len(tasks):
        size = min(pace.size(), batch_size(len(tasks) - start, workers))
        yield list(tasks[start:start + size])
        start += size


def evaluate(cluster: Cluster, plan: StudyPlan, tasks: Sequence[MemberTask],
             control: Control, pace: Pace | None = None) -> Iterator[list[dict[str, Any]]]:
    """Run ``tasks`` on the cluster; yield each finished batch's member rows.

    Each task's size follows :func:`task_batches` (the pace, the guided share); ``pace``
    is the study's when it calls this once a round (a tune), a new one otherwise.

    Raises:
        StudyStoppedError: the control was set (remaining tasks are cancelled).
        ClusterUnavailableError: the cluster cannot be reached.
    """
    from distributed import as_completed

    client = cluster.client()
    workers = max(1, cluster.worker_count())
    pace = Pace() if pace is None else pace
    pace.next_round()
    chunks = task_batches(tasks, workers, pace)
    args = (plan.base_request, plan.base, plan.paths)

    def submit(chunk: list[MemberTask]) -> Any:
        return client.submit(evaluate_packed, *args, chunk, plan.nominal_from, pure=False)

    first = [submit(c) for c in itertools.islice(chunks, workers * IN_FLIGHT_PER_WORKER)]
    pending = as_completed(first, loop=client.loop)
    try:
        for future in pending:
            if control.stopped:
                raise StudyStoppedError
            rows = unpack_rows(future.result())
            pace.finished(len(rows))
            nxt = next(chunks, None)
            if nxt is not None:
                pending.add(submit(nxt))
            yield rows
    finally:
        for future in list(pending.futures):  # a copy: finishing futures leave the set
            future.cancel()
    if control.stopped:
        raise StudyStoppedError
