"""The dashboard's Study tab over its websocket: start a study from the GUI, watch, pick.

The members the tab plots are checked against the study's own member table from the REST
API (``members.csv``): every member that ran is a point, split into "meets every
constraint" and "violates a constraint" by the constraints evaluated here on the CSV.
"""

from __future__ import annotations

import base64
import csv
import io
import json
import re
import time
from collections.abc import Iterator
from contextlib import closing
from typing import Any

import httpx
import numpy as np
import pytest
from conftest import LiveServer
from test_dashboard_protocol import ready_id
from viser_protocol import ViserTestClient

from web.study_panels import SRC_R2_MIN

pytestmark = pytest.mark.server


@pytest.fixture()
def dash(live_server: LiveServer) -> Iterator[ViserTestClient]:
    """A dashboard client whose first run is shown."""
    with closing(ViserTestClient(f"ws{live_server.url.removeprefix('http')}/")) as client:
        client.wait_for(lambda: ready_id(client) is not None)
        yield client

HEADER = re.compile(r"study `([a-z2-7]{16})` · (\w+)")
SAMPLES = 48


def header(client: ViserTestClient) -> tuple[str, str] | None:
    m = HEADER.search(client.markdown_with("study `") or "")
    return (m.group(1), m.group(2)) if m else None


def figure(client: ViserTestClient, trace_name: str) -> dict[str, Any] | None:
    """The Plotly figure (as sent) that has a trace named ``trace_name``."""
    for e in client.gui.values():
        text = e["props"].get("_plotly_json_str") or ""
        if text and e["props"].get("visible", True):
            fig = json.loads(text)
            if any(t.get("name") == trace_name for t in fig["data"]):
                return fig
    return None


def typed(value: Any) -> list[Any]:
    """A figure's array as a list (Plotly sends numpy arrays as base64 typed arrays)."""
    if isinstance(value, dict) and "bdata" in value:
        return np.frombuffer(base64.b64decode(value["bdata"]), dtype=value["dtype"]).tolist()
    return list(value)


def trace(fig: dict[str, Any], name: str) -> dict[str, Any]:
    """The trace ``name`` of a figure, its arrays as lists."""
    found = next(t for t in fig["data"] if t.get("name") == name)
    return {k: typed(v) if k in ("x", "y", "customdata") else v for k, v in found.items()}


def start_study(dash: ViserTestClient, samples: int) -> str:
    """Set the sample count, press Start study; the new study's id."""
    dash.set_value(dash.find("samples"), samples)
    dash.pump(0.3)  # the browser's throttle: one GUI message per 50 ms
    dash.set_value(dash.find("Start study"), True)
    dash.wait_for(lambda: header(dash) is not None, timeout_s=60)
    found = header(dash)
    assert found is not None
    return found[0]


def test_a_robustness_study_from_the_gui_fills_in_and_ends_with_its_scatter(
        dash: ViserTestClient, live_api: httpx.Client) -> None:
    """Default form: payload 0-10 kg, m_c ±20 %, M^/M ±20 %; floor ZMP margin >= 0.3,
    within the supply voltage, no divergence."""
    bar = next(u for u, e in dash.gui.items() if e["type"] == "GuiProgressBarMessage")
    sid = start_study(dash, SAMPLES)
    dash.wait_for(lambda: header(dash) == (sid, "done"), timeout_s=120)
    dash.wait_for(lambda: figure(dash, "meets every constraint") is not None, timeout_s=30)
    dash.pump(1.0)
    counts = [t for _, t in dash.text_arrivals if f"/ {SAMPLES} members" in t]
    assert any(f"{SAMPLES} / {SAMPLES} members" in t for t in counts)
    assert any(f"{SAMPLES} / {SAMPLES}" not in t for t in counts), "progress before the end"
    assert dash.gui[bar]["value"] == pytest.approx(100.0)
    study = live_api.get(f"/api/v1/studies/{sid}").json()
    assert study["kind"] == "robustness" and study["progress"]["done"] == SAMPLES
    assert [u["path"] for u in study["spec"]["uncertain"]] == [
        "arm.payload_kg", "plant.m_c_kg", "arm.mismatch_m"]
    rows = list(csv.DictReader(io.StringIO(live_api.get(
        f"/api/v1/studies/{sid}/members.csv").text)))

    def meets(r: dict[str, str]) -> bool:
        return (r["status"] == "ok" and float(r["arm.zmp_floor_margin_min_norm"]) >= 0.3
                and r["arm.voltage_limit_exceeded"] == "false" and r["arm.status"] == "ok")

    fig = figure(dash, "meets every constraint")
    assert fig is not None
    good, bad = trace(fig, "meets every constraint"), trace(fig, "violates a constraint")
    assert sorted(good["customdata"]) == [int(r["index"]) for r in rows if meets(r)]
    assert sorted(good["customdata"] + bad["customdata"]) == [
        int(r["index"]) for r in rows if r["status"] != "failed"]
    by_index = {int(r["index"]): r for r in rows}
    first = good["customdata"][0] if good["customdata"] else bad["customdata"][0]
    x_path = fig["layout"]["xaxis"]["title"]["text"]
    assert x_path == "arm.payload_kg"
    points = good if first in good["customdata"] else bad
    k = points["customdata"].index(first)
    assert float(by_index[first][x_path]) == pytest.approx(points["x"][k], rel=1e-12)
    # the robustness view: histogram and sensitivity ranking of the y metric
    assert figure(dash, "arm.zmp_floor_margin_min_norm") is not None  # the histogram's trace
    found = study["sensitivity"]["arm.zmp_floor_margin_min_norm"]
    if "s1" in found or found["r2"] >= SRC_R2_MIN:  # S1 (64 members or more), or a good fit
        assert (f"most influential on `arm.zmp_floor_margin_min_norm`: "
                f"**{found['ranking'][0]}**") in (dash.markdown_with("most influential") or "")
    else:  # too few members for RBD-FAST, and SRCs of a poor fit rank nothing
        assert f"(R² {found['r2']:.2f})" in (dash.markdown_with("not close to linear") or "")


