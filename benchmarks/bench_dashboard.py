"""Slider release -> new curves and scene, measured in a real browser (goal <= 100 ms).

Starts ``kdmr serve``, opens the dashboard in headless Debian Chromium, and moves a slider one
step at a time with the arrow keys (each press commits one value, like a release). The page
itself times it: from the keydown to the DOM update of the status line naming the new run
(which the server sets after the charts, the metrics and the scene frame were sent). The
baseline, measured in the same process, is the simulation alone (the shared service
function), so the ratio shows what the web path adds.

    .venv/bin/python benchmarks/bench_dashboard.py [--n 15]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser import READY, browser_pages, ready_run, slider_thumb  # noqa: E402
from conftest import LiveServer  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from kdmr_core.scenario import ScenarioIn, resolve  # noqa: E402
from server.service import TunerService  # noqa: E402

PAUSE = "--pause" in sys.argv
IDLE_S = next((float(a.split("=", 1)[1]) for a in sys.argv if a.startswith("--idle=")), 0.0)
QUERY = next((a.split("=", 1)[1] for a in sys.argv if a.startswith("--query=")), "")


def simulation_ms(n: int) -> list[float]:
    """Median cost of the service function alone, for the same kind of change."""
    threadpool_limits(1)
    service = TunerService(None, "")
    out = []
    for i in range(n):
        r = 10.0 ** (-4.0 + 0.05 * i)
        request = ScenarioIn(pitch={"R": [[r, 0.0], [0.0, 100.0]]})
        resolve(request)
        t0 = time.perf_counter()
        service.run(request)
        out.append(1000 * (time.perf_counter() - t0))
    return out


#: In-page probe, timed by the page: key press -> DOM update naming the new run (charts,
#: metrics and status arrive in one atomic window) -> the next frame drawn after it (the 3D
#: scene; a second requestAnimationFrame callback runs once that frame is rendered).
_PROBE = """([pattern, old]) => {
    window.__latency = null;
    const t = {};
    document.addEventListener("keydown", () => { t.down = performance.now(); },
                              {capture: true, once: true});
    const obs = new MutationObserver(() => {
        const m = document.body.innerText.match(new RegExp(pattern));
        if (m && m[1] !== old && t.down !== undefined) {
            obs.disconnect();
            const dom = performance.now() - t.down;
            requestAnimationFrame(() => requestAnimationFrame(() => {
                window.__latency = [dom, performance.now() - t.down];
            }));
        }
    });
    obs.observe(document.body, {subtree: true, childList: true, characterData: true});
}"""


def browser_ms(url: str, n: int) -> list[tuple[float, float]]:
    """One arrow-key step of a slider (one committed value) -> the page shows the new run."""
    out = []
    with browser_pages(1) as (page,):
        page.goto(url)
        rid = ready_run(page)
        if PAUSE:
            page.get_by_role("button", name="Pause").click()
        thumb = slider_thumb(page, "log10 R f", 0)
        thumb.focus()
        for i in range(n):
            if IDLE_S:  # let the previous update's render tail (viser's settle frames) end
                time.sleep(IDLE_S)
            page.evaluate(_PROBE, [READY.pattern, rid])
            thumb.press("ArrowRight" if i % 2 == 0 else "ArrowLeft")  # one step per press
            page.wait_for_function("window.__latency !== null", timeout=60_000)
            dom, frame = page.evaluate("window.__latency")
            out.append((float(dom), float(frame)))
            rid = ready_run(page, not_id=rid)
    return out


def main() -> None:
    """Print the figures; the last lines are the headline numbers."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=15)
    parser.add_argument("--pause", action="store_true", help="pause the playback first")
    parser.add_argument("--query", default="", help="page URL query, e.g. ?fixedDpr=0.5")
    parser.add_argument("--idle", type=float, default=0.0,
                        help="seconds to wait before each step (a release after a pause, "
                             "not a drag: the previous update's frames have ended)")
    args = parser.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory() as data:
        server = LiveServer(Path(data))
        try:
            samples = browser_ms(server.url + "/" + QUERY, args.n)
        finally:
            server.stop()
    sim = simulation_ms(args.n)
    panels = [d for d, _ in samples]
    e2e = [f for _, f in samples]
    e2e_med, sim_med = statistics.median(e2e), statistics.median(sim)
    print(f"browser samples, panels / scene frame (ms): "
          f"{', '.join(f'{d:.0f}/{f:.0f}' for d, f in samples)}")
    print(f"simulation_ms (baseline, service function alone): {sim_med:.1f}")
    print(f"slider_to_panels_median_ms (charts, metrics, status): {statistics.median(panels):.1f}")
    print(f"slider_to_update_p90_ms: {sorted(e2e)[int(0.9 * (len(e2e) - 1))]:.1f}")
    print(f"web_overhead_ms: {e2e_med - sim_med:.1f}")
    print(f"ratio_vs_simulation: {e2e_med / sim_med:.1f}x")
    print(f"slider_to_update_median_ms (panels and scene frame): {e2e_med:.1f} (goal <= 100)")


if __name__ == "__main__":
    main()
