"""How a study's members are cut into Dask tasks: the pace, and a balanced end.

A task carries a batch of members to amortize Dask's per-task cost (~5-10 ms of the
server's CPU and ~4 ms of a worker's). Its size is the smaller of two:

* the pace's (:class:`Pace`): ~BATCH_PERIOD_S of the cluster's work, so a watching Study
  tab sees the study grow at least twice a second however long a member takes;
* the balanced share (:meth:`Batches.take`): near the end, what this worker should still
  take so that every worker's queue ends together, from the server's model of what each
  has left (each worker timed at its own measured speed: a cluster's machines differ), less
  a small reserve that goes BATCH_MIN at a time to whichever worker is free first (it
  absorbs the model's error). Each worker's tasks form a chain: the one it runs
  (begun when the one before it finished) and the one queued behind it; the dispatch
  (:func:`server.studies.execute.evaluate`) asks Dask for the chain's worker, loosely
  (another runs it if that worker is gone, or idle and stealing).

The guided self-scheduling this replaced (each task a quarter of what was left, down to 8
members) ended a 1,000-member study with ~11 tasks of 60 down to 8; the balanced end takes
one share a worker and the reserve's four: 20-21 tasks a study instead of 24-26, and
dispatch and storage 8.75 % of the members' compute against 10.1 % (README, Performance).
A worker that joins gets a chain (:meth:`Batches.add_chain`), one that leaves has its chain
retired (:meth:`Batches.retire`). If Dask places a task elsewhere (a lost worker's task
rescheduled) the end is less even, never wrong.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from kdmr_core.study.members import MemberTask

#: Most members one task carries, whatever the pace: a bound on a task's result message
#: and on the work a lost worker takes with it. The pace (~0.25 s of the cluster's work)
#: is the usual limit: ~100 default members on two workers.
BATCH_MAX = 128
#: Fewest members of a balanced batch (the pace may ask for fewer: long members), so the
#: end is not a string of tiny tasks each costing more than its members.
BATCH_MIN = 8
#: The end's reserve: this many tasks of BATCH_MIN a worker are kept for whichever worker
#: finishes first (:meth:`Batches._balanced`).
RESERVE_TASKS = 2
#: Members of each first task, before the pace is known.
BATCH_FIRST = 4
#: Aimed time between two finished batches [s]: a Study tab sees the study grow at least
#: twice a second however long a member takes (a loaded machine, long runs).
BATCH_PERIOD_S = 0.25
#: Tasks in flight per worker: the one it runs and the next, so it never waits for the
#: server to submit.
IN_FLIGHT_PER_WORKER = 2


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
        self.clock = clock
        self._t0: float | None = None
        self._last = 0.0  # when the last batch finished
        self._done = 0
        self._learned: float | None = None  # members/s of the last round measured

    def finished(self, members: int) -> None:
        """A batch of ``members`` finished."""
        self._last = self.clock()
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

    def rate(self) -> float | None:
        """Members a second over the cluster: this round's, else the last one's; None yet."""
        return self._rate(self.clock()) or self._learned

    def size(self) -> int:
        """Members for the next task."""
        rate = self.rate()
        if rate is None:
            return min(self.cap, BATCH_FIRST)
        return max(1, min(self.cap, int(rate * BATCH_PERIOD_S)))


@dataclass
class _Queued:
    """A batch the model places on a worker's chain."""

    batch: int
    members: int


@dataclass
class _Chain:
    """One worker's tasks as the model sees them, and its measured speed.

    Attributes:
        began: when the head (the task it runs) began [s].
        queue: the head, then the task queued behind it.
        heads: heads finished so far; the first is not timed (it may carry the worker's
            start-up).
        spent_s, ran: seconds and members of the timed heads.
        retired: its worker left the cluster.
    """

    began: float
    queue: deque[_Queued] = field(default_factory=deque)
    heads: int = 0
    spent_s: float = 0.0
    ran: int = 0
    retired: bool = False

    def member_s(self, average_s: float) -> float:
        """Its seconds a member: measured, else ``average_s``."""
        return self.spent_s / self.ran if self.ran else average_s

    def end(self, now: float, member_s: float) -> float:
        """When its queue will have run out [s]."""
        if not self.queue:
            return now
        head = max(now, self.began + self.queue[0].members * member_s)
        return head + sum(q.members for q in list(self.queue)[1:]) * member_s


