"""The dashboard in a real browser: headless Debian Chromium driven by Playwright."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from browser import (
    browser_pages,
    metric,
    ready_run,
    set_slider,
    share,
    slider_input,
    slider_thumb,
    view_canvas,
)
from conftest import LiveServer
from playwright.sync_api import Page

pytestmark = [pytest.mark.browser, pytest.mark.server]
SHOTS = Path(__file__).resolve().parents[1] / "build" / "screenshots"


def test_change_a_gain_and_see_the_metric_change(live_server: LiveServer,
                                                 api: httpx.Client) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    with browser_pages(1) as (page,):
        page.goto(live_server.url + "/")
        first = ready_run(page)
        assert metric(page, "peak |a| [g]") == "0.700"
        set_slider(page, "log10 R f", -3, nth=0)  # pitch force weight
        second = ready_run(page, not_id=first)
        body = api.post("/api/v1/runs", json={"pitch": {"R": [[1e-3, 0], [0, 100]]}}).json()
        assert second == body["id"]
        expected = f"{body['metrics']['pitch']['peak_accel_g']:.3f}"
        assert expected != "0.700"
        page.wait_for_function("t => document.body.innerText.includes(t)", arg=expected)
        assert metric(page, "peak |a| [g]") == expected
        page.screenshot(path=str(SHOTS / "dashboard.png"))


def shared_view(page: Page) -> list[float]:
    """Press Share link; the camera position and look-at point the link carries."""
    return [float(x) for x in share(page).split("?view=")[1].split(",")[:6]]


def test_arrow_keys_move_a_focused_slider_not_the_camera(live_server: LiveServer) -> None:
    with browser_pages(1) as (page,):
        page.goto(live_server.url + "/")
        first = ready_run(page)
        page.get_by_role("button", name="Pause").click()
        before = shared_view(page)
        thumb = slider_thumb(page, "log10 R f", 0)
        thumb.focus()
        for _ in range(3):
            thumb.press("ArrowRight")
        ready_run(page, not_id=first)  # the keys reached the slider: a new run
        page.wait_for_timeout(1000)  # a moving camera would report itself by now
        assert shared_view(page) == pytest.approx(before, abs=1e-3)


def test_software_webgl_renders_the_view_at_half_resolution_unless_the_url_says(
        live_server: LiveServer) -> None:
    with browser_pages(1) as (page,):
        page.goto(live_server.url + "/")
        ready_run(page)
        view = view_canvas(page)  # this machine has no GPU: SwiftShader
        assert "fixedDpr=0.5" in view["url"]
        assert view["width"] == round(0.5 * view["cssWidth"])
        assert view["antialias"] is False
        page.goto(live_server.url + "/?fixedDpr=1")  # the user's choice wins
        ready_run(page)
        view = view_canvas(page)
        assert view["width"] == view["cssWidth"]
        assert view["antialias"] is True


def test_share_link_opens_the_same_run_with_its_gains_in_another_browser(
        live_server: LiveServer) -> None:
    with browser_pages(2) as (page, teammate):
        page.goto(live_server.url + "/")
        first = ready_run(page)
        set_slider(page, "log10 R τ", 1.5, nth=0)  # pitch torque weight 100 -> 31.6
        # each change's run in turn: the first may finish before the second is sent, and
        # its "ready" would then be taken for the tuned run (seen once on a clean clone)
        weighted = ready_run(page, not_id=first)
        set_slider(page, "v target [m/s]", 2.5, nth=0)
        tuned = ready_run(page, not_id=weighted)
        link = share(page)
        assert f"/r/{tuned}?view=" in link
        teammate.goto(link)
        assert ready_run(teammate, not_id=None) == tuned
        assert slider_input(teammate, "log10 R τ", 0).input_value() == "1.5"
        assert slider_input(teammate, "v target [m/s]", 0).input_value() == "2.5"
        assert metric(teammate, "peak |a| [g]") == metric(page, "peak |a| [g]")
        teammate.screenshot(path=str(SHOTS / "shared.png"))


def test_a_shared_runs_name_and_notes_show_and_recent_runs_open(
        live_server: LiveServer, live_api: httpx.Client) -> None:
    rid = live_api.post("/api/v1/runs", json={"preset": "paper-fig6", "duration_s": 2.0},
                        params={"output_hz": 1}).json()["id"]
    name, notes = "Fig. 6 at 2 s, for the review", "Model 2 weights; the arm leans 12 mm"
    assert live_api.patch(f"/api/v1/runs/{rid}", json={"name": name, "notes": notes,
                                                       "tags": ["review"]}).status_code == 200
    with browser_pages(2) as (page, other):
        page.goto(f"{live_server.url}/r/{rid}")
        assert ready_run(page) == rid
        for text in (name, notes, "review"):  # the record's fields, filled from the store
            page.wait_for_function("n => [...document.querySelectorAll('input, textarea')]"
                                   ".some(e => e.value === n)", arg=text)
        other.goto(f"{live_server.url}/")
        first = ready_run(other)
        other.get_by_text("Recent runs", exact=True).click()
        other.get_by_role("link", name=name).click()  # opens it in this dashboard
        other.wait_for_url(f"**/r/{rid}")
        assert ready_run(other, not_id=first if first != rid else None) == rid
        other.screenshot(path=str(SHOTS / "recent-runs.png"))
