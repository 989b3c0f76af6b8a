"""Load on loopback: throughput and latency of ``POST /api/v1/runs``, and /healthz under it.

Starts its own ``kdmr serve`` (127.0.0.1, a fresh data folder) unless ``--url`` names one on
this machine, then keeps ``--concurrency`` clients posting distinct new runs (each a real
simulation and store write, never a stored hit) until ``--requests`` were sent or
``--max-seconds`` passed, whichever comes first. A separate client polls /healthz meanwhile.
It reports answers by status, throughput of stored runs, latency percentiles of the stored
runs (201 Created) and of /healthz, and stops by itself; then reads every acknowledged run
back (``every acknowledged run stored``: each id answers 200). ``--full-rate`` posts without
``output_hz``: the full-rate series (~5 MB of JSON a run), as scripts do (issue 16: /healthz
p99 <= 100 ms, no 5xx, every acknowledged run stored).

    .venv/bin/python benchmarks/bench_load.py [--concurrency 8] [--requests 300]
        [--max-seconds 90] [--duration-s 6] [--output-hz 100 | --full-rate]
        [--url http://127.0.0.1:8000]
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import itertools
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import urlsplit

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import LiveServer  # noqa: E402


def percentile(values: list[float], q: float) -> float:
    """The q-th percentile (nearest rank) of ``values``; NaN if empty."""
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q / 100 * len(ordered)) - 1))]


async def load(url: str, args: argparse.Namespace) -> dict:
    """Run the bounded load; return counts and latencies [ms]."""
    ids = itertools.count()
    statuses: collections.Counter[int] = collections.Counter()
    run_ms: list[float] = []
    health_ms: list[float] = []
    acknowledged: list[str] = []
    params = {} if args.full_rate else {"output_hz": args.output_hz}
    deadline = time.monotonic() + args.max_seconds
    done = asyncio.Event()
    limits = httpx.Limits(max_connections=args.concurrency + 1)

    async with httpx.AsyncClient(base_url=url, timeout=120, limits=limits) as client:
        async def poster() -> None:
            while time.monotonic() < deadline:
                i = next(ids)
                if i >= args.requests:
                    return
                body = {"duration_s": args.duration_s,
                        "pitch": {"v_des": [[1.0, 3.5 * (1 + i * 1e-6)]]}}
                t0 = time.perf_counter()
                r = await client.post("/api/v1/runs", json=body, params=params)
                ms = 1000 * (time.perf_counter() - t0)
                statuses[r.status_code] += 1
                if r.status_code in (200, 201):  # 201: new and stored (200: already stored)
                    run_ms.append(ms)
                    acknowledged.append(r.headers["location"])
                elif r.status_code == 503:  # saturated: honour Retry-After, bounded
                    await asyncio.sleep(min(float(r.headers.get("retry-after", 1)), 1.0))

        async def health() -> None:
            async with httpx.AsyncClient(base_url=url, timeout=30) as own:
                while not done.is_set():
                    t0 = time.perf_counter()
                    r = await own.get("/healthz")
                    assert r.status_code == 200
                    health_ms.append(1000 * (time.perf_counter() - t0))
                    await asyncio.sleep(0.05)

        t_start = time.perf_counter()
        watcher = asyncio.create_task(health())
        await asyncio.gather(*(poster() for _ in range(args.concurrency)))
        elapsed = time.perf_counter() - t_start
        done.set()
        await watcher
        stored = 0
        for location in acknowledged:  # read back small: the stored run, decimated
            got = await client.get(location, params={"output_hz": 1})
            stored += got.status_code == 200
    return {"statuses": dict(statuses), "elapsed_s": elapsed, "run_ms": run_ms,
            "health_ms": health_ms, "acknowledged": len(acknowledged), "stored": stored}


def main() -> None:
    """Parse options, run the load, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default=None, help="a server on this machine (loopback)")
    parser.add_argument("--concurrency", type=int, default=8)
    parser.add_argument("--requests", type=int, default=300)
    parser.add_argument("--max-seconds", type=float, default=90.0)
    parser.add_argument("--duration-s", type=float, default=6.0,
                        help="simulated time of each run (6 s at 1 ms: the default run)")
    parser.add_argument("--output-hz", type=float, default=100.0)
    parser.add_argument("--full-rate", action="store_true",
                        help="no output_hz: every run's full-rate series (~5 MB of JSON)")
    args = parser.parse_args()
    if args.url and urlsplit(args.url).hostname not in ("127.0.0.1", "localhost", "::1"):
        sys.exit("bench_load: only servers on loopback (127.0.0.1, localhost, ::1)")

    server = None
    if args.url is None:
        server = LiveServer(Path(tempfile.mkdtemp(prefix="kdmr-bench-")))
    url = args.url or server.url
    try:
        health = httpx.get(f"{url}/healthz").json()
        out = asyncio.run(load(url, args))
    finally:
        if server is not None:
            server.stop()
    ok = out["acknowledged"]
    rate = "full rate" if args.full_rate else f"output_hz={args.output_hz:g}"
    errors = sum(n for status, n in out["statuses"].items() if status >= 500)
    print(f"server: max_running={health['max_running']} max_queued={health['max_queued']}; "
          f"{args.concurrency} clients, runs of {args.duration_s:g} s at 1 ms, {rate}; "
          f"load average {os.getloadavg()[0]:.2f} after")
    print(f"answers: {out['statuses']} in {out['elapsed_s']:.1f} s; 5xx: {errors}")
    print(f"acknowledged runs read back: {out['stored']} of {ok}")
    print(f"throughput: {ok / out['elapsed_s']:.1f} stored runs/s")
    print(f"POST /api/v1/runs (201/200): p50 {percentile(out['run_ms'], 50):.0f} ms, "
          f"p99 {percentile(out['run_ms'], 99):.0f} ms, "
          f"mean {statistics.fmean(out['run_ms']) if out['run_ms'] else float('nan'):.0f} ms")
    print(f"GET /healthz meanwhile ({len(out['health_ms'])}): "
          f"p50 {percentile(out['health_ms'], 50):.1f} ms, "
          f"p99 {percentile(out['health_ms'], 99):.1f} ms, "
          f"max {max(out['health_ms'], default=float('nan')):.1f} ms")


if __name__ == "__main__":
    main()
