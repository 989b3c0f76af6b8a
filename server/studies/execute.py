"""Members on the cluster: batches submitted to Dask, results streamed back in order.

A task carries a batch of members (metrics only, no series) to amortize Dask's per-task
overhead (~2 ms); at most a few tasks per worker are in flight, so a study of any size
keeps constant memory in the server. A worker that dies mid-task has its task rescheduled
by Dask on another worker; a member is stored once however often it ran.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from kdmr_core.study.members import MemberTask, evaluate_batch
from kdmr_core.study.spec import StudyPlan
from server.studies.cluster import Cluster

#: Most members one task carries: 24 members of the default 6 s scenario are ~0.25 s of work
#: (~1 % of it the task's dispatch), so members reach the store, and a Study tab watching
#: them, several times a second on two workers (200 held them back ~2 s a batch).
BATCH_MAX = 24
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


def evaluate(cluster: Cluster, plan: StudyPlan, tasks: Sequence[MemberTask],
             control: Control) -> Iterator[list[dict[str, Any]]]:
    """Run ``tasks`` on the cluster; yield each finished batch's member rows.

    Raises:
        StudyStoppedError: the control was set (remaining tasks are cancelled).
        ClusterUnavailableError: the cluster cannot be reached.
    """
    from distributed import as_completed

    client = cluster.client()
    workers = max(1, cluster.worker_count())
    size = batch_size(len(tasks), workers)
    chunks = iter([list(tasks[i:i + size]) for i in range(0, len(tasks), size)])
    args = (plan.base_request, plan.base, plan.paths)

    def submit(chunk: list[MemberTask]) -> Any:
        return client.submit(evaluate_batch, *args, chunk, pure=False)

    first = [submit(c) for c, _ in zip(chunks, range(workers * IN_FLIGHT_PER_WORKER),
                                       strict=False)]
    pending = as_completed(first, loop=client.loop)
    try:
        for future in pending:
            if control.stopped:
                raise StudyStoppedError
            rows = future.result()
            nxt = next(chunks, None)
            if nxt is not None:
                pending.add(submit(nxt))
            yield rows
    finally:
        for future in pending.futures:
            future.cancel()
    if control.stopped:
        raise StudyStoppedError
