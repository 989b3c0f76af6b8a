"""Studies over REST on a real ``kdmr serve`` with its embedded two-worker LocalCluster."""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from conftest import LiveServer, free_port

from kdmr_core.metric_catalog import flat_metrics
from kdmr_core.presets import MODEL1_R

pytestmark = pytest.mark.server

BASE = {"preset": "paper-fig5-left", "duration_s": 4.0}
#: Model 1 settles 3.15 s after the step at 1 s: the tune needs the whole Fig. 5 run
FIG5 = {"preset": "paper-fig5-left", "duration_s": 6.0}
CONSTRAINTS = [{"metric": "pitch.zmp_margin_min_norm", "op": ">=", "value": 0.3},
               {"metric": "pitch.peak_accel_g", "op": "<=", "value": 0.5},
               {"metric": "arm.status", "op": "==", "value": "ok"}]
R_PARAMS = [{"path": "pitch.R[0][0]", "low": 1e-7, "high": 1e-2, "scale": "log"},
            {"path": "pitch.R[1][1]", "low": 1e-7, "high": 1e2, "scale": "log"}]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    live = LiveServer(tmp_path_factory.mktemp("studies"), "--workers", "2")
    yield live
    live.stop()


@pytest.fixture()
def client(server: LiveServer) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=120.0) as c:
        yield c


def run_study(client: httpx.Client, spec: dict, timeout_s: float = 240.0) -> dict:
    r = client.post("/api/v1/studies", json=spec)
    assert r.status_code == 202, r.text
    assert r.headers["location"] == f"/api/v1/studies/{r.json()['id']}"
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        body = client.get(r.headers["location"]).json()
        if body["status"] not in ("queued", "running"):
            return body
        time.sleep(0.3)
    raise TimeoutError(body)


def members(client: httpx.Client, sid: str) -> list[dict[str, str]]:
    r = client.get(f"/api/v1/studies/{sid}/members.csv")
    assert r.status_code == 200
    return list(csv.DictReader(io.StringIO(r.text)))


def test_sweep_members_equal_single_runs(client: httpx.Client) -> None:
    spec = {"kind": "sweep", "base": BASE, "seed": 2, "grid": [2, 2],
            "parameters": [{"path": "pitch.R[0][0]", "low": 1e-5, "high": 1e-4, "scale": "log"},
                           {"path": "arm.payload_kg", "low": 0.0, "high": 10.0}]}
    body = run_study(client, spec)
    assert body["status"] == "done" and body["progress"] == {"done": 4, "total": 4, "failed": 0}
    for row in members(client, body["id"]):
        r00, payload = float(row["pitch.R[0][0]"]), float(row["arm.payload_kg"])
        run = client.post("/api/v1/runs", json={
            **BASE, "pitch": {"R": [[r00, 0.0], MODEL1_R[1]]}, "arm": {"payload_kg": payload}},
            params={"output_hz": 1}).json()
        flat = flat_metrics(run["metrics"])
        for name, value in flat.items():  # full precision: exactly the run's numbers
            cell = row[name]
            expected = "" if value is None else (
                str(value).lower() if isinstance(value, bool) else repr(value)
                if isinstance(value, float) else str(value))
            assert cell == expected, (name, cell, value)


def test_robustness_statistics_and_a_seed_that_reproduces(client: httpx.Client) -> None:
    spec = {"kind": "robustness", "base": {**BASE, "duration_s": 2.0}, "samples": 24, "seed": 5,
            "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 10},
                          {"path": "plant.m_c_kg", "dist": "normal", "mean": 93, "sd": 5,
                           "low": 70, "high": 120}],
            "constraints": [{"metric": "pitch.peak_accel_g", "op": "<=", "value": 0.7}]}
    a, b = run_study(client, spec), run_study(client, spec)
    rows_a, rows_b = members(client, a["id"]), members(client, b["id"])
    assert rows_a == rows_b and len(rows_a) == 24
    mc = np.array([float(r["plant.m_c_kg"]) for r in rows_a])
    assert (mc >= 70).all() and (mc <= 120).all()
    acc = np.array([float(r["pitch.peak_accel_g"]) for r in rows_a])
    s = a["summary"]["pitch.peak_accel_g"]
    assert [s["p5"], s["p50"], s["p95"]] == list(np.percentile(acc, [5, 50, 95]))
    assert s["worst"] == acc.max() and s["mean"] == pytest.approx(acc.mean(), rel=1e-15)
    assert a["violations"]["pitch.peak_accel_g <= 0.7"] == float(np.mean(acc > 0.7))
    # the peak acceleration is the reverse jolt |(B K)_11| v, falling as 1/m_c: m_c drives it
    assert a["sensitivity"]["pitch.peak_accel_g"]["ranking"][0] == "plant.m_c_kg"
    assert a["base_run"]["share_url"].endswith(a["base_run"]["run_id"])


