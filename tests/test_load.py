"""Saturation over a real ``kdmr serve`` with one slot and one queue place: the surplus is
refused with 503 and Retry-After at once, /healthz answers meanwhile, and the server
recovers: every refused run succeeds when sent again."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from kdmr_core import limits
from server.schemas import ErrorOut, Health
from tests.conftest import LiveServer

pytestmark = pytest.mark.server

BURST = 8


def heavy(i: int) -> dict:
    """A distinct run at the step limit (60 s at 1 ms): long enough to overlap the others."""
    assert limits.DURATION_MAX_S / 1e-3 <= limits.SAMPLES_MAX
    return {"duration_s": limits.DURATION_MAX_S, "dt_s": 1e-3,
            "pitch": {"v_des": [[1.0, 0.1 * (i + 1)]]}}


def test_saturated_server_answers_503_with_retry_after_then_recovers(tmp_path: Path) -> None:
    server = LiveServer(tmp_path, "--max-running", "1", "--max-queued", "1")
    try:
        with httpx.Client(base_url=server.url, timeout=120) as api:
            health = Health.model_validate(api.get("/healthz").json())
            assert (health.max_running, health.max_queued) == (1, 1)
            barrier = threading.Barrier(BURST)
            in_flight = threading.Semaphore(0)

            def send(i: int) -> httpx.Response:
                with httpx.Client(base_url=server.url, timeout=120) as client:
                    barrier.wait()
                    try:
                        return client.post("/api/v1/runs", json=heavy(i),
                                           params={"output_hz": 1})
                    finally:
                        in_flight.release()

            with ThreadPoolExecutor(max_workers=BURST) as pool:
                futures = [pool.submit(send, i) for i in range(BURST)]
                in_flight.acquire()  # the first answer is in: a refusal, while runs go on
                during = api.get("/healthz")
                pending = sum(not f.done() for f in futures)
                answers = [f.result() for f in futures]

            assert during.status_code == 200 and pending > 0
            Health.model_validate(during.json())
            codes = sorted(r.status_code for r in answers)
            assert set(codes) == {201, 503}, codes
            assert codes.count(201) >= 1 and codes.count(503) >= 1
            refused = [i for i, r in enumerate(answers) if r.status_code == 503]
            for i in refused:
                r = answers[i]
                assert int(r.headers["retry-after"]) >= 1
                assert r.headers["content-type"] == "application/problem+json"
                error = ErrorOut.model_validate(r.json())
                assert error.errors[0].field == "server" and "busy" in error.message
            for i in refused:  # recovery: the same runs go through one at a time
                again = api.post("/api/v1/runs", json=heavy(i), params={"output_hz": 1})
                assert again.status_code == 201, again.text
            idle = Health.model_validate(api.get("/healthz").json())
            assert (idle.runs_running, idle.runs_queued) == (0, 0)
    finally:
        server.stop()
