"""The Study tab in a real browser (headless Debian Chromium driven by Playwright).

A grid sweep of two pitch weights (R f, Q v) with an objective is started from the form;
once done, the best point (the star) is clicked in the scatter, and the sliders then hold the
best design's weights and the metrics panel its metrics (both read from the study's REST
body); the study's link opens the same study, on the Study tab, with its best member, in a
second page. A robustness study of the default form follows. Screenshots of the scatter, the
heat map and the robustness view go to build/screenshots/.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import httpx
import pytest
from browser import browser_pages, metric, ready_run, scroll_to, slider_input
from conftest import LiveServer
from playwright.sync_api import Locator, Page

pytestmark = [pytest.mark.browser, pytest.mark.server]
SHOTS = Path(__file__).resolve().parents[1] / "build" / "screenshots"
DONE = r"study ([a-z2-7]{16}) · done"


def labelled_input(page: Page, label: str) -> Locator:
    """The input in the row whose label is exactly ``label``."""
    row = page.locator("label").filter(has_text=re.compile(f"^{re.escape(label)}$")).first
    return row.locator(
        "xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first


def choose(page: Page, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label``."""
    labelled_input(page, label).click()
    page.get_by_role("option", name=option, exact=True).click()
    page.wait_for_timeout(200)  # viser's client sends one GUI message per 50 ms


def type_number(page: Page, label: str, value: float) -> None:
    """Type ``value`` into the number box labelled ``label``."""
    box = labelled_input(page, label)
    box.fill(f"{value:g}")
    box.press("Tab")
    page.wait_for_timeout(200)


def open_folder(page: Page, title: str) -> None:
    """Expand a folder of the Study tab if it is collapsed."""
    page.get_by_text(title, exact=True).click()
    page.wait_for_timeout(200)


def wait_done(page: Page, not_id: str | None = None) -> str:
    """Wait until the Study tab says ``study {id} · done`` (for another id than ``not_id``)."""
    page.wait_for_function(
        """([pattern, notId]) => {
            const m = document.body.innerText.match(new RegExp(pattern));
            return m !== null && m[1] !== notId;
        }""", arg=[DONE, not_id], timeout=180_000)
    m = re.search(DONE, page.inner_text("body"))
    assert m is not None
    return m.group(1)


def plot(page: Page, trace_name: str) -> Locator:
    """The Plotly figure that has a trace named ``trace_name`` (waits for it)."""
    page.wait_for_function(
        """(name) => [...document.querySelectorAll('.js-plotly-plot')].some(
            (gd) => (gd.data || []).some((t) => t.name === name))""",
        arg=trace_name, timeout=60_000)
    return page.locator(".js-plotly-plot").filter(
        has=page.locator(f"text='{trace_name}'")).first


def titled(page: Page, title: str) -> Locator:
    """The Plotly figure titled ``title``."""
    found = page.locator(".js-plotly-plot").filter(
        has=page.locator(".gtitle", has_text=title)).first
    found.wait_for(timeout=60_000)
    return found


def click_point(page: Page, trace_name: str) -> None:
    """Click the first point of trace ``trace_name`` with the mouse."""
    box = page.evaluate(
        """(name) => {
            for (const el of document.querySelectorAll('.js-plotly-plot .scatterlayer .trace')) {
                const calc = el.__data__;  // plotly's calcdata of the trace (d3's datum)
                if (!calc || !calc[0] || calc[0].trace.name !== name) continue;
                const point = el.querySelector('.point');
                point.scrollIntoView({block: "center"});  // a screenshot may have scrolled
                const r = point.getBoundingClientRect();
                return {x: r.x + r.width / 2, y: r.y + r.height / 2};
            }
            return null;
        }""", trace_name)
    assert box is not None, f"no trace {trace_name!r}"
    page.wait_for_timeout(300)  # the scroll settles
    page.mouse.move(box["x"], box["y"])
    page.wait_for_timeout(300)  # plotly finds the point under the pointer on hover
    page.mouse.click(box["x"], box["y"])


