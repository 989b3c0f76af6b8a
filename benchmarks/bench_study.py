"""Study throughput: members/s on 1 and 2 workers, dispatch + storage overhead, a tune.

In one process: a fresh store, the server's own runner (:class:`server.studies.runner.
StudyRunner`) on an embedded LocalCluster; each cluster is warmed before it is timed.

* ``members_per_s``: a 1,000-member robustness study of the default scenario (payload
  uniform 0-10 kg, m_c normal 93 +- 5 kg), two workers; ``scaling_2_vs_1_workers`` the
  same study's rate on two workers over one;
* ``overhead_pct``: wall time x workers over the members' own compute time (the same
  members run serially in this process first), minus one;
* ``tune_200_s``: a 200-trial constrained tune of the Fig. 5 pitch stop (R[0][0], R[1][1]).

Run: ``.venv/bin/python benchmarks/bench_study.py [--members 1000]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from threadpoolctl import threadpool_limits  # noqa: E402

from kdmr_core.metric_catalog import flat_metrics  # noqa: E402
from kdmr_core.scenario import ScenarioIn  # noqa: E402
from kdmr_core.study.designs import member_values  # noqa: E402
from kdmr_core.study.members import evaluate_batch  # noqa: E402
from kdmr_core.study.spec import StudySpec, plan  # noqa: E402
from server.service import TunerService  # noqa: E402
from server.store import FILENAME, RunStore  # noqa: E402
from server.store.studies import StudyStore  # noqa: E402
from server.studies.cluster import Cluster  # noqa: E402
from server.studies.runner import StudyRunner  # noqa: E402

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


def timed_study(runner: StudyRunner, spec: dict) -> float:
    t0 = time.perf_counter()
    stored = runner.create(StudySpec.model_validate(spec))
    done = runner.wait(stored.id)
    assert done.status == "done", done
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--members", type=int, default=1000)
    args = parser.parse_args()
    threadpool_limits(limits=1)
    robust = {"kind": "robustness", "samples": args.members, "uncertain": UNCERTAIN, "seed": 1}
    checked = plan(StudySpec.model_validate(robust))
    values = member_values(checked)
    tasks = [(i, None, tuple(float(x) for x in v)) for i, v in enumerate(values)]
    evaluate_batch(checked.base_request, checked.base, checked.paths, tasks[:2])  # warm
    n_serial = min(200, len(tasks))
    t0 = time.perf_counter()
    evaluate_batch(checked.base_request, checked.base, checked.paths, tasks[:n_serial])
    member_ms = (time.perf_counter() - t0) / n_serial * 1e3
    print(f"one member in this process: {member_ms:.2f} ms")

    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        store = RunStore(Path(tmp) / FILENAME)
        record = (lambda request: ("-", "-", {}))  # noqa: E731 - no best run to store here
        for workers in (1, 2):
            cluster = Cluster(None, workers)
            runner = StudyRunner(StudyStore(store.database), cluster, record)
            timed_study(runner, {**robust, "samples": 8 * workers, "seed": 99})  # warm up
            wall = timed_study(runner, robust)
            rates[workers] = args.members / wall
            compute_s = args.members * member_ms / 1e3
            print(f"{workers} worker(s): {args.members} members in {wall:.2f} s = "
                  f"{rates[workers]:.0f} members/s; overhead "
                  f"{100 * (wall * workers / compute_s - 1):.1f} % of the member compute time")
            if workers == 2:
                service = TunerService(store, "http://127.0.0.1:0")

                def record_run(request: dict, service: TunerService = service,
                               ) -> tuple[str, str, dict]:
                    s = service.create_run(ScenarioIn.model_validate(request), bounded=False)
                    return s.id, service.share_url(s.id), flat_metrics(s.metrics)

                runner.record_run = record_run
                tune_s = timed_study(runner, TUNE)
                overhead = 100 * (args.members / rates[2] * 2 / compute_s - 1)
            runner.shutdown()
            cluster.close()
        store.close()
    print(f"members_per_s: {rates[2]:.0f}")
    print(f"scaling_2_vs_1_workers: {rates[2] / rates[1]:.2f}x")
    print(f"overhead_pct: {overhead:.1f}")
    print(f"tune_200_s: {tune_s:.2f}")


if __name__ == "__main__":
    main()
