"""Study throughput: members/s on 1 and 2 workers, dispatch + storage overhead, a tune, RSS.

In one process: a fresh store, the server's own runner (:class:`server.studies.runner.
StudyRunner`) on an embedded LocalCluster; each cluster's workers are warmed
(:meth:`server.studies.cluster.Cluster.warm`: imports and compiled kernels) and a small study
runs before the clock starts.

* ``members_per_s``: a 1,000-member robustness study of the default scenario (payload
  uniform 0-10 kg, m_c normal 93 +- 5 kg), two workers, from the POST-equivalent
  ``runner.create`` to ``done`` (its statistics and sensitivity included);
  ``scaling_2_vs_1_workers`` the same study's rate on two workers over one. Both clusters
  are up at once and the studies on one and two workers alternate for ``--rounds`` rounds
  (3): the figures are medians, with their range;
* ``overhead_pct``: wall time x workers over the members' own compute time, minus one: the
  share of the cluster's time that was not spent computing members (dispatch, storage, the
  result phase, waiting). The compute time is Dask's own account, in the same study: the
  thread CPU time its workers spent executing the member tasks (``evaluate_packed``), from
  each worker's fine performance metrics (``Worker.digests_total``, ``("execute", span,
  prefix, "thread-cpu", "seconds")``), read before and after the study;
* ``result_phase_pct``: the part of ``overhead_pct`` spent computing the study's statistics
  after its last member (:func:`server.studies.results.study_result`, timed around the
  runner's call), when the workers have nothing to do: its wall time x workers over the
  members' compute time; ``dispatch_storage_pct`` is the rest of ``overhead_pct``, what the
  members cost beyond their own compute to be submitted, shipped back and stored (the
  issue's goal: <= 10 %), with the start and the tail;
* ``overhead_vs_serial_pct``: the same with the compute time from 200 of the same members run
  serially in this process just before and just after each study (the mean of the two).
  On a machine whose speed drifts within seconds (README) this one swings with the drift;
  the in-study figure does not;
* CPU accounting (psutil, this process and the worker processes): the CPU the workers spent
  per member against the same member in this process, the server's (this process') CPU per
  member, and ``cpu_share_pct``, our processes' CPU over the study's wall time x the cores the
  workers can use. On a machine shared with other sessions a share well under 100 % says
  the workers were waiting for a core, not for us;
* ``tune_200_s``: a 200-trial constrained tune of the Fig. 5 pitch stop (R[0][0], R[1][1]);
* ``--sweep N``: an N-member sweep (1 s runs of the default scenario over pitch.R[0][0] x
  pitch.R[1][1]) streamed to the store on two workers, with this process' RSS sampled every
  0.2 s (``sweep_rss_peak_mb``).

This process sets glibc's malloc thresholds as ``kdmr serve`` does (server/malloc.py): it is
the server here (the scheduler, the runner, the store).

Run: ``.venv/bin/python benchmarks/bench_study.py [--members 1000] [--sweep 100000]``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import psutil  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from kdmr_core.metric_catalog import flat_metrics  # noqa: E402
from kdmr_core.scenario import ScenarioIn  # noqa: E402
from kdmr_core.study.designs import member_values  # noqa: E402
from kdmr_core.study.members import evaluate_batch, evaluate_packed  # noqa: E402
from kdmr_core.study.spec import StudySpec, plan  # noqa: E402
from server.malloc import keep_freed_memory  # noqa: E402
from server.service import TunerService  # noqa: E402
from server.store import FILENAME, RunStore  # noqa: E402
from server.store.studies import StudyStore  # noqa: E402
from server.studies import runner as runner_module  # noqa: E402
from server.studies.cluster import Cluster  # noqa: E402
from server.studies.runner import StudyRunner  # noqa: E402

#: Wall time of each study's result phase [s], appended by the runner's timed call below.
RESULT_PHASE_S: list[float] = []
_study_result = runner_module.study_result


def _timed_study_result(*args: Any, **kwargs: Any) -> Any:
    t0 = time.perf_counter()
    try:
        return _study_result(*args, **kwargs)
    finally:
        RESULT_PHASE_S.append(time.perf_counter() - t0)


runner_module.study_result = _timed_study_result  # the runner's own call, timed

UNCERTAIN = [{"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 10},
             {"path": "plant.m_c_kg", "dist": "normal", "mean": 93, "sd": 5, "low": 70,
              "high": 120}]
TUNE = {"kind": "tune", "base": {"preset": "paper-fig5-left"}, "samples": 200, "batch": 16,
        "seed": 1,
        "parameters": [{"path": "pitch.R[0][0]", "low": 1e-7, "high": 1e-2, "scale": "log"},
                       {"path": "pitch.R[1][1]", "low": 1e-7, "high": 1e2, "scale": "log"}],
        "objective": {"metric": "pitch.settling_time_s", "goal": "minimize"},
        "constraints": [{"metric": "pitch.zmp_margin_min_norm", "op": ">=", "value": 0.3},
                        {"metric": "pitch.peak_accel_g", "op": "<=", "value": 0.5},
                        {"metric": "arm.status", "op": "==", "value": "ok"}]}


def sweep(members: int) -> dict:
    side = math.isqrt(members)
    return {"kind": "sweep", "base": {"duration_s": 1.0}, "grid": [side, members // side],
            "parameters": [{"path": "pitch.R[0][0]", "low": 1e-6, "high": 1e-3, "scale": "log"},
                           {"path": "pitch.R[1][1]", "low": 1e-6, "high": 1e-2, "scale": "log"}]}


class CpuClock:
    """CPU seconds (user + system) of this process and of its child processes."""

    def __init__(self) -> None:
        self.me = psutil.Process()

    def read(self) -> tuple[float, float]:
        kids = 0.0
        for child in self.me.children(recursive=True):
            try:
                kids += sum(child.cpu_times()[:2])
            except psutil.Error:
                continue
        return sum(self.me.cpu_times()[:2]), kids


def worker_compute_s(runner: StudyRunner) -> float:
    """Thread CPU seconds the cluster's workers have spent executing member tasks so far."""

    def read(dask_worker: Any) -> float:
        return sum(v for k, v in dask_worker.digests_total.items()
                   if isinstance(k, tuple) and len(k) == 5 and k[0] == "execute"
                   and k[2] == evaluate_packed.__name__ and k[3] == "thread-cpu")

    return sum(runner.cluster.client().run(read).values())


