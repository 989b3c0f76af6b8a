"""The Study tab in a real browser: refresh rate, the 3D view's frames, pick latency.

Starts ``kdmr serve``, opens the dashboard in headless Debian Chromium, and starts the
default robustness study (payload, m_c, M^/M) with ``--samples`` members, first over REST
(not shown in the page: what the cluster's workers alone cost the 3D view; it also starts the
cluster), then from the Study tab. The page records

- ``updates``: each change of the scatter's title (``N members``) while the study runs: the
  interval between redraws the browser shows (the issue asks for >= 2 a second);
- ``frames``: ``requestAnimationFrame`` intervals, the playback running, for ``--idle`` s
  before the studies, over the REST study and over the tab's (the plots' cost to the 3D
  view is the difference of the last two);

then, with the study done, clicks members in the scatter and slider tracks in turn and times
each from the pointer-down to the status naming the new run, drawn (as
``bench_dashboard.py``'s ``panels``): the pick latency against the slider latency, in the
same page.

    .venv/bin/python benchmarks/bench_study_tab.py [--samples 400] [--n 8] [--idle 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import httpx  # noqa: E402
from bench_dashboard import _ARM, _WATCH_BATCHES  # noqa: E402
from browser import READY, browser_pages, ready_run, slider_thumb  # noqa: E402
from conftest import LiveServer  # noqa: E402
from test_browser_study import type_number, wait_done  # noqa: E402

from kdmr_core import ScenarioIn, resolve  # noqa: E402

_FRAMES = """() => {
    const f = window.__frames = {t: [], on: true};
    const tick = (t) => { if (f.on) { f.t.push(t); requestAnimationFrame(tick); } };
    requestAnimationFrame(tick);
    const titles = window.__titles = [];
    const seen = {last: ""};
    setInterval(() => {
        const el = document.querySelector(".js-plotly-plot .gtitle");
        const text = el ? el.textContent : "";
        if (text !== seen.last) { titles.push([performance.now(), text]); seen.last = text; }
    }, 20);
}"""

_CLICK_MEMBER = """(k) => {
    for (const el of document.querySelectorAll('.js-plotly-plot .scatterlayer .trace')) {
        const calc = el.__data__;
        if (!calc || !calc[0] || !/constraint/.test(calc[0].trace.name)) continue;
        const points = el.querySelectorAll('.point');
        if (points.length <= k) continue;
        const r = points[k].getBoundingClientRect();
        return {x: r.x + r.width / 2, y: r.y + r.height / 2};
    }
    return null;
}"""

_DRAWN = """() => {
    const p = window.__probe;
    return p.domDrawn === undefined ? null : p.domDrawn - p.down;
}"""


def rest_study(url: str, samples: int) -> None:
    """Run the tab's default robustness study over REST (the page does not show it)."""
    m_c = resolve(ScenarioIn(preset="paper-fig5")).plant.m_c_kg
    spec = {"kind": "robustness", "base": {"preset": "paper-fig5"}, "samples": samples,
            "seed": 1, "uncertain": [
                {"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 10},
                {"path": "plant.m_c_kg", "dist": "uniform", "low": 0.8 * m_c, "high": 1.2 * m_c},
                {"path": "arm.mismatch_m", "dist": "uniform", "low": 0.8, "high": 1.2}]}
    sid = httpx.post(f"{url}/api/v1/studies", json=spec, timeout=60).json()["id"]
    while httpx.get(f"{url}/api/v1/studies/{sid}").json()["status"] in ("queued", "running"):
        time.sleep(0.2)


def intervals(times: list[float]) -> list[float]:
    """Differences of consecutive times [ms]."""
    return [b - a for a, b in zip(times, times[1:], strict=False)]


def pct(values: list[float], q: float) -> float:
    """The q-quantile (nearest rank) of ``values``."""
    s = sorted(values)
    return s[min(len(s) - 1, int(q * (len(s) - 1)))]


def main() -> None:
    """Print the figures; the last lines are the headline numbers."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--n", type=int, default=8)
    parser.add_argument("--idle", type=float, default=5.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data:
        server = LiveServer(Path(data))
        try:
            with browser_pages(1) as (page,):
                page.add_init_script(_WATCH_BATCHES)
                page.goto(server.url + "/")
                rid = ready_run(page)
                page.get_by_role("tab", name="Study").click()
                type_number(page, "samples", args.samples)
                page.evaluate(_FRAMES)
                time.sleep(args.idle)
                idle = page.evaluate("() => window.__frames.t.slice()")
                page.evaluate("() => { window.__frames.t = []; }")
                # the same study over REST, not shown: the workers' own cost to the page
                rest_study(server.url, args.samples)
                rest = page.evaluate("() => window.__frames.t.slice()")
                page.evaluate("() => { window.__frames.t = []; }")
                t0 = page.evaluate("() => performance.now()")
                page.get_by_role("button", name="Start study").click()
                wait_done(page)
                run = page.evaluate("() => window.__frames.t.slice()")
                titles = page.evaluate("() => window.__titles.slice()")
                page.wait_for_timeout(2000)
                picks, slides = [], []
                track = slider_thumb(page, "log10 R f", 0).locator("xpath=..")
                for i in range(args.n):
                    for kind in ("pick", "slide"):
                        time.sleep(0.6)
                        if kind == "pick":
                            box = page.evaluate(_CLICK_MEMBER, 3 + 5 * i)
                            page.mouse.move(box["x"], box["y"])
                            page.wait_for_timeout(300)
                        else:
                            track.scroll_into_view_if_needed()
                            b = track.bounding_box()
                            box = {"x": b["x"] + b["width"] * (0.25 if i % 2 else 0.45),
                                   "y": b["y"] + b["height"] / 2}
                        page.evaluate(_ARM, [READY.pattern, rid])
                        page.mouse.click(box["x"], box["y"])
                        ms = page.wait_for_function(_DRAWN, timeout=60_000).json_value()
                        (picks if kind == "pick" else slides).append(float(ms))
                        rid = ready_run(page, not_id=rid)
        finally:
            server.stop()
    running = [(t, text) for t, text in titles if t >= t0]
    gaps = intervals([t for t, _ in running])
    print(f"scatter redraws while running: {len(running)}; titles "
          + ", ".join(text for _, text in running[:12]) + (" ..." if len(running) > 12 else ""))
    print(f"scatter_update_interval_median_ms: {statistics.median(gaps):.0f} "
          f"(p90 {pct(gaps, 0.9):.0f}, max {max(gaps):.0f})")
    fi, fr, fq = intervals(idle), intervals(run), intervals(rest)
    first = next((t for t, text in running if not text.startswith("0 ")), t0)
    print(f"start_to_first_members_s: {(first - t0) / 1000:.1f} (a first study starts the "
          "cluster's workers)")
    steady = intervals([t for t in run if t > first + 500])
    print(f"frame_interval_idle_median_ms: {statistics.median(fi):.1f} (p90 {pct(fi, 0.9):.1f},"
          f" max {max(fi):.0f}; {1000 / statistics.mean(fi):.1f} fps)")
    print(f"frame_interval_rest_study_not_shown_median_ms: {statistics.median(fq):.1f} "
          f"(p90 {pct(fq, 0.9):.1f}, max {max(fq):.0f}; {1000 / statistics.mean(fq):.1f} fps)")
    print(f"frame_interval_study_median_ms: {statistics.median(fr):.1f} "
          f"(p90 {pct(fr, 0.9):.1f}, max {max(fr):.0f}; {1000 / statistics.mean(fr):.1f} fps)")
    if len(steady) > 1:
        print(f"frame_interval_study_after_first_members_median_ms: "
              f"{statistics.median(steady):.1f} (p90 {pct(steady, 0.9):.1f}, max "
              f"{max(steady):.0f}; {1000 / statistics.mean(steady):.1f} fps)")
    print("pick samples (ms): " + ", ".join(f"{v:.0f}" for v in picks))
    print("slider samples (ms): " + ", ".join(f"{v:.0f}" for v in slides))
    print(f"pick_to_panels_drawn_median_ms: {statistics.median(picks):.0f}")
    print(f"slider_to_panels_drawn_median_ms: {statistics.median(slides):.0f} "
          f"(pick/slider {statistics.median(picks) / statistics.median(slides):.2f}x)")


if __name__ == "__main__":
    main()
