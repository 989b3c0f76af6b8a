"""Robustness envelopes on the Pitch / Roll / ZMP tabs: p5–p95 of a study's members' traces.

A robustness study's members are metrics only; their traces come from re-running a few
dozen of them (:data:`ENVELOPE_MEMBERS`, the first that ran, in index order: each member of
a Latin hypercube is itself a uniform draw) through the same service function as any run,
so a trace here is exactly that member's run. The charts are uPlot, like the others: the
band between p5 and p95, the median dashed and the run on screen on top.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import viser

from kdmr_core import RunResult
from web.plots import CHART_PADDING, display_indices
from web.study_data import envelope

#: Members whose traces make the envelope.
ENVELOPE_MEMBERS = 32
BAND = "rgba(31, 119, 180, 0.22)"


@dataclass(frozen=True)
class Trace:
    """A trace drawn with its envelope: the tab, the series and how to scale it."""

    tab: str
    series: str
    title: str
    unit: str


TRACES = (
    Trace("Pitch", "pitch.v_mps", "pitch: velocity, study p5–p95", "m/s"),
    Trace("Roll", "roll.v_mps", "roll: velocity, study p5–p95", "m/s"),
    Trace("ZMP", "zmp.x_norm", "ZMP x, study p5–p95", "-"),
    Trace("ZMP", "zmp.y_norm", "ZMP y, study p5–p95", "-"),
)
SERIES = ({"label": "t [s]"},
          {"label": "p5", "stroke": "#74a9d8", "width": 1.0},
          {"label": "p95", "stroke": "#74a9d8", "width": 1.0},
          {"label": "median", "stroke": "#1f77b4", "width": 1.2, "dash": (6, 4)},
          {"label": "this run", "stroke": "#d62728", "width": 1.5})


class Envelopes:
    """The envelope charts (hidden until a robustness study has traces).

    Args:
        gui: the client's GUI.
        tabs: the chart tabs by name (:attr:`web.plots.Plots.tabs`).
    """

    def __init__(self, gui: viser.GuiApi, tabs: Mapping[str, viser.GuiTabHandle]) -> None:
        self._charts: list[tuple[Trace, viser.GuiUplotHandle]] = []
        for trace in TRACES:
            with tabs[trace.tab]:
                empty = tuple(np.zeros(2) for _ in SERIES)
                handle = gui.add_uplot(
                    data=empty, series=SERIES, title=trace.title,
                    bands=({"series": (2, 1), "fill": BAND},),
                    scales={"x": {"time": False, "auto": True}, "y": {"auto": True}},
                    axes=({"label": "t [s]"}, {"label": trace.unit}), legend={"show": True},
                    aspect=2.0, padding=CHART_PADDING, visible=False)
            self._charts.append((trace, handle))
        self.t_s: np.ndarray | None = None
        self.bands: dict[str, np.ndarray] = {}

    def compute(self, runs: Sequence[RunResult]) -> None:
        """The envelopes of ``runs`` (the members re-run), kept for every redraw."""
        series = [r.series() for r in runs]
        if len(series) < 2:
            self.t_s, self.bands = None, {}
            return
        n = min(len(s["t_s"]) for s in series)
        self.t_s = np.asarray(series[0]["t_s"][:n], dtype=float)
        self.bands = {t.series: b[:, :n] for t in TRACES
                      if (b := envelope(series, t.series)) is not None}

    def clear(self) -> None:
        """No envelope (another kind of study, or none): hide the charts."""
        self.t_s, self.bands = None, {}
        for _, handle in self._charts:
            handle.visible = False

    def draw(self, run: RunResult | None) -> None:
        """Show the envelopes with ``run`` (the run on screen) on top."""
        t = self.t_s
        if t is None:
            return
        shown = run.series() if run is not None else {}
        for trace, handle in self._charts:
            band = self.bands.get(trace.series)
            if band is None:
                continue
            own = shown.get(trace.series)
            this = np.interp(t, run.t_s, own) if run is not None and own is not None \
                else np.full(len(t), np.nan)
            idx = display_indices(len(t), [band[0], band[2], this])
            handle.data = tuple(np.asarray(d[idx], dtype=np.float64)
                                for d in (t, band[0], band[2], band[1], this))
            handle.visible = True


def rerun(requests: Sequence[object], run: Callable[[object], RunResult | None],
          limit: int = ENVELOPE_MEMBERS) -> list[RunResult]:
    """Run up to ``limit`` member requests; the runs that succeeded."""
    out = []
    for request in requests[:limit]:
        found = run(request)
        if found is not None:
            out.append(found)
    return out
