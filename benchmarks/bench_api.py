"""What a script pays for a full-rate run over REST on loopback, and what the encoder costs.

Starts its own ``kdmr serve`` (127.0.0.1, a fresh data folder) and, with one client:

* ``POST /api/v1/runs`` of new default-scenario runs (each a real simulation and store write;
  the command differs by 1e-9 so each is new) with the full-rate series;
* ``POST`` of the same scenario again (the stored run: no simulation);
* ``GET /api/v1/runs/{id}`` of a stored run, JSON and ``format=npz``;

and, in this process, the body's encoding by the standard library's ``json.dumps`` (the
encoder the API used before) against the response encoder (orjson over the response model).
Goals (issue 16): POST <= 25 ms, GET <= 15 ms.

    .venv/bin/python benchmarks/bench_api.py [--repeat 30]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from conftest import LiveServer  # noqa: E402

from kdmr_core.scenario import ScenarioIn  # noqa: E402
from server.api.encoding import encode  # noqa: E402
from server.service import TunerService  # noqa: E402
from server.store import RunStore  # noqa: E402


def timed(fn, repeat: int) -> list[float]:  # noqa: ANN001
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(1000 * (time.perf_counter() - t0))
    return out


def encoders(repeat: int) -> tuple[float, float, int]:
    """Median ms of json.dumps (lists) and of the response encoder, and the body's size."""
    with tempfile.TemporaryDirectory() as folder:
        store = RunStore(Path(folder) / "runs.sqlite3")
        body = TunerService(store, "http://127.0.0.1:8000").run_body(ScenarioIn())
        as_lists = body.model_dump(mode="json")
        stdlib = statistics.median(timed(lambda: json.dumps(as_lists, allow_nan=False), repeat))
        ours = statistics.median(timed(lambda: encode(body), repeat))
        store.close()
    return stdlib, ours, len(encode(body))


def main() -> None:
    """Start a server, time the calls, print the figures and the ratios to the goals."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=30)
    args = parser.parse_args()
    stdlib_ms, ours_ms, size = encoders(args.repeat)
    print(f"body of the default run at full rate: {size / 1e6:.1f} MB")
    print(f"encode: json.dumps {stdlib_ms:.1f} ms, response encoder {ours_ms:.1f} ms "
          f"({stdlib_ms / ours_ms:.0f}x)")
    server = LiveServer(Path(tempfile.mkdtemp(prefix="kdmr-bench-api-")))
    try:
        with httpx.Client(base_url=server.url, timeout=60) as api:
            counter = iter(range(10**6))

            def post_new() -> None:
                i = next(counter)
                r = api.post("/api/v1/runs", json={"pitch": {"v_des": [[1.0, 3.5 + i * 1e-9]]}})
                assert r.status_code == 201, r.text[:200]

            post_new()  # the server's first run pays its own one-off costs
            new = timed(post_new, args.repeat)
            rid = api.post("/api/v1/runs", json={}).json()["id"]
            again = timed(lambda: api.post("/api/v1/runs", json={}), args.repeat)
            get = timed(lambda: api.get(f"/api/v1/runs/{rid}"), args.repeat)
            npz = timed(lambda: api.get(f"/api/v1/runs/{rid}", params={"format": "npz"}),
                        args.repeat)
    finally:
        server.stop()
    for label, values, goal in (("POST new run", new, 25.0), ("POST stored run", again, 25.0),
                                ("GET stored run (JSON)", get, 15.0),
                                ("GET stored run (npz)", npz, 15.0)):
        med = statistics.median(values)
        print(f"{label}: median {med:.1f} ms, p90 {sorted(values)[int(0.9 * len(values))]:.1f}"
              f" ms; goal {goal:g} ms: {'met' if med <= goal else 'NOT met'} "
              f"({med / goal:.2f} of it)")


if __name__ == "__main__":
    main()
