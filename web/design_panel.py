"""The Design tab: the s-plane map, the Bode plot of a broken loop, and a table of the design.

Every new result redraws it with the other panels (same window, so within the dashboard's
latency); the pinned reference's poles and loop are overlaid in grey. Charts are uPlot (as the
rest of the dashboard): a few dozen points and ~200-point curves are cheap to draw, where a
Plotly figure is re-sent as JSON and re-laid out on every change (docs: viser notes).
"""

from __future__ import annotations

import numpy as np
import viser

from kdmr_core import RunResult
from web.design_data import (
    BODE_SERIES,
    LOOPS,
    PZ_SERIES,
    ChartData,
    RunInsight,
    bode_data,
    held_decades,
    held_range,
    pole_zero_data,
    run_insight,
)
from web.design_table import design_table
from web.plots import CHART_PADDING

COLORS = ("#1f77b4", "#d62728")
RHP = "#e8590c"
REF = "#999999"


def _point(colour: str, size: float, filled: bool = True, width: float = 1.5) -> dict:
    return {"stroke": colour, "width": 0, "points": {
        "show": True, "size": size, "width": width, "stroke": colour,
        "fill": colour if filled else "#ffffff"}}


def _pz_series() -> tuple[dict, ...]:
    style = (_point(COLORS[0], 9), _point(COLORS[1], 9), _point("#212529", 9, filled=False),
             _point(RHP, 14, filled=False, width=3), _point(REF, 7, filled=False),
             _point(REF, 7, filled=False), {"stroke": "#adb5bd", "width": 1,
                                            "points": {"show": False}})
    return ({"label": "re [1/s]"},
            *({"label": label, **s} for label, s in zip(PZ_SERIES, style, strict=True)))


def _bode_series(labels: tuple[str, ...]) -> tuple[dict, ...]:
    curve, ref, line, marker, disk = labels
    return ({"label": "ω [rad/s]"}, {"label": curve, "stroke": COLORS[0], "width": 1.5},
            {"label": ref, "stroke": REF, "width": 1.0, "dash": (3, 3)},
            {"label": line, "stroke": RHP, "width": 1.0, "dash": (2, 6)},
            {"label": marker, **_point(RHP, 10)}, {"label": disk, **_point("#2f9e44", 8)})


def _empty(n: int) -> tuple[np.ndarray, ...]:
    return tuple(np.zeros(2) for _ in range(n))


class DesignPanel:
    """The Design tab's GUI (built inside the tab's context) and its redraw."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self._shown: tuple[RunResult, RunInsight] | None = None
        self._reference: tuple[RunResult, RunInsight] | None = None
        self.pz_note = gui.add_markdown("")
        self.pole_zero = gui.add_uplot(
            data=_empty(1 + len(PZ_SERIES)), series=_pz_series(), title="s-plane",
            scales={"x": {"time": False, "auto": False, "range": (-1.0, 1.0)},
                    "y": {"auto": False, "range": (-1.0, 1.0)}},
            axes=({"label": "re [1/s]"}, {"label": "im [rad/s]"}),
            legend={"show": True, "live": False}, aspect=2.0, padding=CHART_PADDING)
        self.loop = gui.add_dropdown("Bode of", tuple(LOOPS), initial_value=next(iter(LOOPS)))
        self.loop.on_update(lambda _: self.redraw_bode())
        self.bode_note = gui.add_markdown("")
        self.magnitude = self._bode_chart(gui, 0, "|L(jω)| [dB]")
        self.phase = self._bode_chart(gui, 1, "∠L(jω) [deg]")
        self.table = gui.add_html("")

    @staticmethod
    def _bode_chart(gui: viser.GuiApi, k: int, unit: str) -> viser.GuiUplotHandle:
        return gui.add_uplot(
            data=_empty(1 + len(BODE_SERIES[k])), series=_bode_series(BODE_SERIES[k]),
            title=unit, scales={"x": {"time": False, "distr": 3, "auto": False,
                                    "range": (0.1, 10.0)},
                              "y": {"auto": False, "range": (-1.0, 1.0)}},
            axes=({"label": "ω [rad/s]"}, {"label": unit}),
            legend={"show": True, "live": False}, aspect=2.6, padding=CHART_PADDING)

    def insight(self, run: RunResult) -> RunInsight:
        """The insight of ``run`` (kept for the run on screen and the reference)."""
        for kept in (self._shown, self._reference):
            if kept is not None and kept[0] is run:
                return kept[1]
        return run_insight(run)

    def show(self, run: RunResult, reference: RunResult | None) -> None:
        """Redraw every part from ``run`` (and the pinned ``reference``)."""
        shown = (run, self.insight(run))
        ref = None if reference is None else (reference, self.insight(reference))
        self._shown, self._reference = shown, ref
        ref_insight = None if ref is None else ref[1]
        chart = pole_zero_data(shown[1], ref_insight)
        self.pz_note.content = f"**s-plane** · {chart.title}"  # viser skips equal text
        _draw(self.pole_zero, chart, log_x=False)
        self.redraw_bode()
        self.table.content = design_table(run, shown[1])

    def redraw_bode(self) -> None:
        """Draw the loop the dropdown names (also when only the dropdown changed)."""
        if self._shown is None:
            return
        ref = None if self._reference is None else self._reference[1]
        mag, phase = bode_data(self._shown[1], self.loop.value, ref)
        self.bode_note.content = f"**Bode** · {mag.title}"
        _draw(self.magnitude, mag, log_x=True)
        _draw(self.phase, phase, log_x=True)


def _draw(handle: viser.GuiUplotHandle, chart: ChartData, log_x: bool) -> None:
    """New data; new ranges only when :func:`held_range` says (a range change rebuilds)."""
    scales = handle.scales or {}
    x_now = tuple(scales.get("x", {}).get("range", ())) or None
    y_now = tuple(scales.get("y", {}).get("range", ())) or None
    x = (held_decades if log_x else held_range)(x_now, chart.x_range)  # type: ignore[arg-type]
    y = held_range(y_now, chart.y_range, grow=0.0 if log_x else 0.15)  # type: ignore[arg-type]
    if (x, y) != (x_now, y_now):
        handle.scales = {"x": {"time": False, "auto": False, "range": x,
                               **({"distr": 3} if log_x else {})},
                         "y": {"auto": False, "range": y}}
    handle.data = tuple(np.asarray(d, dtype=np.float32) for d in chart.data)
