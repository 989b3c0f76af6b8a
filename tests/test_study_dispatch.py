"""How a study's members reach the workers: paced, balanced batches, every member once, stored.

A batch is the smaller of the pace's size (~BATCH_PERIOD_S of the cluster's work, so a
watching Study tab sees the study grow at least twice a second) and the balanced share (what
a worker should still take so that every worker ends together); the runner writes finished
members in groups. The batching is checked on a simulated cluster whose workers take a new
task the way Dask gives it (to the worker holding the fewest), against the ideal end
(members x member time / workers); a study of more batches than tasks in flight (the case a
lost batch would show) runs on a real one-worker LocalCluster and must store every member.
"""

from __future__ import annotations

import contextlib
import heapq
import math
import pickletools
import random
import statistics
import time
from collections.abc import Iterator
from pathlib import Path

import dask
import pytest
from distributed import get_task_stream

from kdmr_core.study.members import evaluate_batch, evaluate_packed, unpack_rows
from kdmr_core.study.spec import StudySpec, plan
from server.store import FILENAME, RunStore
from server.store.studies import StudyStore
from server.studies import batches as batches_module
from server.studies import execute
from server.studies.batches import (
    BATCH_FIRST,
    BATCH_MAX,
    BATCH_MIN,
    BATCH_PERIOD_S,
    IN_FLIGHT_PER_WORKER,
    RESERVE_TASKS,
    Batches,
    Pace,
)
from server.studies.cluster import LOCAL_WORKER_CONFIG, Cluster
from server.studies.runner import StudyRunner