def test_sweep_pick_the_best_share_it_then_a_robustness_study(
        live_server: LiveServer, api: httpx.Client) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    with httpx.Client(base_url=live_server.url, timeout=60) as rest, \
            browser_pages(2) as (page, teammate):
        page.goto(live_server.url + "/")
        first = ready_run(page)
        page.get_by_role("button", name="Pause").click()
        page.get_by_role("tab", name="Study").click()
        choose(page, "kind", "sweep")
        type_number(page, "samples", 4)
        labelled_input(page, "grid (sweep)").check()
        open_folder(page, "Design parameters (sweep, tune)")
        choose(page, "param 1", "pitch R f")
        choose(page, "param 2", "pitch Q v")
        open_folder(page, "Objective and constraints")
        choose(page, "objective", "pitch.settling_time_s")
        page.get_by_role("button", name="Start study").click()
        sid = wait_done(page)
        study = rest.get(f"/api/v1/studies/{sid}").json()
        assert study["kind"] == "sweep" and study["progress"]["done"] == 16
        best = study["best"]
        assert best is not None
        plot(page, "best")  # x: the first parameter, y: the objective; the star stands apart
        click_point(page, "best")
        assert ready_run(page, not_id=first) == best["run_id"]
        for path, label in (("pitch.R[0][0]", "log10 R f"), ("pitch.Q[0][0]", "log10 Q v")):
            shown = float(slider_input(page, label, 0).input_value())
            assert shown == pytest.approx(math.log10(best["parameters"][path]), abs=0.006)
        peak = best["metrics"]["pitch.peak_accel_g"]
        page.wait_for_function("t => document.body.innerText.includes(t)", arg=f"{peak:.3f}")
        assert metric(page, "peak |a| [g]") == f"{peak:.3f}"
        assert metric(page, "settling [s]") == \
            f"{best['metrics']['pitch.settling_time_s']:.2f}"
        choose(page, "x", "pitch.peak_accel_g")  # two metrics, both lower-better: a front
        plot(page, "Pareto front")
        plot(page, "best").screenshot(path=str(SHOTS / "study-scatter.png"))
        page.locator(".js-plotly-plot").filter(has=page.locator(".heatmaplayer")).first \
            .screenshot(path=str(SHOTS / "study-heatmap.png"))
        page.get_by_role("button", name="Share study").click()
        link_box = labelled_input(page, "study link")
        page.wait_for_function("el => el.value.includes('/s/')", arg=link_box.element_handle())
        link = link_box.input_value()
        assert link.endswith(f"/s/{sid}")
        teammate.goto(link)
        teammate.wait_for_function(  # the default run first, then the study's best member
            "t => document.body.innerText.includes(t)", arg=f"ready · run {best['run_id']}",
            timeout=90_000)
        teammate.wait_for_function("t => document.body.innerText.includes(t)",
                                   arg=f"study {sid} · done", timeout=30_000)
        plot(teammate, "best")  # on the Study tab, the study's plots drawn
        # robustness: the default form (payload, m_c, M^/M), fewer members
        choose(page, "kind", "robustness")
        choose(page, "objective", "(none)")  # y: the first constraint's metric
        type_number(page, "samples", 64)
        page.get_by_role("button", name="Start study").click()
        robust = wait_done(page, not_id=sid)
        body = rest.get(f"/api/v1/studies/{robust}").json()
        top = body["sensitivity"]["arm.zmp_floor_margin_min_norm"]["ranking"][0]
        page.wait_for_function("t => document.body.innerText.includes(t)",
                               arg=f"most influential on arm.zmp_floor_margin_min_norm: {top}")
        titled(page, "arm.zmp_floor_margin_min_norm: 64 members").screenshot(
            path=str(SHOTS / "study-histogram.png"))
        bars = titled(page, "what matters for arm.zmp_floor_margin_min_norm")
        ranking = body["sensitivity"]["arm.zmp_floor_margin_min_norm"]["ranking"]
        # a bar per uncertain parameter, each named on the axis (a numeric axis drew none)
        assert bars.locator(".barlayer .point").count() == len(ranking)
        assert sorted(bars.locator(".ytick text").all_text_contents()) == sorted(ranking)
        bars.screenshot(path=str(SHOTS / "study-sensitivity.png"))
        page.get_by_text("violation probabilities", exact=False).scroll_into_view_if_needed()
        page.screenshot(path=str(SHOTS / "study-robustness.png"))
        page.get_by_role("tab", name="ZMP").click()
        scroll_to(page.get_by_text("ZMP x, study p5–p95").first)
        page.screenshot(path=str(SHOTS / "study-envelope.png"))


def test_a_study_link_opens_after_a_restart(tmp_path: Path) -> None:
    """A study stored by one server opens in the dashboard of the next, best member loaded."""
    spec = {"kind": "sweep", "base": {"duration_s": 1.0}, "grid": [3],
            "parameters": [{"path": "arm.kp_x", "low": 50, "high": 400, "scale": "log"}],
            "objective": {"metric": "arm.ee_error_peak_x_m", "goal": "minimize"}}
    first = LiveServer(tmp_path)
    try:
        sid = httpx.post(f"{first.url}/api/v1/studies", json=spec, timeout=60).json()["id"]
        while httpx.get(f"{first.url}/api/v1/studies/{sid}").json()["status"] != "done":
            time.sleep(0.2)
        best = httpx.get(f"{first.url}/api/v1/studies/{sid}").json()["best"]
    finally:
        first.stop()
    second = LiveServer(tmp_path)
    try:
        with browser_pages(1) as (page,):
            page.goto(f"{second.url}/s/{sid}")
            page.wait_for_function("t => document.body.innerText.includes(t)",
                                   arg=f"ready · run {best['run_id']}", timeout=90_000)
            page.wait_for_function("t => document.body.innerText.includes(t)",
                                   arg=f"study {sid} · done", timeout=30_000)
            plot(page, "best")
            kp = float(slider_input(page, "log10 Kp X [1/s²]").input_value())
            assert kp == pytest.approx(math.log10(best["parameters"]["arm.kp_x"]), abs=0.006)
    finally:
        second.stop()
