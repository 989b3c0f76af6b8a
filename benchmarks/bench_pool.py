"""Single runs in the server's thread vs on a pool of worker processes: latency and throughput.

Should a single run (``POST /api/v1/runs``, a dashboard slider move) leave the server process
for a worker process, so that 8 users get both cores instead of about one under the GIL? The
question is what the hop costs: the scenario goes out, the result (``RunResult``: the ~2.3 MB
of series plus designs and metrics) is pickled in the worker, sent through a pipe or socket and
unpickled here. This script measures, in one process, each side alternated round by round:

* ``latency``: one default run at a time (what a slider move pays in the service), a distinct
  command each time (its LQR designs cached, as for a slider move that leaves the weights
  alone), on
  - ``thread``: :func:`kdmr_core.run.run_scenario` in this process (today's baseline);
  - ``procpool``: a plain ``concurrent.futures.ProcessPoolExecutor`` of 2 worker processes
    (forkserver), the full result back;
  - ``procpool-metrics``: the same pool, only the metrics back (the series stay there);
  - ``dask`` / ``dask-metrics``: the study cluster's LocalCluster (2 worker processes,
    :class:`server.studies.cluster.Cluster`) through ``client.submit``.
* ``pickle``: ``pickle.dumps`` / ``loads`` of one result, its size (the transfer's floor).
* ``throughput``: 8 caller threads, each calling the backend through today's admission gate
  (2 slots, :class:`server.admission.Admission`; also 1 slot in the thread, and 4 slots on a
  pool, so that a worker never waits for the hop), runs/s over ``--throughput-runs`` runs,
  and this process's CPU time a run (all its threads: for a pool, what the server itself
  spends on a run; the workers' time is not counted).

Run: ``.venv/bin/python benchmarks/bench_pool.py [--rounds 60] [--throughput-runs 240]
[--no-dask]``. The 1-minute load average is printed before and after (above 2, our processes
waited for a core: repeat).
"""

from __future__ import annotations

import argparse
import os
import pickle
import statistics
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import ThreadPoolExecutor as Threads
from multiprocessing import get_context
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from threadpoolctl import threadpool_limits  # noqa: E402

from kdmr_core.run import result_metrics, run_scenario  # noqa: E402
from kdmr_core.scenario import Scenario, ScenarioIn, resolve  # noqa: E402
from server.admission import Admission  # noqa: E402

Call = Callable[[Scenario], Any]


def scenarios() -> Iterator[Scenario]:
    """Distinct default runs: the pitch command's speed nudged (designs stay cached)."""
    i = 0
    while True:
        i += 1
        yield resolve(ScenarioIn.model_validate(
            {"pitch": {"v_des": [[1.0, 3.5 * (1 + i * 1e-7)]]}}))


def metrics_only(scenario: Scenario) -> dict[str, Any]:
    """A run whose series stay where it ran: only its metrics travel back."""
    return result_metrics(run_scenario(scenario))


def _init_worker() -> None:
    threadpool_limits(limits=1)
    run_scenario(resolve(ScenarioIn()))  # imports, numba caches, designs: warm


def backends(use_dask: bool) -> tuple[dict[str, Call], Callable[[], None]]:
    """The callables to compare, and how to close what they started."""
    context = get_context("forkserver")  # never a fork of a threaded process
    context.set_forkserver_preload(["kdmr_core.run"])  # workers fork with it imported
    pool = ProcessPoolExecutor(2, mp_context=context, initializer=_init_worker)
    for f in [pool.submit(time.sleep, 0.5) for _ in range(2)]:  # both workers up and warm
        f.result()
    calls: dict[str, Call] = {
        "thread": run_scenario,
        "procpool": lambda s: pool.submit(run_scenario, s).result(),
        "procpool-metrics": lambda s: pool.submit(metrics_only, s).result(),
    }
    closers: list[Callable[[], None]] = [lambda: pool.shutdown(cancel_futures=True)]
    if use_dask:
        from server.studies.cluster import Cluster

        cluster = Cluster(workers=2)
        cluster.warm()
        client = cluster.client()
        calls["dask"] = lambda s: client.submit(run_scenario, s, pure=False).result()
        calls["dask-metrics"] = lambda s: client.submit(metrics_only, s, pure=False).result()
        closers.append(cluster.close)

    def close() -> None:
        for c in closers:
            c()
    return calls, close