class Clock:
    """A clock the test moves: ``now`` [s]."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def known_pace(members_per_s: float) -> Pace:
    """A Pace that has seen the cluster finish ``members_per_s`` members a second."""
    clock = Clock()
    pace = Pace(BATCH_MAX, clock)
    pace.finished(10)  # the first batch: starts the clock, not counted
    clock.now = 2.0
    pace.finished(int(2 * members_per_s))
    return pace


@contextlib.contextmanager
def local_runner(tmp_path: Path, workers: int) -> Iterator[tuple[StudyRunner, Cluster]]:
    """A study runner on a fresh store and a real LocalCluster of ``workers``, closed after."""
    store = RunStore(tmp_path / FILENAME)
    cluster = Cluster(None, workers)
    runner = StudyRunner(StudyStore(store.database), cluster, lambda r: ("-", "-", {}))
    try:
        yield runner, cluster
    finally:
        runner.shutdown()
        cluster.close()
        store.close()


def sweep_of(members: int, duration_s: float) -> StudySpec:
    """A sweep of ``members`` runs of ``duration_s`` over pitch.R[0][0]."""
    return StudySpec.model_validate({
        "kind": "sweep", "base": {"duration_s": duration_s}, "samples": members, "seed": 2,
        "parameters": [{"path": "pitch.R[0][0]", "low": 1e-6, "high": 1e-3,
                        "scale": "log"}]})


def simulate(members: int, workers: int, member_s: float, spread: float = 0.0,
             seed: int = 0, slower: tuple[float, ...] = (),
             leaves: tuple[int, float] | None = None, retire: bool = True,
             ) -> tuple[list[list[tuple]], list[float]]:
    """Run ``members`` through :class:`Batches` on a simulated cluster of ``workers``.

    Each worker runs its tasks in order, a member taking ``member_s`` (times a log-normal
    factor of sd ``spread``, and worker w's ``slower[w]``, default 1); a new task goes to
    the worker holding the fewest, the lowest first (Dask's choice for a task without
    dependencies), not to the chain the model names. ``leaves`` (worker, time [s]): that
    worker leaves the cluster then; its running and queued tasks go to the others, as Dask
    reschedules them, and (if ``retire``) the model is told, as the study's look at the
    workers does. Returns the batches in the order taken and each worker's end [s] (the
    one that left: when it left).
    """
    factor = list(slower) + [1.0] * (workers - len(slower))
    rng = random.Random(seed)
    clock = Clock()
    batches = Batches([(i, None, (float(i),)) for i in range(members)], workers,
                      Pace(BATCH_MAX, clock))
    queues: list[list[tuple[int, list]]] = [[] for _ in range(workers)]
    running: list[int | None] = [None] * workers
    ends = [0.0] * workers
    events: list[tuple[float, int, int, int]] = []
    taken: list[list[tuple]] = []

    def start(w: int) -> None:
        if running[w] is None and queues[w]:
            number, chunk = queues[w].pop(0)
            took = sum(member_s * factor[w] * math.exp(rng.gauss(0.0, spread))
                       for _ in chunk)
            running[w] = number
            heapq.heappush(events, (clock.now + took, w, number, len(chunk)))

    gone: set[int] = set()
    chunks: dict[int, list] = {}

    def place(number: int, chunk: list, new: bool = True) -> None:
        live = [v for v in range(workers) if v not in gone]
        w = min(live, key=lambda v: (len(queues[v]) + (running[v] is not None), v))
        queues[w].append((number, chunk))
        chunks[number] = chunk
        if new:
            taken.append(chunk)
        start(w)

    for _, number, chunk in batches.first():
        place(number, chunk)
    if leaves is not None:
        heapq.heappush(events, (leaves[1], leaves[0], -1, 0))
    while events:
        clock.now, w, number, size = heapq.heappop(events)
        if w in gone:
            continue  # its task was rescheduled
        if number == -1:  # worker w leaves: Dask runs its tasks elsewhere
            gone.add(w)
            ends[w] = clock.now
            lost = ([running[w]] if running[w] is not None else []) + \
                [n for n, _ in queues[w]]
            running[w], queues[w] = None, []
            for n in lost:
                place(n, chunks[n], new=False)
            if retire:
                batches.retire(w)
            continue
        running[w], ends[w] = None, clock.now
        start(w)
        nxt = batches.take(batches.finished(number, size))
        if nxt is not None:
            place(*nxt)
    return taken, ends


@pytest.mark.parametrize(("members", "workers"), [(1, 1), (7, 2), (1000, 2), (100_000, 2),
                                                  (333, 3), (1000, 4)])
def test_batches_cover_every_member_once_in_order(members: int, workers: int) -> None:
    taken, _ = simulate(members, workers, 4e-3, spread=0.3)
    assert [t for b in taken for t in b] == [(i, None, (float(i),)) for i in range(members)]
    assert all(1 <= len(b) <= BATCH_MAX for b in taken)


@pytest.mark.parametrize(("members", "workers"), [(1000, 2), (333, 3), (1000, 4),
                                                  (100_000, 2)])
def test_the_workers_end_together_in_few_tasks(members: int, workers: int) -> None:
    """Members of 4 ms: every worker ends within BATCH_MIN + 1 members' time of the ideal
    end (members x 4 ms / workers: the ceil of a share, the reserve's last BATCH_MIN),
    in at most the first tasks, the pace's (~0.25 s of the cluster's work: 125 members a
    task at 2 x 250 / s), one balanced share a worker, and the reserve (RESERVE_TASKS of
    BATCH_MIN a worker). The guided shares this replaced (a quarter of what was left each,
    from 8 up) took 24-26 tasks for 1,000 members on two workers; this 19."""
    member_s = 4e-3
    taken, ends = simulate(members, workers, member_s)
    ideal = members * member_s / workers
    assert max(ends) - ideal <= (BATCH_MIN + 1) * member_s
    assert ideal - min(ends) <= (BATCH_MIN + 1) * member_s
    first = 3 * workers  # the first wave of BATCH_FIRST, and those before a pace exists
    pace = min(int(workers / member_s * BATCH_PERIOD_S), BATCH_MAX)
    reserve = RESERVE_TASKS * workers
    typical = statistics.median(len(b) for b in taken[first:])
    assert sum(len(b) < typical / 2 for b in taken[first:]) <= workers + reserve
    if members <= 1000:
        assert len(taken) <= first + math.ceil(members / pace) + workers + reserve
    assert all(BATCH_MIN <= len(b) < 2 * BATCH_MIN for b in taken[-reserve:])
    assert min(len(b) for b in taken[first:]) >= BATCH_MIN


@pytest.mark.parametrize("slower", [(1.0, 2.0), (3.0, 1.0, 1.0)])
def test_workers_of_different_speeds_end_together(slower: tuple[float, ...]) -> None:
    """A cluster of unequal machines (a member 4 ms on one worker, 8 or 12 on another): each
    chain's queue is timed at its own measured speed, so every worker ends within BATCH_MIN
    + 1 of the slowest worker's members of the ideal end, members / (sum of the workers'
    speeds). Timed at the cluster's average speed instead, the slow worker's last shares
    end it 0.4 s (two workers) and 0.9 s (three) late."""
    member_s, members = 4e-3, 1000
    _, ends = simulate(members, len(slower), member_s, slower=slower)
    ideal = members / sum(1 / (member_s * f) for f in slower)
    assert max(ends) - ideal <= (BATCH_MIN + 1) * member_s * max(slower)
    assert ideal - min(ends) <= (BATCH_MIN + 1) * member_s * max(slower)


@pytest.mark.parametrize("retire", [True, False])
def test_the_workers_left_end_together_when_one_leaves(retire: bool) -> None:
    """Three workers, members of 4 ms; one leaves a third of the way through (Dask runs its
    tasks on the other two). Every member is run (once taken), and the two left end within
    BATCH_MIN + 1 members of each other, because the model retires the lost worker's
    chain. Not told (the look at the workers not done), the balanced shares still count
    it and the two end 20 members (80 ms) apart. (A worker that leaves after the last
    shares were given cannot be helped: Dask puts its last task on one of the others.)"""
    member_s = 4e-3
    taken, ends = simulate(1000, 3, member_s, leaves=(2, 0.45), retire=retire)
    assert [t for b in taken for t in b] == [(i, None, (float(i),)) for i in range(1000)]
    apart = abs(ends[0] - ends[1])
    if retire:
        assert apart <= (BATCH_MIN + 1) * member_s
    else:
        assert apart > (BATCH_MIN + 1) * member_s  # what retiring is for


def test_a_round_at_a_known_pace_is_split_evenly() -> None:
    """A tune's round of 128 members on two workers at a known pace (400 / s: 100 a task):
    the reserve (2 x 2 x 8 = 32) aside, 96 shared as 48 and 48, then the reserve's tasks of
    8 to whichever worker is free (the first two queued now, one a worker)."""
    batches = Batches([(i, None, (0.0,)) for i in range(128)], 2, known_pace(400.0))
    assert [(chain, len(chunk)) for chain, _, chunk in batches.first()] == \
        [(0, 48), (1, 48), (0, 8), (1, 8)]
    assert IN_FLIGHT_PER_WORKER == 2 and batches.left == 16


def test_the_pace_sizes_batches_to_the_period() -> None:
    """Before any batch finished: BATCH_FIRST. At 40 members/s over the cluster a batch is
    40 x 0.25 = 10 members (one finishes every 0.25 s); at 2/s, 0.5 -> at least 1 (long
    members: the pace wins over BATCH_MIN); at 400/s 100; at 4,000/s 1,000, capped at
    BATCH_MAX."""
    assert Pace(BATCH_MAX).size() == BATCH_FIRST
    assert known_pace(40.0).size() == int(40.0 * BATCH_PERIOD_S) == 10
    assert known_pace(2.0).size() == 1
    assert known_pace(400.0).size() == min(100, BATCH_MAX)
    assert known_pace(4000.0).size() == BATCH_MAX
    batches = Batches([(i, None, (0.0,)) for i in range(3)], 2, known_pace(2.0))
    assert [len(chunk) for _, _, chunk in batches.first()] == [1, 1, 1]


def test_a_new_round_goes_at_the_last_rounds_pace_until_it_has_its_own() -> None:
    """A tune's rounds: 40 members/s measured up to the round's last batch (the optimizer's
    second after it does not count), so the next round's first tasks are 40 x 0.25 = 10,
    not BATCH_FIRST; once the round has measured 4/s of its own, that pace sizes them."""
    clock = Clock()
    pace = Pace(BATCH_MAX, clock)
    pace.next_round()  # the first round knows nothing yet
    assert pace.size() == BATCH_FIRST
    pace.finished(4)
    clock.now = 2.0
    pace.finished(80)  # 80 members in 2 s: 40/s
    clock.now = 3.0  # the optimizer's ask and tell
    pace.next_round()
    assert pace.size() == int(40 * BATCH_PERIOD_S) == 10
    pace.finished(10)  # the new round's first batch: starts its clock
    assert pace.size() == 10
    clock.now = 5.0
    pace.finished(8)  # 8 members in 2 s: 4/s
    assert pace.size() == max(1, int(4 * BATCH_PERIOD_S)) == 1


def test_a_batch_result_is_its_rows_pickled_each_metric_name_once() -> None:
    """A task returns its rows as one pickle (what Dask sends back: bytes, not ~1,600
    objects to serialize): unpacked, they are :func:`evaluate_batch`'s rows; they share
    their metric names, so the pickle spells each name once, however many members it
    carries, not once a member."""
    checked = plan(StudySpec.model_validate({
        "kind": "sweep", "base": {"duration_s": 0.2}, "samples": 3, "seed": 2,
        "parameters": [{"path": "pitch.R[0][0]", "low": 1e-6, "high": 1e-3,
                        "scale": "log"}]}))
    tasks = [(i, i, (v,)) for i, v in enumerate((1e-5, 2e-5, 4e-5))]
    args = (checked.base_request, checked.base, checked.paths, tasks, checked.nominal_from)
    packed = evaluate_packed(*args)
    assert isinstance(packed, bytes)
    rows = unpack_rows(packed)
    assert rows == evaluate_batch(*args)
    assert [r["status"] for r in rows] == ["ok"] * 3
    strings = [arg for _, arg, _ in pickletools.genops(packed) if isinstance(arg, str)]
    for name in rows[0]["metrics"]:
        assert strings.count(name) == 1, name


def test_a_study_of_many_batches_stores_every_member(tmp_path: Path) -> None:
    """120 short members on one worker: 2 tasks in flight, more batches; all 120 stored,
    each once, and the study done (the runner checks the count before saying so)."""
    assert len(simulate(120, 1, 2e-3)[0]) > IN_FLIGHT_PER_WORKER
    with local_runner(tmp_path, 1) as (runner, cluster):
        done = runner.wait(runner.create(sweep_of(120, 0.2)).id, timeout_s=300)
        assert done.status == "done", done.error
        assert done.done == 120
        assert sorted(runner.store.member_indices(done.id)) == list(range(120))
        # the embedded cluster's workers run with its own settings (server/studies/cluster.py)
        seen = cluster.client().run(lambda: {key: dask.config.get(key)
                                             for key in LOCAL_WORKER_CONFIG})
        assert list(seen.values()) == [LOCAL_WORKER_CONFIG]


def test_a_worker_that_joins_mid_study_takes_its_share(tmp_path: Path) -> None:
    """A study started on one worker of a real LocalCluster; a second worker joins while it
    runs (the cluster scaled to two). Within WORKERS_LOOK_S the study gives it a chain of
    its own, two tasks in flight like the first worker's: of the tasks begun after it
    joined it runs at least a quarter (~40 %: its first task carries its start-up, ~2 s;
    Dask's task stream), where Dask's work stealing alone gave it one in ten; and every
    member is stored once."""
    with local_runner(tmp_path, 1) as (runner, cluster):
        cluster.warm()
        spec = StudySpec.model_validate({
            "kind": "robustness", "samples": 3000, "seed": 3,
            "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0,
                           "high": 10}]})
        client = cluster.client()
        with get_task_stream(client) as stream:
            study = runner.create(spec)
            deadline = time.monotonic() + 120
            while runner.get(study.id).done < 50 and time.monotonic() < deadline:
                time.sleep(0.05)
            first = set(client.scheduler_info()["workers"])
            client.cluster.scale(2)
            client.wait_for_workers(2, timeout=60)
            joined_at = time.time()  # the task stream's clock
            done = runner.wait(study.id, timeout_s=300)
        assert done.status == "done", done.error
        assert sorted(runner.store.member_indices(done.id)) == list(range(3000))
        tasks = sorted((min(s["start"] for s in r["startstops"]), r["worker"])
                       for r in stream.data if r["key"].startswith(evaluate_packed.__name__))
        since = [w for t, w in tasks if t >= joined_at]
        joined = [w for w in since if w not in first]
        assert len(joined) >= 0.25 * len(since), (len(joined), len(since))


def test_looking_at_the_workers_while_tasks_finish_does_not_stall(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The study looks at the cluster's workers after every finished task (the look's
    period 0) while tasks of one member finish every few ms on two workers: the look asks
    the scheduler through the event loop, which must not wait for a lock the look holds.
    Three studies of 400 members each end done (a look run inside ``as_completed.update``
    hung the first at once, as a CI run once did)."""
    monkeypatch.setattr(execute, "WORKERS_LOOK_S", 0.0)
    monkeypatch.setattr(batches_module, "BATCH_PERIOD_S", 0.001)
    monkeypatch.setattr(batches_module, "BATCH_MIN", 1)
    monkeypatch.setattr(batches_module, "RESERVE_TASKS", 0)
    with local_runner(tmp_path, 2) as (runner, cluster):
        cluster.warm()
        for _ in range(3):
            done = runner.wait(runner.create(sweep_of(400, 0.05)).id, timeout_s=60)
            assert (done.status, done.done) == ("done", 400), done