def study_and_pick_member_3(dash: ViserTestClient, live_api: httpx.Client) -> dict[str, str]:
    """Run the form's study (16 members), pick member 3; its row of the member table."""
    sid = start_study(dash, 16)
    dash.wait_for(lambda: header(dash) == (sid, "done"), timeout_s=120)
    rows = list(csv.DictReader(io.StringIO(live_api.get(
        f"/api/v1/studies/{sid}/members.csv").text)))
    member = next(r for r in rows if r["index"] == "3")
    before = ready_id(dash)
    dash.set_value(dash.find("pick member"), "3")
    dash.wait_for(lambda: ready_id(dash) not in (None, before), timeout_s=60)
    return member


def test_picking_a_member_loads_its_scenario_and_runs_it(
        dash: ViserTestClient, live_api: httpx.Client) -> None:
    """Member 3's run in the sliders is the run REST computes for its member request."""
    member = study_and_pick_member_3(dash, live_api)
    # the member runs the nominal gains: the base run's own LQR gains (gains: nominal)
    nominal = live_api.post("/api/v1/runs", json={"preset": "paper-fig5"}).json()["lqr"]
    body = live_api.post("/api/v1/runs", json={
        "preset": "paper-fig5", "arm": {"payload_kg": float(member["arm.payload_kg"]),
                                        "mismatch_m": float(member["arm.mismatch_m"])},
        "plant": {"m_c_kg": float(member["plant.m_c_kg"])},
        **{axis: {"K": nominal[axis]["K"]} for axis in ("pitch", "roll")}}).json()
    assert body["metrics"]["arm"]["zmp_margin_min_norm"] == pytest.approx(
        float(member["arm.zmp_margin_min_norm"]), rel=1e-12)
    assert ready_id(dash) == body["id"]
    assert f"{body['metrics']['pitch']['peak_accel_g']:.3f}" in dash.html()
    assert dash.markdown_with("runs a given gain K") is not None


def test_a_study_that_cannot_start_says_why(dash: ViserTestClient) -> None:
    dash.set_value(dash.find("kind"), "tune")  # a tune needs an objective and parameters
    dash.pump(0.3)
    dash.set_value(dash.find("Start study"), True)
    dash.wait_for(lambda: dash.markdown_with("did not start") is not None, timeout_s=30)
    assert "parameters" in (dash.markdown_with("did not start") or "")


def test_study_link_serves_the_dashboard_told_which_study(live_api: httpx.Client) -> None:
    spec = {"kind": "sweep", "base": {"duration_s": 0.5}, "grid": [2],
            "parameters": [{"path": "arm.kp_x", "low": 100, "high": 300}]}
    sid = live_api.post("/api/v1/studies", json=spec).json()["id"]
    page = live_api.get(f"/s/{sid}")
    assert f'localStorage.setItem("viser-user:study", "{sid}")' in page.text
    deadline = time.monotonic() + 60
    while live_api.get(f"/api/v1/studies/{sid}").json()["status"] != "done":
        assert time.monotonic() < deadline
        time.sleep(0.2)
    summary = live_api.get(f"/s/{sid}/summary")
    assert summary.status_code == 200 and f"study <code>{sid}</code>" in summary.text
    assert live_api.get("/s/aaaaaaaaaaaaaaaa").status_code == 404


def choose_rows(dash: ViserTestClient, **values: Any) -> None:
    """Set inputs by label (``param 1`` etc.: underscores for spaces), one GUI message each."""
    for label, value in values.items():
        dash.set_value(dash.find(label.replace("_", " ")), value)
        dash.pump(0.1)