def latency(calls: dict[str, Call], rounds: int) -> dict[str, list[float]]:
    """One run at a time on each backend, alternated round by round (order rotated) [ms]."""
    runs = scenarios()
    names = list(calls)
    out: dict[str, list[float]] = {n: [] for n in names}
    for _ in range(3):  # warm every path once
        for n in names:
            calls[n](next(runs))
    for r in range(rounds):
        for n in names[r % len(names):] + names[:r % len(names)]:
            s = next(runs)
            t0 = time.perf_counter()
            calls[n](s)
            out[n].append(1000 * (time.perf_counter() - t0))
    return out


def pickle_cost(repeat: int = 20) -> tuple[float, float, float]:
    """Median ``pickle.dumps`` and ``loads`` of one result [ms], and its size [MB]."""
    result = run_scenario(next(scenarios()))
    dumps, loads = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        blob = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
        t1 = time.perf_counter()
        pickle.loads(blob)
        t2 = time.perf_counter()
        dumps.append(1000 * (t1 - t0))
        loads.append(1000 * (t2 - t1))
    return statistics.median(dumps), statistics.median(loads), len(blob) / 1e6


def throughput(call: Call, runs: int, slots: int = 2,
               callers: int = 8) -> tuple[float, float]:
    """``callers`` threads calling ``call`` through a ``slots``-slot admission gate.

    Returns:
        runs/s, and this process's CPU time a run [ms] (every thread of it; a pool's
        workers not counted: what the server itself spends on a run).
    """
    gate = Admission(slots, 16)
    source = scenarios()
    lock = threading.Lock()
    todo = [next(source) for _ in range(runs)]

    def caller() -> None:
        while True:
            with lock:
                if not todo:
                    return
                s = todo.pop()
            with gate.slot(bounded=False):
                call(s)

    t0, c0 = time.perf_counter(), time.process_time()
    with Threads(callers) as threads:
        for f in [threads.submit(caller) for _ in range(callers)]:
            f.result()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return runs / wall, 1000 * cpu / runs


def _stats(ms: list[float]) -> str:
    ordered = sorted(ms)
    p90 = ordered[int(0.9 * (len(ordered) - 1))]
    return f"median {statistics.median(ms):6.2f} ms, p90 {p90:6.2f} ms"


def main() -> None:
    """Measure and print the figures and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=60)
    parser.add_argument("--throughput-runs", type=int, default=240)
    parser.add_argument("--throughput-rounds", type=int, default=3)
    parser.add_argument("--no-dask", action="store_true", help="skip the LocalCluster")
    args = parser.parse_args()
    threadpool_limits(limits=1)
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    run_scenario(resolve(ScenarioIn()))
    calls, close = backends(not args.no_dask)
    try:
        lat = latency(calls, args.rounds)
        base = statistics.median(lat["thread"])
        print(f"latency, one run at a time ({args.rounds} rounds, alternated):")
        for name, ms in lat.items():
            med = statistics.median(ms)
            print(f"  {name:17s} {_stats(ms)}; hop {med - base:+6.2f} ms, "
                  f"{med / base:.2f}x thread")
        d, lo, mb = pickle_cost()
        print(f"pickle of one result ({mb:.2f} MB): dumps {d:.2f} ms, loads {lo:.2f} ms")
        cases = {"thread, 1 slot": (calls["thread"], 1), "thread": (calls["thread"], 2)}
        cases.update({n: (c, 2) for n, c in calls.items() if n != "thread"})
        # more slots than workers: the next run waits in the pool's queue, never a worker
        cases["procpool-metrics, 4 slots"] = (calls["procpool-metrics"], 4)
        cases["procpool, 4 slots"] = (calls["procpool"], 4)
        rates: dict[str, list[tuple[float, float]]] = {n: [] for n in cases}
        for _ in range(args.throughput_rounds):
            for name, (call, slots) in cases.items():
                rates[name].append(throughput(call, args.throughput_runs, slots))
        base_rate = statistics.median(r for r, _ in rates["thread"])
        print(f"throughput, 8 callers through 2 slots unless said ({args.throughput_runs} "
              f"runs, {args.throughput_rounds} rounds alternated); this process's CPU a run:")
        for name, got in rates.items():
            rate = statistics.median(r for r, _ in got)
            cpu = statistics.median(c for _, c in got)
            print(f"  {name:26s} {rate:6.1f} runs/s ({', '.join(f'{r:.0f}' for r, _ in got)}); "
                  f"{rate / base_rate:.2f}x thread; {cpu:.2f} ms CPU here a run "
                  f"({cpu * rate / 1000:.2f} cores)")
    finally:
        close()
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