def timed_study(runner: StudyRunner, spec: dict) -> float:
    t0 = time.perf_counter()
    stored = runner.create(StudySpec.model_validate(spec))
    done = runner.wait(stored.id)
    assert done.status == "done", done
    return time.perf_counter() - t0


def rss_sampled(runner: StudyRunner, spec: dict) -> tuple[float, float, float]:
    """(wall s, peak RSS MB, RSS MB before) of a study, RSS of this process every 0.2 s."""
    me = psutil.Process()
    before = me.memory_info().rss / 2**20
    peak = [before]
    stop = threading.Event()

    def sample() -> None:
        while not stop.wait(0.2):
            peak[0] = max(peak[0], me.memory_info().rss / 2**20)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    try:
        wall = timed_study(runner, spec)
    finally:
        stop.set()
        sampler.join()
    return wall, max(peak[0], me.memory_info().rss / 2**20), before


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3,
                        help="studies on 1 and 2 workers, alternated; medians reported")
    parser.add_argument("--sweep", type=int, default=0,
                        help="also stream a sweep of this many members and sample the RSS")
    args = parser.parse_args()
    threadpool_limits(limits=1)
    keep_freed_memory()
    print(f"load average (1 min) at the start: {os.getloadavg()[0]:.2f}")
    robust = {"kind": "robustness", "samples": args.members, "uncertain": UNCERTAIN, "seed": 1}
    checked = plan(StudySpec.model_validate(robust))
    values = member_values(checked)
    tasks = [(i, None, tuple(float(x) for x in v)) for i, v in enumerate(values)]
    evaluate_batch(checked.base_request, checked.base, checked.paths, tasks[:2],
                   checked.nominal_from)  # warm
    n_serial = min(200, len(tasks))
    clock = CpuClock()

    def serial() -> float:
        """One member's time in this process [ms] (the workers idle meanwhile)."""
        t0, (c0, _) = time.perf_counter(), clock.read()
        evaluate_batch(checked.base_request, checked.base, checked.paths, tasks[:n_serial],
                       checked.nominal_from)
        member_ms = (time.perf_counter() - t0) / n_serial * 1e3
        cpu_ms = (clock.read()[0] - c0) / n_serial * 1e3
        print(f"one member in this process: {member_ms:.2f} ms ({cpu_ms:.2f} ms CPU)")
        return member_ms

    cores = psutil.cpu_count() or 2
    rates: dict[int, list[float]] = {1: [], 2: []}
    overheads: dict[int, list[float]] = {1: [], 2: []}
    result_pcts: dict[int, list[float]] = {1: [], 2: []}
    serial_overheads: dict[int, list[float]] = {1: [], 2: []}
    shares: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore(Path(tmp) / FILENAME)
        record = (lambda request: ("-", "-", {}))  # noqa: E731 - no best run to store here
        runners = {}
        for workers in (1, 2):  # both clusters up; the one not measured idles
            cluster = Cluster(None, workers)
            runners[workers] = StudyRunner(StudyStore(store.database), cluster, record)
            cluster.warm()
            timed_study(runners[workers], {**robust, "samples": 8 * workers, "seed": 99})
        for _ in range(args.rounds):  # 1 and 2 workers alternated: a shared machine drifts
            for workers, runner in runners.items():
                before_ms = serial()
                (s0, k0), w0 = clock.read(), worker_compute_s(runner)
                wall = timed_study(runner, robust)
                (s1, k1), w1 = clock.read(), worker_compute_s(runner)
                member_ms = (before_ms + serial()) / 2
                rates[workers].append(args.members / wall)
                overheads[workers].append(100 * (wall * workers / (w1 - w0) - 1))
                result_pcts[workers].append(100 * RESULT_PHASE_S[-1] * workers / (w1 - w0))
                serial_s = args.members * member_ms / 1e3
                serial_overheads[workers].append(100 * (wall * workers / serial_s - 1))
                share = 100 * ((s1 - s0) + (k1 - k0)) / (wall * min(cores, workers))
                if workers == 2:
                    shares.append(share)
                print(f"{workers} worker(s): {args.members} members in {wall:.2f} s = "
                      f"{rates[workers][-1]:.0f} members/s; overhead "
                      f"{overheads[workers][-1]:.1f} % of the members' compute time in the "
                      f"workers ({(w1 - w0) / args.members * 1e3:.2f} ms a member; the result "
                      f"phase {RESULT_PHASE_S[-1] * 1e3:.0f} ms, "
                      f"{result_pcts[workers][-1]:.1f} of them), "
                      f"{serial_overheads[workers][-1]:.1f} % of the serial one; CPU per "
                      f"member: worker processes {(k1 - k0) / args.members * 1e3:.2f} ms, server "
                      f"{(s1 - s0) / args.members * 1e3:.2f} ms; our share of "
                      f"{min(cores, workers)} cores {share:.0f} %; load "
                      f"{os.getloadavg()[0]:.2f}")
        runner = runners[2]
        service = TunerService(store, "http://127.0.0.1:0")

        def record_run(request: dict) -> tuple[str, str, dict]:
            s = service.create_run(ScenarioIn.model_validate(request), bounded=False)
            return s.id, service.share_url(s.id), flat_metrics(s.metrics)

        runner.record_run = record_run
        tune_s = timed_study(runner, TUNE)
        if args.sweep:
            runner.record_run = record
            wall_s, peak_mb, before_mb = rss_sampled(runner, sweep(args.sweep))
            print(f"sweep of {args.sweep} members (1 s runs) in {wall_s:.1f} s = "
                  f"{args.sweep / wall_s:.0f} members/s; RSS {before_mb:.0f} MB "
                  f"before, peak {peak_mb:.0f} MB")
        for runner in runners.values():
            runner.shutdown()
            runner.cluster.close()
        store.close()
    med = statistics.median
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.2f}")
    print(f"(medians of {args.rounds} rounds, range in brackets)")
    print(f"members_per_s: {med(rates[2]):.0f} [{min(rates[2]):.0f}-{max(rates[2]):.0f}]")
    ratios = [two / one for one, two in zip(rates[1], rates[2], strict=True)]
    print(f"scaling_2_vs_1_workers: {med(rates[2]) / med(rates[1]):.2f}x (round by round "
          f"{min(ratios):.2f}-{max(ratios):.2f}x)")
    print(f"overhead_pct: {med(overheads[2]):.1f} [{min(overheads[2]):.1f}-"
          f"{max(overheads[2]):.1f}]; one worker {med(overheads[1]):.1f}")
    rest = {w: [o - r for o, r in zip(overheads[w], result_pcts[w], strict=True)]
            for w in overheads}
    print(f"result_phase_pct: {med(result_pcts[2]):.1f} [{min(result_pcts[2]):.1f}-"
          f"{max(result_pcts[2]):.1f}]; one worker {med(result_pcts[1]):.1f}")
    print(f"dispatch_storage_pct: {med(rest[2]):.1f} [{min(rest[2]):.1f}-"
          f"{max(rest[2]):.1f}]; one worker {med(rest[1]):.1f}")
    print(f"overhead_vs_serial_pct: {med(serial_overheads[2]):.1f} "
          f"[{min(serial_overheads[2]):.1f}-{max(serial_overheads[2]):.1f}]; one worker "
          f"{med(serial_overheads[1]):.1f}")
    print(f"cpu_share_pct: {med(shares):.0f}")
    print(f"tune_200_s: {tune_s:.2f}")
    if args.sweep:
        print(f"sweep_rss_peak_mb: {peak_mb:.0f}")


if __name__ == "__main__":
    main()
