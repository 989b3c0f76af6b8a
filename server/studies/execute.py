"""Members on the cluster: batches submitted to Dask, results streamed back in order.

A task carries a batch of members (metrics only, no series) to amortize Dask's per-task
overhead (~2 ms); batches shrink as the study nears its end (guided self-scheduling), so the
workers finish together; at most a few tasks per worker are in flight, so a study of any
size keeps constant memory in the server. A worker that dies mid-task has its task rescheduled
by Dask on another worker; a member is stored once however often it ran.
"""

from __future__ import annotations

import itertools
import math
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from kdmr_core.study.members import MemberTask, evaluate_batch
from kdmr_core.study.spec import StudyPlan
from server.studies.cluster import Cluster

#: Most and fewest members one task carries.
BATCH_MAX, BATCH_MIN = 128, 4
#: Tasks in flight per worker.
IN_FLIGHT_PER_WORKER = 4
#: A task takes this share of the members left per worker and task in flight (guided
#: self-scheduling: large tasks first, small ones last, so no worker idles while another
#: finishes a long last task).
GUIDED_SHARE = 0.5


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
    """Members of the next task when ``remaining`` are not submitted yet (guided).

    ``GUIDED_SHARE`` of an equal split of what is left among the tasks in flight, between
    BATCH_MIN and BATCH_MAX (never more than is left): for 1,000 members on two workers the
    first tasks carry 63, the last few 4.
    """
    share = GUIDED_SHARE * remaining / (max(1, workers) * IN_FLIGHT_PER_WORKER)
    return max(1, min(remaining, BATCH_MAX, max(BATCH_MIN, math.ceil(share))))


def task_batches(tasks: Sequence[MemberTask], workers: int) -> Iterator[list[MemberTask]]:
    """``tasks`` in order, cut into the batches :func:`batch_size` gives (generated lazily)."""
    start = 0
    while start < len(tasks):
        size = batch_size(len(tasks) - start, workers)
        yield list(tasks[start:start + size])
        start += size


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

    chunks = task_batches(tasks, workers)
    args = (plan.base_request, plan.base, plan.paths)

    def submit(chunk: list[MemberTask]) -> Any:
        return client.submit(evaluate_batch, *args, chunk, pure=False)

    first = [submit(c) for c in itertools.islice(chunks, workers * IN_FLIGHT_PER_WORKER)]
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
