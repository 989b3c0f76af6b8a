"""Members on the cluster: batches submitted to Dask, results streamed back in order.

A task carries a batch of members (metrics only, no series); :mod:`server.studies.batches`
sizes each (the pace, the balanced end) for one worker's chain, and the task asks Dask for
that worker loosely (``allow_other_workers``: if it is gone, any worker runs it). At most
IN_FLIGHT_PER_WORKER tasks per worker are in flight, so a study of any size keeps constant
memory in the server. A worker that dies mid-task has its task rescheduled by Dask on
another worker; a member is stored once however often it ran. Once every WORKERS_LOOK_S
the study looks at the cluster's workers: one that joined gets a chain of its own, one that
left has its chain retired (its tasks' successors go to the live workers).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from kdmr_core.study.members import MemberTask, evaluate_packed, unpack_rows
from kdmr_core.study.spec import StudyPlan
from server.studies.batches import IN_FLIGHT_PER_WORKER, Batches, Pace
from server.studies.cluster import Cluster

#: How often a running study looks at the cluster's workers [s] (one scheduler call each): a
#: worker that joined gets a chain of its own and its first tasks, one that left is retired.
WORKERS_LOOK_S = 1.0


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


def evaluate(cluster: Cluster, plan: StudyPlan, tasks: Sequence[MemberTask],
             control: Control, pace: Pace | None = None) -> Iterator[list[dict[str, Any]]]:
    """Run ``tasks`` on the cluster; yield each finished batch's member rows.

    Each task's size follows :class:`~server.studies.batches.Batches` (the pace, the
    balanced end); ``pace`` is the study's when it calls this once a round (a tune), a new
    one otherwise.

    Raises:
        StudyStoppedError: the control was set (remaining tasks are cancelled).
        ClusterUnavailableError: the cluster cannot be reached.
    """
    from distributed import as_completed

    client = cluster.client()
    pace = Pace() if pace is None else pace
    pace.next_round()
    connected = cluster.worker_addresses()
    batches = Batches(tasks, max(1, len(connected)), pace)
    addresses = dict(enumerate(connected))  # chain -> its worker (none: any worker)
    args = (plan.base_request, plan.base, plan.paths)
    numbers: dict[Any, int] = {}  # future -> its batch number

    def submit(chain: int, batch: int, chunk: list[MemberTask]) -> Any:
        # the chain's worker, loosely: another takes it if that one is gone
        where = {"workers": [addresses[chain]], "allow_other_workers": True} \
            if chain in addresses else {}
        future = client.submit(evaluate_packed, *args, chunk, plan.nominal_from, pure=False,
                               **where)
        numbers[future] = batch
        return future

    def look() -> list[Any]:
        """Chains for the workers that joined (and their first tasks); retire those left.

        A list, not a generator: ``as_completed.update`` iterates under its lock, which its
        own callbacks on the event loop take, and this asks the scheduler through that loop
        (a generator deadlocked the study).
        """
        there = set(cluster.worker_addresses())
        if not there:  # no answer (or no worker at all): nothing to go by
            return []
        for chain, address in addresses.items():
            if address not in there:
                batches.retire(chain)
        submitted = []
        for address in sorted(there - set(addresses.values())):
            chain = batches.add_chain()
            addresses[chain] = address
            for _ in range(IN_FLIGHT_PER_WORKER):
                taken = batches.take(chain)
                if taken is not None:
                    submitted.append(submit(chain, *taken))
        return submitted

    pending = as_completed([submit(*first) for first in batches.first()], loop=client.loop)
    looked = time.monotonic()
    try:
        for future in pending:
            if control.stopped:
                raise StudyStoppedError
            rows = unpack_rows(future.result())
            chain = batches.finished(numbers.pop(future), len(rows))
            taken = batches.take(chain)
            if taken is not None:
                pending.add(submit(chain, *taken))
            if batches.left and time.monotonic() - looked >= WORKERS_LOOK_S:
                looked = time.monotonic()
                joined = look()  # first: see look()
                pending.update(joined)
            yield rows
    finally:
        for future in list(pending.futures):  # a copy: finishing futures leave the set
            future.cancel()
    if control.stopped:
        raise StudyStoppedError
