"""A study through ``--scheduler`` on a real two-worker Dask cluster on 127.0.0.1.

The test starts ``dask scheduler`` and two ``dask worker`` processes itself, runs a study
through a ``kdmr serve --scheduler``, kills one worker mid-study (Dask reschedules its
tasks on the other) and stops every process it started.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from conftest import LiveServer, free_port

pytestmark = pytest.mark.server
DASK = str(Path(sys.executable).with_name("dask"))


def _start(*args: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen([DASK, *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True,
                            env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture()
def cluster() -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start("scheduler", "--host", "127.0.0.1", "--port", str(port),
                       "--dashboard-address", ":0", "--no-show")
    workers = [_start("worker", address, "--nworkers", "1", "--nthreads", "1",
                      "--host", "127.0.0.1", "--no-dashboard") for _ in range(2)]
    try:
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for proc in (*workers, scheduler):
            _stop(proc)


def test_study_on_a_two_worker_cluster_survives_a_killed_worker(
        cluster: tuple[str, list[subprocess.Popen[bytes]]], tmp_path: Path) -> None:
    address, workers = cluster
    live = LiveServer(tmp_path, "--scheduler", address)
    spec = {"kind": "robustness", "base": {"preset": "paper-fig5-left", "duration_s": 6.0},
            "samples": 300, "seed": 4,
            "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 10}]}
    try:
        with httpx.Client(base_url=live.url, timeout=60) as c:
            sid = c.post("/api/v1/studies", json=spec).json()["id"]
            deadline = time.monotonic() + 120
            while c.get(f"/api/v1/studies/{sid}").json()["progress"]["done"] == 0:
                assert time.monotonic() < deadline
                time.sleep(0.1)
            os.killpg(workers[0].pid, signal.SIGKILL)  # a worker dies mid-study
            workers[0].wait()
            while (body := c.get(f"/api/v1/studies/{sid}").json())["status"] in (
                    "queued", "running"):
                assert time.monotonic() < deadline + 240
                time.sleep(0.3)
            assert body["status"] == "done", body
            assert body["progress"] == {"done": 300, "total": 300, "failed": 0}
            text = c.get(f"/api/v1/studies/{sid}/members.csv").text
            assert len(text.strip().splitlines()) == 301
    finally:
        live.stop()
