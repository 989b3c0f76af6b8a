"""The dashboard in a real browser: headless Debian Chromium driven by Playwright."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from browser import browser_pages, metric, ready_run, set_slider
from conftest import LiveServer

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