class Batches:
    """``tasks`` cut in order into batches, each sized when it is taken, for ``workers``.

    :meth:`take` gives the next batch for a worker's chain (the smaller of the pace's size
    and the balanced share), :meth:`finished` tells the model a batch is done and returns
    its chain: the worker that takes the next batch.

    Args:
        tasks: the members, in order.
        workers: the workers (chains) that run them.
        pace: the study's pace (its clock is the model's).
    """

    def __init__(self, tasks: Sequence[MemberTask], workers: int, pace: Pace) -> None:
        self.tasks = tasks
        self.pace = pace
        self._next = 0  # the first member not taken yet
        self._batches = 0
        self._chains = [_Chain(pace.clock()) for _ in range(max(1, workers))]

    def add_chain(self) -> int:
        """A worker joined: its chain (empty, at the cluster's average speed until measured)."""
        self._chains.append(_Chain(self.pace.clock()))
        return len(self._chains) - 1

    def retire(self, chain: int) -> None:
        """``chain``'s worker left the cluster: it takes no more tasks.

        Dask runs its queued ones elsewhere; when they finish, :meth:`finished` names the
        live chain whose queue is shortest, and the balanced shares are the live chains'.
        """
        self._chains[chain].retired = True

    @property
    def left(self) -> int:
        """Members not taken yet."""
        return len(self.tasks) - self._next

    def first(self) -> list[tuple[int, int, list[MemberTask]]]:
        """The first tasks: IN_FLIGHT_PER_WORKER a chain, as (chain, batch, members)."""
        out = []
        for i in range(len(self._chains) * IN_FLIGHT_PER_WORKER):
            chain = i % len(self._chains)
            taken = self.take(chain)
            if taken is not None:
                out.append((chain, *taken))
        return out

    def take(self, chain: int) -> tuple[int, list[MemberTask]] | None:
        """The next batch for ``chain`` as (batch number, members); None when none is left."""
        left = self.left
        if left == 0:
            return None
        size = max(1, min(self.pace.size(), self._balanced(chain, left), left))
        batch = self._batches
        self._batches += 1
        members = list(self.tasks[self._next:self._next + size])
        self._next += size
        mine = self._chains[chain]
        if not mine.queue:
            mine.began = self.pace.clock()
        mine.queue.append(_Queued(batch, size))
        return batch, members

    def finished(self, batch: int, members: int) -> int:
        """Batch ``batch`` finished with ``members`` rows: its chain (takes the next batch)."""
        self.pace.finished(members)
        now = self.pace.clock()
        for index, chain in enumerate(self._chains):
            for i, queued in enumerate(chain.queue):
                if queued.batch == batch:
                    del chain.queue[i]
                    if i == 0:  # the chain's head: timed; its next batch begins now
                        if chain.heads:
                            chain.spent_s += now - chain.began
                            chain.ran += queued.members
                        chain.heads += 1
                        chain.began = now
                    return self._live(index)
        return self._live(0)  # not in the model (cannot happen): any chain will do

    def _live_chains(self) -> list[int]:
        return [i for i, c in enumerate(self._chains) if not c.retired]

    def _live(self, chain: int) -> int:
        """``chain``, or if its worker left, the live chain whose queue is shortest."""
        live = self._live_chains()
        if not self._chains[chain].retired or not live:
            return chain
        return min(live, key=lambda c: sum(q.members for q in self._chains[c].queue))

    def _balanced(self, chain: int, left: int) -> int:
        """Members ``chain`` should take so that every chain ends together.

        All but the reserve (RESERVE_TASKS x BATCH_MIN a worker) are shared out so that the
        chains' queues end together; the reserve then goes BATCH_MIN at a time to whichever
        worker finishes first, absorbing the prediction's error (the last tasks' members
        ran 4.1-6.1 ms against ~4.4 predicted a second before: without it the workers ended
        up to 0.13 s apart). Each chain's queue is timed at its own measured speed (a
        cluster's machines differ), the cluster's average until it has one. Never a remnant
        below BATCH_MIN.
        """
        rate = self.pace.rate()
        if rate is None:  # nothing measured: the pace's BATCH_FIRST is the size
            return left
        live = sorted(set(self._live_chains()) | {chain})
        reserve = RESERVE_TASKS * BATCH_MIN * len(live)
        if left <= reserve:
            share = BATCH_MIN
        else:
            average_s = len(live) / rate  # one member on one worker, on average
            now = self.pace.clock()
            per = {c: self._chains[c].member_s(average_s) for c in live}
            end = {c: self._chains[c].end(now, per[c]) for c in live}
            # the end at which the chains, each at its own speed, have run all but the reserve
            target = ((left - reserve) + sum(end[c] / per[c] for c in live)) \
                / sum(1 / per[c] for c in live)
            # rounded first: 48.000000001 members is 48
            share = max(BATCH_MIN, math.ceil(round((target - end[chain]) / per[chain], 6)))
            share = max(BATCH_MIN, min(share, left - reserve))
        return left if left - share < BATCH_MIN else share
