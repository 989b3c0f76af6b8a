"""Members on the cluster: batches submitted to Dask, results streamed back in order.

A task carries a batch of members (metrics only, no series) to amortize Dask's per-task
overhead; at most a few tasks per worker are in flight, so a study of any size
keeps constant memory in the server. A worker that dies mid-task has its task rescheduled
by Dask on another worker; a member is stored once however often it ran.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from kdmr_core.study.members import MemberTask, evaluate_batch
from kdmr_core.study.spec import StudyPlan
from server.studies.cluster import Cluster

#: Most members one task carries: enough that the task's dispatch is a small part of its
#: work, few enough that a watching Study tab is not held back a whole batch (README).
BATCH_MAX = 24
#: Members of each first task, before the pace is known.
BATCH_FIRST = 4
#: Aimed time between two finished batches [s]: a Study tab sees the study grow at least
#: twice a second however long a member takes (a loaded machine, long runs).
BATCH_PERIOD_S = 0.25
#: Tasks in flight per worker.
IN_FLIGHT_PER_WORKER = 4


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


def batch_size(members: int, workers: int) -> int:
    """Members per task: enough tasks for every worker to have a few, at most BATCH_MAX."""
    return max(1, min(BATCH_MAX, math.ceil(members / (max(1, workers) * IN_FLIGHT_PER_WORKER))))


class Pace:
    """Batch sizes from the pace members finish at: ~``BATCH_PERIOD_S`` between batches.

    The pace is measured from the first finished batch on (a first study's workers start
    up before it), members per second over the whole cluster.
    """

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self._t0: float | None = None
        self._done = 0

    def finished(self, members: int) -> None:
        """A batch of ``members`` finished."""
        if self._t0 is None:
            self._t0 = time.monotonic()
        else:
            self._done += members

    def size(self) -> int:
        """Members for the next task."""
        elapsed = time.monotonic() - self._t0 if self._t0 is not None else 0.0
        if self._done == 0 or elapsed <= 0:
            return min(self.cap, BATCH_FIRST)
        return max(1, min(self.cap, int(self._done / elapsed * BATCH_PERIOD_S)))


def evaluate(cluster: Cluster, plan: StudyPlan, tasks: Sequence[MemberTask],
             control: Control) -> Iterator[list[dict[str, Any]]]:
    """Run ``tasks`` on the cluster; yield each finished batch's member rows.

    Each task's size follows the pace (:class:`Pace`), at most :func:`batch_size`.

    Raises:
        StudyStoppedError: the control was set (remaining tasks are cancelled).
        ClusterUnavailableError: the cluster cannot be reached.
    """
    from distributed import as_completed

    client = cluster.client()
    workers = max(1, cluster.worker_count())
    pace = Pace(batch_size(len(tasks), workers))
    args = (plan.base_request, plan.base, plan.paths)
    cursor = [0]  # the next task to submit

    def left() -> bool:
        return cursor[0] < len(tasks)

    def submit() -> Any:
        chunk = list(tasks[cursor[0]:cursor[0] + pace.size()])
        cursor[0] += len(chunk)
        return client.submit(evaluate_batch, *args, chunk, pure=False)

    first = [submit() for _ in range(workers * IN_FLIGHT_PER_WORKER) if left()]
    pending = as_completed(first, loop=client.loop)
    try:
        for future in pending:
            if control.stopped:
                raise StudyStoppedError
            rows = future.result()
            pace.finished(len(rows))
            if left():
                pending.add(submit())
            yield rows
    finally:
        for future in list(pending.futures):  # a copy: finishing futures leave the set
            future.cancel()
    if control.stopped:
        raise StudyStoppedError
