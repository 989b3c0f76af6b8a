"""The dashboard's Design tab, exact weights, Bryson's rule, the axis controller and the gains
download, over its websocket (as a browser speaks to it), against the REST API."""

from __future__ import annotations

import re
from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from conftest import LiveServer
from viser_protocol import ViserTestClient

pytestmark = pytest.mark.server

READY = re.compile(r"\*\*ready\*\* · run `([a-z2-7]{16})`")


def ready_id(client: ViserTestClient) -> str | None:
    m = READY.search(client.markdown_with("**ready**") or "")
    return m.group(1) if m else None


def design_html(client: ViserTestClient) -> str:
    return next(e["props"]["content"] for e in client.gui.values()
                if e["type"] == "GuiHtmlMessage" and "K<sub>d</sub>" in e["props"]["content"])


def new_run(client: ViserTestClient, before: str | None) -> str:
    client.wait_for(lambda: ready_id(client) not in (None, before))
    client.pump(0.5)
    rid = ready_id(client)
    assert rid is not None
    return rid


@pytest.fixture()
def dash(live_server: LiveServer) -> Iterator[ViserTestClient]:
    client = ViserTestClient(live_server.url.replace("http://", "ws://") + "/")
    client.wait_for(lambda: ready_id(client) is not None)
    client.wait_for(lambda: any("K<sub>d</sub>" in (e["props"].get("content") or "")
                                for e in client.gui.values()))
    yield client
    client.close()


def test_design_table_shows_the_rest_design_and_follows_the_slider(
        dash: ViserTestClient, api: httpx.Client) -> None:
    """The table holds the REST lqr block's K, K_d, poles and margins of the same run; moving
    R f changes the poles, while the s-plane note keeps the RHP zero at +sqrt(g/l)."""
    first = ready_id(dash)
    body = api.post("/api/v1/runs", json={"preset": "paper-fig5"}, params={"output_hz": 1}).json()
    assert body["id"] == first
    html = design_html(dash)
    pitch = body["lqr"]["pitch"]
    assert f"{pitch['K'][0][1]:.4g}" in html and f"{pitch['K_discrete'][0][1]:.4g}" in html
    assert f"{pitch['margins'][0]['phase_margin_deg']:.1f}" in html
    assert f"{body['lqr']['roll']['poles'][0]['damping']:.3f}" in html
    rhp = np.sqrt(body["scenario"]["plant"]["g_mps2"] / body["scenario"]["plant"]["l_m"])
    note = f"RHP zero of v/f at +{rhp:.4g} 1/s"
    assert note in (dash.markdown_with("RHP zero") or "")
    dash.set_value(dash.find("log10 R f", 0), -3.0)
    second = new_run(dash, first)
    moved = api.post("/api/v1/runs", json={"preset": "paper-fig5", "pitch": {
        "R": [[1e-3, 0.0], [0.0, 100.0]]}}, params={"output_hz": 1}).json()
    assert moved["id"] == second
    slow = moved["lqr"]["pitch"]["poles"][0]
    assert f"{slow['re']:.4g}" in design_html(dash) and f"{slow['re']:.4g}" not in html
    assert note in (dash.markdown_with("RHP zero") or "")


def test_exact_weights_with_off_diagonals_run_like_rest(dash: ViserTestClient,
                                                        api: httpx.Client) -> None:
    first = ready_id(dash)
    dash.set_value(dash.find("Q exact", 1), "1, 0, 0.2; 0, 0, 0; 0.2, 0, 0.5")  # roll
    dash.set_value(dash.find("R exact", 1), "1e-5, 0; 0, 2e-5")
    dash.pump(0.3)
    dash.set_value(dash.find("Apply exact Q, R", 1), True)
    rid = new_run(dash, first)
    body = api.post("/api/v1/runs", json={"roll": {
        "Q": [[1, 0, 0.2], [0, 0, 0], [0.2, 0, 0.5]], "R": [[1e-5, 0], [0, 2e-5]]}},
        params={"output_hz": 1}).json()
    assert body["id"] == rid
    dash.set_value(dash.find("Q exact", 1), "1, 0, 0.2; 0, 0, 0; 0, 0, 0.5")
    dash.pump(0.3)
    dash.set_value(dash.find("Apply exact Q, R", 1), True)
    dash.wait_for(lambda: dash.markdown_with("must be symmetric") is not None)
    assert "roll.Q" in (dash.markdown_with("must be symmetric") or "")
    assert ready_id(dash) is None or ready_id(dash) == rid  # the last good run stays


def test_brysons_rule_sets_the_weights(dash: ViserTestClient, api: httpx.Client) -> None:
    """|v err| 0.5, |phi| 0.1, |f| 200, |tau| 50 on roll: Q = diag(4, 100, 0),
    R = diag(1/40000, 1/2500), the run REST makes of those weights."""
    first = ready_id(dash)
    dash.set_value(dash.find("axis"), "roll")
    for label, value in (("|v error| max [m/s]", 0.5), ("|φ| max [rad] (0: free)", 0.1),
                         ("|φ̇| max [rad/s] (0: free)", 0.0), ("|f| max [N]", 200.0),
                         ("|τ| max [N·m]", 50.0)):
        dash.set_value(dash.find(label), value)
    dash.pump(0.3)
    dash.set_value(dash.find("Set Q, R from the limits"), True)
    rid = new_run(dash, first)
    Q = [[1 / 0.5**2, 0, 0], [0, 1 / 0.1**2, 0], [0, 0, 0]]  # 4, 100 (to rounding), 0
    R = [[1 / 200.0**2, 0], [0, 1 / 50.0**2]]
    body = api.post("/api/v1/runs", json={"roll": {"Q": Q, "R": R}},
                    params={"output_hz": 1}).json()
    assert body["id"] == rid
    assert dash.gui[dash.find("Q exact", 1)]["value"] == (
        f"4, 0, 0; 0, {1 / 0.1**2!r}, 0; 0, 0, 0")
    assert body["scenario"]["roll"]["Q"][1][1] == pytest.approx(100.0, rel=1e-15)


