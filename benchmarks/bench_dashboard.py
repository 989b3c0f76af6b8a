"""Slider release -> new curves and scene on screen, in a real browser (goal <= 100 ms).

Starts ``kdmr serve``, opens the dashboard in headless Debian Chromium, and clicks the track
of a slider (pointer down and up: one committed value, like a release), alternating between
two positions. The page times it, from the pointer-down:

- ``panels``: the status line names the new run (charts, metrics and status arrive in one
  window; the server sets the status last) and the frame after that DOM change was drawn;
- ``scene``: the first message batch with scene updates after the panels' batch has arrived
  and the frame that applied it was drawn (viser applies scene messages in the next animation
  frame; the second ``requestAnimationFrame`` callback runs once that frame is committed);
- ``update``: the later of the two: new curves *and* new scene on screen.

The baseline, in the same process, is the simulation alone (the shared service function), so
the ratio shows what the web path adds.

    .venv/bin/python benchmarks/bench_dashboard.py [--n 15] [--pause] [--idle S] [--query Q]
        [--tab Design]

``--tab`` shows that tab of the charts' panel while measuring (default: the first, Pitch);
the panels' time then includes drawing that tab's charts.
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

from browser import READY, browser_pages, ready_run, slider_thumb  # noqa: E402
from conftest import LiveServer  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from kdmr_core.scenario import ScenarioIn, resolve  # noqa: E402
from server.service import TunerService  # noqa: E402


def simulation_ms(n: int) -> list[float]:
    """Cost of the service function alone, for the same kind of change."""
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


#: Before the page's scripts: watch the batches viser's websocket worker hands the page.
_WATCH_BATCHES = """(() => {
    const Base = window.Worker;
    const probe = window.__probe = {armed: false};
    const done = (key) => requestAnimationFrame(() => requestAnimationFrame(() => {
        probe[key] = performance.now();
    }));
    window.Worker = function (...args) {
        const worker = new Base(...args);
        worker.addEventListener("message", (e) => {
            if (!probe.armed || !e.data || e.data.type !== "message_batch") return;
            const messages = e.data.messages;
            if (probe.panelsBatch === undefined && messages.some((m) =>
                    m.type === "GuiUpdateMessage" && Object.values(m.updates || {}).some(
                        (v) => typeof v === "string" && /ready\W+· run/.test(v)))) {
                probe.panelsBatch = performance.now();
            }
            if (probe.panelsBatch !== undefined && probe.sceneBatch === undefined &&
                    messages.some((m) => !m.type.startsWith("Gui"))) {
                probe.sceneBatch = performance.now();
                done("sceneDrawn");
            }
        });
        return worker;
    };
    window.Worker.prototype = Base.prototype;
})();"""

#: Arm the probe for one release: pointer-down time, DOM change naming a run other than ``old``.
_ARM = """([pattern, old]) => {
    const probe = window.__probe;
    for (const k of Object.keys(probe)) delete probe[k];
    document.addEventListener("pointerdown", () => { probe.down = performance.now(); },
                              {capture: true, once: true});
    const obs = new MutationObserver(() => {
        const m = document.body.innerText.match(new RegExp(pattern));
        if (m && m[1] !== old && probe.down !== undefined) {
            obs.disconnect();
            probe.dom = performance.now();
            requestAnimationFrame(() => requestAnimationFrame(() => {
                probe.domDrawn = performance.now();
            }));
        }
    });
    obs.observe(document.body, {subtree: true, childList: true, characterData: true});
    probe.armed = true;
}"""

_RESULT = """() => {
    const p = window.__probe;
    if (p.domDrawn === undefined || p.sceneDrawn === undefined) return null;
    return [p.dom - p.down, p.domDrawn - p.down, p.sceneDrawn - p.down];
}"""


def browser_ms(url: str, n: int, pause: bool, idle_s: float,
               tab: str | None = None) -> list[tuple[float, float, float]]:
    """Click a slider's track ``n`` times (two alternating values); page-timed samples."""
    out = []
    with browser_pages(1) as (page,):
        page.add_init_script(_WATCH_BATCHES)
        page.goto(url)
        rid = ready_run(page)
        if pause:
            page.get_by_role("button", name="Pause").click()
        if tab:
            page.get_by_role("tab", name=tab).click()
        track = slider_thumb(page, "log10 R f", 0).locator("xpath=..")
        for i in range(n):
            time.sleep(idle_s)  # the previous update's settle frames end
            track.scroll_into_view_if_needed()
            box = track.bounding_box()
            assert box is not None
            page.evaluate(_ARM, [READY.pattern, rid])
            x = box["x"] + box["width"] * (0.25 if i % 2 == 0 else 0.45)
            page.mouse.click(x, box["y"] + box["height"] / 2)
            handle = page.wait_for_function(_RESULT, timeout=60_000)
            dom, drawn, scene = handle.json_value()
            out.append((float(dom), float(drawn), float(scene)))
            rid = ready_run(page, not_id=rid)
    return out


def main() -> None:
    """Print the figures; the last lines are the headline numbers."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=15)
    parser.add_argument("--pause", action="store_true", help="pause the playback first")
    parser.add_argument("--query", default="", help="page URL query, e.g. ?fixedDpr=1")
    parser.add_argument("--tab", default=None, help="chart tab to show, e.g. Design")
    parser.add_argument("--idle", type=float, default=0.5,
                        help="seconds between releases (0: back to back, the end of a drag)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data:
        server = LiveServer(Path(data))
        try:
            samples = browser_ms(server.url + "/" + args.query, args.n, args.pause, args.idle,
                                 args.tab)
        finally:
            server.stop()
    sim = simulation_ms(args.n)
    panels = [d for _, d, _ in samples]
    scene = [s for _, _, s in samples]
    update = [max(d, s) for _, d, s in samples]
    med, sim_med = statistics.median(update), statistics.median(sim)
    print("browser samples, panels in DOM / drawn / scene drawn (ms): "
          + ", ".join(f"{a:.0f}/{b:.0f}/{c:.0f}" for a, b, c in samples))
    print(f"simulation_ms (baseline, service function alone): {sim_med:.1f}")
    print(f"slider_to_panels_in_dom_median_ms: {statistics.median(d for d, _, _ in samples):.1f}")
    print(f"slider_to_panels_drawn_median_ms: {statistics.median(panels):.1f}")
    print(f"slider_to_scene_drawn_median_ms: {statistics.median(scene):.1f}")
    print(f"slider_to_update_p90_ms: {sorted(update)[int(0.9 * (len(update) - 1))]:.1f}")
    print(f"web_overhead_ms: {med - sim_med:.1f}")
    print(f"ratio_vs_simulation: {med / sim_med:.1f}x")
    print(f"slider_to_update_median_ms (curves and scene drawn): {med:.1f} (goal <= 100)")


if __name__ == "__main__":
    main()