def test_tune_beats_model1_meets_constraints_and_agrees_with_a_grid(
        client: httpx.Client) -> None:
    tune = run_study(client, {"kind": "tune", "base": FIG5, "parameters": R_PARAMS,
                              "samples": 120, "batch": 12, "seed": 1,
                              "objective": {"metric": "pitch.settling_time_s",
                                            "goal": "minimize"},
                              "constraints": CONSTRAINTS})
    assert tune["status"] == "done", tune
    best = tune["best"]
    run = client.get(f"/api/v1/runs/{best['run_id']}", params={"output_hz": 1}).json()
    got = flat_metrics(run["metrics"])
    assert got["pitch.zmp_margin_min_norm"] >= 0.3 and got["pitch.peak_accel_g"] <= 0.5
    assert got["arm.status"] == "ok"
    assert run["scenario"]["pitch"]["R"][0][0] == best["parameters"]["pitch.R[0][0]"]
    model1 = flat_metrics(client.post("/api/v1/runs", json=FIG5,
                                      params={"output_hz": 1}).json()["metrics"])
    assert got["pitch.settling_time_s"] < model1["pitch.settling_time_s"]
    assert client.get(best["share_url"].replace(client.base_url.__str__(), "")).status_code == 200
    # a dense grid of the same two parameters: the tuner is within one grid step of its best
    n = 12
    grid = run_study(client, {"kind": "sweep", "base": FIG5, "parameters": R_PARAMS,
                              "grid": [n, n], "objective": {"metric": "pitch.settling_time_s",
                                                           "goal": "minimize"},
                              "constraints": CONSTRAINTS})
    g = grid["best"]
    step = {p["path"]: (np.log10(p["high"]) - np.log10(p["low"])) / (n - 1) for p in R_PARAMS}
    assert best["objectives"]["pitch.settling_time_s"] <= \
        g["objectives"]["pitch.settling_time_s"] + 0.05
    near = [abs(np.log10(best["parameters"][k]) - np.log10(g["parameters"][k])) <= 2 * step[k]
            for k in step]
    assert all(near) or best["objectives"]["pitch.settling_time_s"] < \
        g["objectives"]["pitch.settling_time_s"]


def test_bad_specs_are_422_naming_the_field(client: httpx.Client) -> None:
    cases = [({"kind": "sweep", "samples": 2, "parameters": [
        {"path": "arm.payload_kg", "low": 0, "high": 99}]}, "parameters[0].high"),
        ({"kind": "tune", "samples": 2, "parameters": R_PARAMS,
          "objective": {"metric": "pitch.fastness", "goal": "minimize"}}, "objective.metric"),
        ({"kind": "robustness", "samples": 200_001, "uncertain": [
            {"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 1}]}, "samples"),
        ({"kind": "robustness", "samples": 2, "uncertain": [
            {"path": "plant.m_c_kg", "dist": "normal", "sd": 3}]}, "uncertain[0].mean")]
    for spec, field in cases:
        r = client.post("/api/v1/studies", json=spec)
        assert r.status_code == 422, r.text
        assert r.json()["errors"][0]["field"] == field
    assert client.get("/api/v1/studies/aaaaaaaaaaaaaaaa").status_code == 404


def test_unreachable_scheduler_is_503_within_seconds(tmp_path: Path) -> None:
    port = free_port()  # nothing listens there
    live = LiveServer(tmp_path, "--scheduler", f"tcp://127.0.0.1:{port}")
    try:
        t0 = time.monotonic()
        r = httpx.post(f"{live.url}/api/v1/studies", timeout=30, json={
            "kind": "sweep", "samples": 2, "parameters": R_PARAMS})
        assert r.status_code == 503 and time.monotonic() - t0 < 10
        assert f"127.0.0.1:{port}" in r.json()["message"]
        assert httpx.get(f"{live.url}/api/v1/studies").json()["items"] == []
    finally:
        live.stop()


def test_sigkill_leaves_it_interrupted_and_resume_completes(tmp_path: Path) -> None:
    spec = {"kind": "robustness", "base": {**BASE, "duration_s": 6.0}, "samples": 400,
            "seed": 3, "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0,
                                      "high": 10}]}
    live = LiveServer(tmp_path, "--workers", "2")
    sid = httpx.post(f"{live.url}/api/v1/studies", json=spec, timeout=60).json()["id"]
    deadline = time.monotonic() + 120
    while httpx.get(f"{live.url}/api/v1/studies/{sid}").json()["progress"]["done"] == 0:
        assert time.monotonic() < deadline
        time.sleep(0.1)
    live.kill()
    live = LiveServer(tmp_path, "--workers", "2")
    try:
        with httpx.Client(base_url=live.url, timeout=60) as c:
            body = c.get(f"/api/v1/studies/{sid}").json()
            assert body["status"] == "interrupted"
            kept = body["progress"]["done"]
            assert 0 < kept < 400 and len(members(c, sid)) == kept
            assert c.post(f"/api/v1/studies/{sid}/resume").status_code == 200
            while (body := c.get(f"/api/v1/studies/{sid}").json())["status"] in (
                    "queued", "running"):
                time.sleep(0.3)
            assert body["status"] == "done" and body["progress"]["done"] == 400
            rows = members(c, sid)
            assert [int(r["index"]) for r in rows] == list(range(400))
    finally:
        live.stop()


def test_the_python_client_runs_a_study_with_progress(server: LiveServer,
                                                      client: httpx.Client) -> None:
    from kdmr_client import Client

    seen: list[tuple[str, int, int]] = []
    spec = {"kind": "sweep", "base": {**BASE, "duration_s": 2.0}, "seed": 3, "grid": [3],
            "parameters": [{"path": "arm.payload_kg", "low": 0.0, "high": 10.0}]}
    with Client(server.url) as kdmr:
        study = kdmr.study(spec, poll_s=0.05, progress=lambda s: seen.append(
            (s.status, s.progress.done, s.progress.total)))
    assert study.status == "done" and study.progress.done == study.progress.total == 3
    assert seen[-1] == ("done", 3, 3) and all(total == 3 for _, _, total in seen)
    assert [d for _, d, _ in seen] == sorted(d for _, d, _ in seen)  # progress only grows
    assert study.model_dump(mode="json") == client.get(f"/api/v1/studies/{study.id}").json()
    assert len(members(client, study.id)) == 3
