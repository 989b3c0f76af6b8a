"""The dashboard over its websocket, as a browser would speak to it (through the relay)."""

from __future__ import annotations

import re
from collections.abc import Iterator

import httpx
import pytest
from conftest import LiveServer
from viser_protocol import ViserTestClient

from web.playback import PLAYBACK_QUIET_S

pytestmark = pytest.mark.server

READY = re.compile(r"\*\*ready\*\* · run `([a-z2-7]{16})`")


def ready_id(client: ViserTestClient) -> str | None:
    text = client.markdown_with("**ready**")
    m = READY.search(text or "")
    return m.group(1) if m else None


@pytest.fixture()
def dash(live_server: LiveServer) -> Iterator[ViserTestClient]:
    client = ViserTestClient(live_server.url.replace("http://", "ws://") + "/")
    client.wait_for(lambda: ready_id(client) is not None)
    yield client
    client.close()


def test_slider_reruns_the_shared_service_and_updates_plots_and_scene(
        dash: ViserTestClient, api: httpx.Client) -> None:
    first = ready_id(dash)
    plots, scene = dash.uplot_updates, dash.scene_updates
    dash.set_value(dash.find("log10 R f", 0), -3.0)  # pitch force weight 3e-5 -> 1e-3
    dash.wait_for(lambda: ready_id(dash) not in (None, first))
    dash.pump(1.0)
    assert dash.uplot_updates > plots
    assert dash.scene_updates > scene
    # the REST API, given the same inputs, names the same run and reports the same metrics
    body = api.post("/api/v1/runs", json={"pitch": {"R": [[1e-3, 0.0], [0.0, 100.0]]}}).json()
    assert body["id"] == ready_id(dash)
    html = dash.html()
    assert f"{body['metrics']['pitch']['peak_accel_g']:.3f}" in html
    assert f"{body['metrics']['pitch']['undershoot_mps']:.3f}" in html


def test_playback_holds_while_a_run_is_pending_and_just_after_its_result(
        dash: ViserTestClient) -> None:
    """The browser's next frames go to the new result, not to queued animation frames."""
    clock = dash.find("t [s]")
    dash.wait_for(lambda: len(dash.value_arrivals.get(clock, [])) >= 5, timeout_s=10)  # plays
    first = ready_id(dash)
    dash.set_value(dash.find("log10 R f", 0), -3.0)
    dash.wait_for(lambda: ready_id(dash) not in (None, first))
    shown = next(t for t, text in dash.text_arrivals if f"run `{ready_id(dash)}`" in text)
    dash.pump(PLAYBACK_QUIET_S + 1.0)
    after = [t - shown for t in dash.value_arrivals[clock] if t > shown]
    assert after, "the playback resumes"
    assert min(after) > 0.8 * PLAYBACK_QUIET_S  # held for (most of) the quiet time


def test_clients_have_their_own_sliders(live_server: LiveServer) -> None:
    url = live_server.url.replace("http://", "ws://") + "/"
    a, b = ViserTestClient(url), ViserTestClient(url)
    try:
        a.wait_for(lambda: ready_id(a) is not None)
        b.wait_for(lambda: ready_id(b) is not None)
        before = ready_id(b)
        a.set_value(a.find("v target [m/s]", 0), 2.0)
        a.wait_for(lambda: ready_id(a) not in (None, before))
        b.pump(2.0)
        assert ready_id(b) == before
    finally:
        a.close()
        b.close()


def test_invalid_design_shows_the_reason_and_keeps_the_last_result(
        dash: ViserTestClient) -> None:
    good = ready_id(dash)
    html = dash.html()
    dash.set_value(dash.find("log10 Q v", 1), -6.0)  # roll: nothing weighted any more
    dash.wait_for(lambda: dash.markdown_with("not detectable") is not None)
    text = dash.markdown_with("not detectable") or ""
    assert "roll.Q" in text and "last good result" in text
    dash.pump(0.5)
    assert dash.html() == html  # the metrics of the last good run stay on screen
    assert good is not None


def uplot_series_labels(client: ViserTestClient, title: str) -> list[str]:
    entry = next(e for e in client.gui.values()
                 if e["type"] == "GuiUplotMessage" and e["props"].get("title") == title)
    return [s.get("label") for s in entry["props"]["series"]]


def test_pinned_reference_is_overlaid_then_cleared(dash: ViserTestClient) -> None:
    """A/B: pin the current run, change a gain, and both curves are on the chart."""
    title = "pitch: velocity"
    assert not any("ref" in (label or "") for label in uplot_series_labels(dash, title))
    dash.set_value(dash.find("Pin as reference (A/B)"), True)
    first = ready_id(dash)
    dash.set_value(dash.find("log10 R f", 0), -3.5)
    dash.wait_for(lambda: ready_id(dash) not in (None, first))
    dash.wait_for(lambda: "ref v" in uplot_series_labels(dash, title))
    entry = next(e for e in dash.gui.values() if e["props"].get("title") == title)
    assert len(entry["props"]["data"]) == len(entry["props"]["series"])
    assert "ref" in dash.html()  # the metrics table shows the reference column
    dash.set_value(dash.find("Clear reference"), True)
    dash.wait_for(lambda: "ref v" not in uplot_series_labels(dash, title))