def test_discrete_controller_and_download_of_its_header(dash: ViserTestClient,
                                                        api: httpx.Client) -> None:
    """controller discrete at 100 Hz on pitch is the REST run with those fields, and Download
    gains sends this browser that run's C header, byte for byte the REST gains.h."""
    first = ready_id(dash)
    dash.set_value(dash.find("controller", 0), "discrete")
    dash.pump(0.2)
    second = new_run(dash, first)
    dash.set_value(dash.find("control rate [Hz]", 0), "100")
    rid = new_run(dash, second)
    body = api.post("/api/v1/runs", json={"preset": "paper-fig5", "pitch": {
        "controller": "discrete", "control_rate_hz": 100.0}}, params={"output_hz": 1}).json()
    assert body["id"] == rid
    assert "lqrd at 10 ms" in design_html(dash)
    dash.set_value(dash.find("gains format"), "c")
    dash.pump(0.2)
    dash.set_value(dash.find("Download gains"), True)
    name = f"kdmr-gains-{rid}.h"
    dash.wait_for(lambda: name in dash.downloaded())
    assert dash.downloaded()[name].decode() == api.get(f"/api/v1/runs/{rid}/gains.h").text


def test_a_shared_run_with_a_given_gain_says_so_and_a_weight_designs_again(
        live_server: LiveServer, live_api: httpx.Client) -> None:
    """A run whose pitch runs the base's gain on a 60 kg cart (a study member's nominal gain),
    opened from its link: the panel and the Design table name the given gain; moving a pitch
    weight designs from the weights again (the REST run of the same fields without K)."""
    K = live_api.post("/api/v1/runs", params={"output_hz": 1},
                      json={"preset": "paper-fig5"}).json()["lqr"]["pitch"]["K"]
    member = {"preset": "paper-fig5", "plant": {"m_c_kg": 60.0}, "pitch": {"K": K}}
    rid = live_api.post("/api/v1/runs", params={"output_hz": 1}, json=member).json()["id"]
    url = live_server.url.replace("http://", "ws://") + "/"
    client = ViserTestClient(url, local_storage={"run": rid})
    try:
        client.wait_for(lambda: ready_id(client) == rid, timeout_s=60)
        client.pump(0.5)
        assert "runs a given gain K = [-182.6, -3161" in (
            client.markdown_with("runs a given gain") or "")
        html = design_html(client)
        assert "K given f" in html and "not of the given K" in html
        client.set_value(client.find("log10 Q v", 0), 0.5)
        moved = new_run(client, rid)
        body = live_api.post("/api/v1/runs", params={"output_hz": 1}, json={
            "preset": "paper-fig5", "plant": {"m_c_kg": 60.0},
            "pitch": {"Q": [[10**0.5, 0, 0], [0, 0, 0], [0, 0, 0]]}}).json()
        assert moved == body["id"]
        assert client.markdown_with("runs a given gain") is None
        assert "K given" not in design_html(client)
    finally:
        client.close()


def test_a_gain_typed_in_runs_as_rest_runs_it_and_empty_designs_again(
        dash: ViserTestClient, live_api: httpx.Client) -> None:
    """'K given' + 'Run this K' runs that gain (the REST run with pitch.K); a 2x2 is refused
    naming pitch.K; an empty field runs the LQR design of Q, R again."""
    first = ready_id(dash)
    K = [[-250.0, -3000.0, -500.0], [0.001, 0.01, 0.002]]
    dash.set_value(dash.find("K given", 0), "-250, -3000, -500; 0.001, 0.01, 0.002")
    dash.pump(0.2)
    dash.set_value(dash.find("Run this K", 0), True)
    given = new_run(dash, first)
    body = live_api.post("/api/v1/runs", params={"output_hz": 1},
                         json={"preset": "paper-fig5", "pitch": {"K": K}}).json()
    assert given == body["id"]
    assert "runs a given gain K = [-250, -3000, -500" in (
        dash.markdown_with("runs a given gain") or "")
    dash.set_value(dash.find("K given", 0), "1, 2; 3, 4")
    dash.pump(0.2)
    dash.set_value(dash.find("Run this K", 0), True)
    dash.wait_for(lambda: "pitch.K" in (dash.markdown_with("⚠") or ""))
    dash.set_value(dash.find("K given", 0), "")
    dash.pump(0.2)
    dash.set_value(dash.find("Run this K", 0), True)
    plain = new_run(dash, given)
    assert plain == live_api.post("/api/v1/runs", params={"output_hz": 1},
                                  json={"preset": "paper-fig5"}).json()["id"]
    assert dash.markdown_with("runs a given gain") is None
