"""A run's JSON body with its series spliced from a cache (``server/api/run_json.py``).

Reference: ``server.api.encoding.encode`` of the same response model (the encoder of every
other JSON route: orjson over ``model_dump``), compared byte for byte.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from kdmr_core.scenario import ScenarioIn
from server.api import run_json
from server.api.encoding import encode
from server.config import Settings
from server.main import create_app
from server.service import TunerService
from server.store import FILENAME, RunStore


def short(i: int) -> ScenarioIn:
    """A distinct short run (0.5 s), new to any store."""
    return ScenarioIn.model_validate({"duration_s": 0.5,
                                      "pitch": {"v_des": [[0.0, 0.0], [0.1, 1.0 + i * 1e-6]]}})


@pytest.fixture()
def service(tmp_path: Path) -> TunerService:
    run_json.clear()
    return TunerService(RunStore(tmp_path / FILENAME), "http://127.0.0.1:8000")


@pytest.mark.parametrize("output_hz", [None, 50.0])
def test_spliced_body_is_the_encoders_bytes_from_cache_and_not(service: TunerService,
                                                               output_hz: float | None) -> None:
    stored, _ = service.store_run(ScenarioIn())
    for base in (None, "http://a.example", "https://b.example:9000/kdmr"):  # links differ
        body = service.stored_body(stored, output_hz, base)
        assert run_json.run_json(body) == encode(body)
        assert run_json.cached(stored.id, body.series_stride)  # the second and third: spliced
    assert len(encode(body)) > 10_000  # a real body, its series included


def test_cache_is_bounded_and_evicts_the_least_recently_used(
        service: TunerService, monkeypatch: pytest.MonkeyPatch) -> None:
    first, second = (service.stored_body(service.store_run(short(i))[0]) for i in range(2))
    monkeypatch.setattr(run_json, "CACHE_BYTES", int(1.5 * len(encode(first))))  # one fits
    assert run_json.run_json(first) == encode(first)
    assert run_json.run_json(second) == encode(second)  # pushes the first out
    assert run_json.cached(second.id, 1) and not run_json.cached(first.id, 1)
    assert run_json.run_json(first) == encode(first)


@pytest.fixture()
def app(tmp_path: Path) -> TestClient:
    run_json.clear()
    with TestClient(create_app(Settings(data_dir=tmp_path), dashboard=False)) as client:
        yield client


def test_post_and_get_send_the_encoders_bytes(app: TestClient) -> None:
    service: TunerService = app.app.state.service  # type: ignore[attr-defined]
    posted = app.post("/api/v1/runs", json={"pitch": {"v_des": [[1.0, 3.5 + 1e-9]]}})
    assert posted.status_code == 201 and posted.headers["content-type"] == "application/json"
    rid = posted.json()["id"]
    assert posted.headers["location"] == f"/api/v1/runs/{rid}"
    expected = encode(service.stored_body(service.get_run(rid), None, "http://testserver"))
    assert posted.content == expected
    assert not run_json.cached(rid, 1)  # a new run is sent once, not kept
    again = app.post("/api/v1/runs", json={"pitch": {"v_des": [[1.0, 3.5 + 1e-9]]}})
    assert again.status_code == 200 and again.content == expected
    assert app.get(f"/api/v1/runs/{rid}").content == expected
    assert run_json.cached(rid, 1)  # kept by the first read; the next ones spliced
    assert app.get(f"/api/v1/runs/{rid}").content == expected
    decimated = app.get(f"/api/v1/runs/{rid}", params={"output_hz": 25})
    assert decimated.content == encode(service.stored_body(service.get_run(rid), 25.0,
                                                           "http://testserver"))
    series = posted.json()["series"]
    assert np.array_equal(np.array(series["t_s"]), service.get_run(rid).series["t_s"])


def test_a_failed_store_write_is_a_problem_and_nothing_is_stored(app: TestClient,
                                                                  tmp_path: Path) -> None:
    path = tmp_path / FILENAME
    db = sqlite3.connect(path)  # a real failure inside the write, after the writable check
    db.execute("CREATE TRIGGER refuse BEFORE INSERT ON runs "
               "BEGIN SELECT RAISE(ABORT, 'refused by the test trigger'); END")
    db.commit()
    db.close()
    r = app.post("/api/v1/runs", json=short(2).model_dump(mode="json", exclude_unset=True))
    assert r.status_code == 503 and r.headers["content-type"] == "application/problem+json"
    problem = r.json()
    assert problem["type"] == "urn:kdmr:problem:store_error" and problem["status"] == 503
    assert problem["errors"][0]["field"] == "store"
    assert "refused by the test trigger" in problem["detail"]
    assert app.get("/api/v1/runs").json()["items"] == []