def test_share_route_serves_the_dashboard_told_which_run_and_view(api: httpx.Client) -> None:
    rid = api.post("/api/v1/runs", json={"duration_s": 1.0}).json()["id"]
    page = api.get(f"/r/{rid}", params={"view": "-1.5,-1.8,1.1,0.15,0,0.3,0.5"})
    assert page.status_code == 200
    assert f'localStorage.setItem("viser-user:run", "{rid}")' in page.text
    assert '"viser-user:view", "-1.5,-1.8,1.1,0.15,0,0.3,0.5"' in page.text
    for bad in ("1,2,3", "1,2,3,4,5,6,x", '1,2,3,4,5,6,7");alert(1);("'):
        r = api.get(f"/r/{rid}", params={"view": bad})
        assert r.status_code == 422
        assert r.json()["errors"][0]["field"] == "view"


def test_cct_gain_slider_runs_the_arm_like_rest(dash: ViserTestClient,
                                                api: httpx.Client) -> None:
    first = ready_id(dash)
    dash.set_value(dash.find("log10 Kp X [1/s²]"), 2.0)  # Kp X 200 -> 100
    dash.wait_for(lambda: ready_id(dash) not in (None, first))
    body = api.post("/api/v1/runs", json={"arm": {"kp_x": 100.0}}).json()
    assert body["id"] == ready_id(dash)
    error_mm = 1000 * body["metrics"]["arm"]["ee_error_peak_x_m"]
    assert f"{error_mm:.2f} /" in dash.html()


def test_a_diverged_arm_is_shown_as_such(dash: ViserTestClient) -> None:
    """CCT gains far too stiff for the 1 kHz loop: the run ends early and says so."""
    dash.set_value(dash.find("log10 Kp X [1/s²]"), 5.0)
    dash.pump(0.3)
    dash.set_value(dash.find("log10 Kv X [1/s]"), 3.5)
    dash.wait_for(lambda: dash.markdown_with("diverged at t =") is not None)
    assert "⚠ arm diverged" in (dash.markdown_with("diverged at t =") or "")
    assert "diverged at t =" in dash.html()


def test_download_offline_copy_sends_the_run_as_one_file(dash: ViserTestClient,
                                                         live_api: httpx.Client) -> None:
    rid = ready_id(dash)
    dash.set_value(dash.find("Download offline copy"), True)
    name = f"kdmr-run-{rid}.html"
    dash.wait_for(lambda: name in dash.downloaded(), timeout_s=90)
    page = dash.downloaded()[name].decode()
    assert live_api.get(f"/api/v1/runs/{rid}").status_code == 200  # stored on the way
    served = live_api.get(f"/r/{rid}/offline.html").text  # the same copy REST serves
    assert page.startswith("<!doctype html>") and "srcdoc=" in page
    assert f"3D playback of run {rid}" in page
    assert abs(len(page) - len(served)) < 0.01 * len(served)


def html_with(client: ViserTestClient, text: str) -> str | None:
    """Content of the HTML element that contains ``text``, if one does."""
    return next((e["props"].get("content") for e in client.gui.values()
                 if e["type"] == "GuiHtmlMessage" and text in (e["props"].get("content") or "")),
                None)


def test_save_record_stores_the_run_with_its_name_notes_and_tags(
        dash: ViserTestClient, live_api: httpx.Client, live_server: LiveServer) -> None:
    rid = ready_id(dash)
    dash.set_value(dash.find("name"), "Fig. 5 stop, stiffer wrist")
    dash.set_value(dash.find("notes"), "for the lab test\nsecond line")
    dash.set_value(dash.find("tags"), "lab, v2, lab")
    dash.pump(0.3)
    dash.set_value(dash.find("Save record"), True)
    dash.wait_for(lambda: dash.markdown_with(f"saved · run `{rid}`") is not None)
    body = live_api.get(f"/api/v1/runs/{rid}", params={"output_hz": 1}).json()
    assert (body["name"], body["notes"], body["tags"]) == (
        "Fig. 5 stop, stiffer wrist", "for the lab test\nsecond line", ["lab", "v2"])
    dash.wait_for(lambda: html_with(dash, "Fig. 5 stop, stiffer wrist") is not None)
    recent = html_with(dash, "Fig. 5 stop, stiffer wrist") or ""
    assert f"/r/{rid}'" in recent and "<code>lab</code>" in recent  # a link that opens it
    dash.set_value(dash.find("tags"), "not a tag!")
    dash.pump(0.3)
    dash.set_value(dash.find("Save record"), True)
    dash.wait_for(lambda: dash.markdown_with("tags") is not None and
                  dash.markdown_with("⚠") is not None)
    assert live_api.get(f"/api/v1/runs/{rid}", params={"output_hz": 1}).json()["tags"] == [
        "lab", "v2"]  # refused: nothing changed
