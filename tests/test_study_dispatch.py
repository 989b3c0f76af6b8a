"""How a study's members reach the workers: paced, guided batches, every member once, stored.

A batch is the smaller of the pace's size (~BATCH_PERIOD_S of the cluster's work, so a
watching Study tab sees the study grow at least twice a second) and the guided share of what
is left (batches shrink as a study nears its end so the workers finish together); the runner
writes finished members in groups. A study of more batches than tasks in flight (the case
a lost batch would show) runs on a real one-worker LocalCluster and must store every member.
"""

from __future__ import annotations

import pickletools
from pathlib import Path

import dask
import pytest

from kdmr_core.study.members import evaluate_batch, evaluate_packed, unpack_rows
from kdmr_core.study.spec import StudySpec, plan
from server.store import FILENAME, RunStore
from server.store.studies import StudyStore
from server.studies.cluster import LOCAL_WORKER_CONFIG, Cluster
from server.studies.execute import (
    BATCH_FIRST,
    BATCH_MAX,
    BATCH_MIN,
    BATCH_PERIOD_S,
    GUIDED_SHARE,
    IN_FLIGHT_PER_WORKER,
    Pace,
    batch_size,
    task_batches,
)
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


@pytest.mark.parametrize(("members", "workers"), [(1, 1), (7, 2), (1000, 2), (100_000, 2),
                                                  (333, 3)])
def test_batches_cover_every_member_once_in_order(members: int, workers: int) -> None:
    tasks = [(i, None, (float(i),)) for i in range(members)]
    batches = list(task_batches(tasks, workers, known_pace(400.0)))
    assert [t for b in batches for t in b] == tasks
    sizes = [len(b) for b in batches]
    assert all(1 <= s <= BATCH_MAX for s in sizes)
    assert sizes == sorted(sizes, reverse=True)  # large first, small last
    assert all(s >= BATCH_MIN for s in sizes[:-1]) or members < BATCH_MIN
    if members >= 1000:  # more batches than tasks in flight: the dispatch loop refills
        assert len(batches) > workers * IN_FLIGHT_PER_WORKER
        assert sizes[-1] <= BATCH_MIN


def test_batch_size_is_a_share_of_what_is_left() -> None:
    """2 workers, 2 tasks in flight each, the whole share: 100 left -> 25; 30 left ->
    ceil(7.5) = 8; 1,000 left -> 250, capped at BATCH_MAX; 10 left -> 3, raised to
    BATCH_MIN."""
    assert (IN_FLIGHT_PER_WORKER, GUIDED_SHARE) == (2, 1.0)  # the figures below
    assert batch_size(100, 2) == 25
    assert batch_size(30, 2) == 8
    assert batch_size(1000, 2) == min(250, BATCH_MAX)
    assert batch_size(3, 2) == 3 and batch_size(10, 2) == max(3, BATCH_MIN)
    assert batch_size(10**6, 2) == BATCH_MAX


def test_the_pace_sizes_batches_to_the_period_until_the_guided_share_is_smaller() -> None:
    """Before any batch finished: BATCH_FIRST. At 40 members/s over the cluster a batch is
    40 x 0.25 = 10 members (one finishes every 0.25 s); at 2/s, 0.5 -> at least 1 (long
    members: the pace wins over BATCH_MIN); at 400/s 100; at 4,000/s 1,000, capped at
    BATCH_MAX; near the end the guided share (8 of 30 left on 2 workers) is the smaller."""
    assert Pace(BATCH_MAX).size() == BATCH_FIRST
    assert known_pace(40.0).size() == int(40.0 * BATCH_PERIOD_S) == 10
    assert known_pace(2.0).size() == 1
    assert known_pace(400.0).size() == min(100, BATCH_MAX)
    assert known_pace(4000.0).size() == BATCH_MAX
    tasks = [(i, None, (0.0,)) for i in range(100)]
    assert len(next(task_batches(tasks, 2, known_pace(40.0)))) == 10
    assert len(next(task_batches(tasks[:30], 2, known_pace(40.0)))) == 8
    assert [len(b) for b in task_batches(tasks[:3], 2, known_pace(2.0))] == [1, 1, 1]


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
    store = RunStore(tmp_path / FILENAME)
    cluster = Cluster(None, 1)
    try:
        runner = StudyRunner(StudyStore(store.database), cluster, lambda r: ("-", "-", {}))
        spec = StudySpec.model_validate({
            "kind": "sweep", "base": {"duration_s": 0.2}, "samples": 120, "seed": 2,
            "parameters": [{"path": "pitch.R[0][0]", "low": 1e-6, "high": 1e-3,
                            "scale": "log"}]})
        assert len(list(task_batches([(i, i, (0.0,)) for i in range(120)], 1,
                                     Pace(BATCH_MAX)))) > IN_FLIGHT_PER_WORKER
        done = runner.wait(runner.create(spec).id, timeout_s=300)
        assert done.status == "done", done.error
        assert done.done == 120
        assert sorted(runner.store.member_indices(done.id)) == list(range(120))
        # the embedded cluster's workers run with its own settings (server/studies/cluster.py)
        seen = cluster.client().run(lambda: {key: dask.config.get(key)
                                             for key in LOCAL_WORKER_CONFIG})
        assert list(seen.values()) == [LOCAL_WORKER_CONFIG]
        runner.shutdown()
    finally:
        cluster.close()
        store.close()