def test_a_study_whose_members_all_fail_says_why(dash: ViserTestClient) -> None:
    """R f < 0 on every member: each run is refused (R must be positive definite)."""
    choose_rows(dash, kind="sweep", samples=3, param_1="pitch R f")
    dash.set_value(dash.find("log scale"), False)
    dash.pump(0.2)
    choose_rows(dash, param_1_low=-2.0, param_1_high=-1.0)
    dash.set_value(dash.find("Start study"), True)
    dash.wait_for(lambda: dash.markdown_with("every member failed") is not None, timeout_s=120)
    text = dash.markdown_with("every member failed") or ""
    assert "3 of 3 failed" in text and "pitch.R" in text


def test_a_cancelled_study_shows_what_it_has_and_resumes(
        dash: ViserTestClient, live_api: httpx.Client) -> None:
    sid = start_study(dash, 600)
    dash.wait_for(lambda: re.search(r"· ([1-9]\d*) / 600 members", dash.markdown_with(
        "/ 600 members") or "") is not None, timeout_s=120)
    dash.set_value(dash.find("Cancel"), True)
    dash.wait_for(lambda: header(dash) == (sid, "cancelled"), timeout_s=60)
    dash.wait_for(lambda: "Resume runs the rest" in (dash.markdown_with("cancelled:") or ""))
    done = live_api.get(f"/api/v1/studies/{sid}").json()["progress"]["done"]
    assert 0 < done < 600
    dash.wait_for(lambda: (figure(dash, "meets every constraint") or {}).get("layout", {})
                  .get("title", {}).get("text") == f"{done} members")
    resume = dash.find("Resume")
    assert dash.gui[resume]["props"]["visible"] is True
    dash.set_value(resume, True)
    dash.wait_for(lambda: header(dash) == (sid, "done"), timeout_s=180)
    assert live_api.get(f"/api/v1/studies/{sid}").json()["progress"]["done"] == 600


def test_gains_redesigned_runs_each_member_with_its_own_design(
        dash: ViserTestClient, live_api: httpx.Client) -> None:
    """With gains 'redesigned' a picked member is the REST run of its fields without K (the
    LQR designed on its own robot), and the panel names no given gain."""
    dash.set_value(dash.find("gains"), "redesigned")
    dash.pump(0.3)
    member = study_and_pick_member_3(dash, live_api)
    body = live_api.post("/api/v1/runs", params={"output_hz": 1}, json={
        "preset": "paper-fig5", "arm": {"payload_kg": float(member["arm.payload_kg"]),
                                        "mismatch_m": float(member["arm.mismatch_m"])},
        "plant": {"m_c_kg": float(member["plant.m_c_kg"])}}).json()
    assert ready_id(dash) == body["id"]
    assert body["metrics"]["arm"]["zmp_margin_min_norm"] == pytest.approx(
        float(member["arm.zmp_margin_min_norm"]), rel=1e-12)
    assert dash.markdown_with("runs a given gain K") is None
    assert "robustness · gains redesigned · 16 / 16 members" in (
        dash.markdown_with("16 / 16 members") or "")


def test_a_member_whose_nominal_design_failed_says_so_when_picked(
        live_server: LiveServer, live_api: httpx.Client) -> None:
    """A robust tune whose every candidate's weights are refused (R f / R tau < 1e-12: not
    positive definite enough): its members are failed rows, and picking one in the tab says
    why instead of loading nothing."""
    spec = {"kind": "tune", "base": {"duration_s": 1.0}, "samples": 2, "batch": 2,
            "parameters": [{"path": "pitch.R[0][0]", "low": 1e-13, "high": 5e-13}],
            "uncertain": [{"path": "plant.m_c_kg", "dist": "uniform", "low": 80, "high": 100}],
            "robust": {"samples": 2},
            "objective": {"metric": "pitch.settling_time_s", "goal": "minimize"}}
    sid = live_api.post("/api/v1/studies", json=spec).json()["id"]
    deadline = time.monotonic() + 120
    while live_api.get(f"/api/v1/studies/{sid}").json()["status"] not in ("done", "failed"):
        assert time.monotonic() < deadline
        time.sleep(0.2)
    rows = list(csv.DictReader(io.StringIO(live_api.get(
        f"/api/v1/studies/{sid}/members.csv").text)))
    assert rows and all(r["status"] == "failed" and "pitch.R" in r["reason"] for r in rows)
    url = f"ws{live_server.url.removeprefix('http')}/"
    with closing(ViserTestClient(url, local_storage={"study": sid})) as client:
        client.wait_for(lambda: header(client) is not None, timeout_s=60)
        client.set_value(client.find("pick member"), "0")
        client.wait_for(lambda: client.markdown_with("cannot be loaded") is not None,
                        timeout_s=30)
        assert "pitch.R" in (client.markdown_with("cannot be loaded") or "")
