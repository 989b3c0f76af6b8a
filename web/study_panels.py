"""The Study tab's answer: the figures and the text beside them, redrawn from the members.

Which figures show depends on the study: every study has the scatter; a sweep over a full
2-parameter grid adds the heat map of ``y``; a study with uncertain parameters adds the
histogram of ``y`` (with its constraint bounds and p5 / p95), the sensitivity bars and the
violation probabilities. While a study runs, these statistics are computed from the members
so far with the core's functions; once it is done the server's (its RBD-FAST indices too).
A figure is re-sent only when what it shows changed.
"""

from __future__ import annotations

import html
import time
from typing import Any

import numpy as np
import plotly.graph_objects as go
import viser

try:  # plotly's validators look pandas up in sys.modules: never let them meet a pandas that
    import pandas  # noqa: F401  another thread is still importing (Dask's, as a study starts)
except ImportError:  # pragma: no cover - plotly works without it
    pass

from kdmr_core.study.spec import StudyPlan
from web.study_data import MemberTable
from web.study_figures import figure_json, heatmap, histogram, scatter, sensitivity_bars

Mark = tuple[float, float] | None
FIGURES = ("scatter", "heatmap", "histogram", "sensitivity")
FINAL = ("done", "cancelled", "failed", "interrupted")
#: Period of the scatter's redraws while a study runs [s] (at least two a second).
SCATTER_S = 0.45


def _bounds(checked: StudyPlan, metric: str) -> list[tuple[str, float]]:
    return [(f"{c.op} {c.value:g}", float(c.value)) for c in checked.spec.constraints
            if c.metric == metric and isinstance(c.value, int | float)
            and not isinstance(c.value, bool)]


#: Least R² of the linear fit for its standardized regression coefficients to rank the
#: parameters (the rule of thumb of Saltelli et al., Global Sensitivity Analysis: The
#: Primer, 2008, ch. 1: 0.7 or more); below it the text says the bars are only a hint.
SRC_R2_MIN = 0.7


def _ranking(state: dict[str, Any], table: MemberTable, checked: StudyPlan,
             metric: str) -> tuple[dict[str, float], str, bool] | None:
    """The sensitivity of ``metric``, what it is, and whether it ranks the parameters.

    The server's S1 when done (a robustness study), else SRC over the members so far, on
    every path the members vary: a robust tune's design parameters as well as its
    uncertain ones, so that neither is credited with what the other does.
    """
    found = (state.get("sensitivity") or {}).get(metric)
    if found is None:
        found = table.sensitivity(metric)
    if not found:
        return None
    if "s1" in found:
        return found["s1"], "first-order Sobol index S1 (RBD-FAST)", True
    r2 = found["r2"]
    return (found["src"], f"|standardized regression coefficient| (R² {r2:.2f})",
            r2 >= SRC_R2_MIN)


def influence_line(metric: str, found: dict[str, float], what: str, ranks: bool) -> str:
    """The text's line on what drives ``metric`` (:func:`_ranking`'s answer)."""
    if not ranks:
        return (f"`{metric}` is not close to linear in the parameters ({what}, under "
                f"{SRC_R2_MIN:g}): the bars are a hint, not a ranking")
    top = max(found, key=lambda k: abs(found[k]))
    return f"most influential on `{metric}`: **{html.escape(top)}** ({what})"


class StudyPanels:
    """Figures and notes of the study on screen (inside the caller's folder)."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self._gui = gui
        self.text = gui.add_markdown("")
        self.picked = gui.add_markdown("")
        self.folder = gui.add_folder("Plots (click a member to load it)")
        self.figures: dict[str, viser.GuiPlotlyHandle] = {}
        self._keys: dict[str, Any] = {}

    def ensure(self, client: viser.ClientHandle) -> None:
        """Make the figures (the first study shown sends plotly.js to the browser)."""
        if self.figures:
            return
        with self.folder:
            for name in FIGURES:
                self.figures[name] = self._gui.add_plotly(go.Figure(), aspect=0.8,
                                                          visible=False)

    def note(self, text: str) -> None:
        """A line under the figures' text (what was loaded)."""
        self.picked.content = text

    def _show(self, name: str, key: Any, make: Any) -> None:
        handle = self.figures[name]
        if self._keys.get(name) != key:
            self._keys[name] = key
            # the JSON viser's ``figure`` setter would make from a plotly.py figure
            handle._plotly_json_str = figure_json(make())  # noqa: SLF001
        if not handle.visible:
            handle.visible = True

    def _hide(self, name: str) -> None:
        if self.figures[name].visible:
            self.figures[name].visible = False
        self._keys.pop(name, None)

    def draw(self, table: MemberTable, checked: StudyPlan, state: dict[str, Any], x: str,
             y: str, current: Mark, reference: Mark) -> None:
        """Redraw everything the study has for axes ``x``, ``y``."""
        if not self.figures:
            return
        n, status = len(table), state["status"]
        # while it runs, the scatter follows SCATTER_S, the statistics' figures once a second:
        # each redraw costs the browser's main thread (and the 3D view) a Plotly render
        final = status in FINAL
        slow = (n, status) if final else int(time.monotonic())
        fast = (n, status) if final else int(time.monotonic() / SCATTER_S)
        best = self._best_index(state, checked)
        self._show("scatter", (state["id"], fast, x, y, current, reference, best),
                   lambda: scatter(table, x, y, best, current, reference))
        grid = checked.spec.grid
        if checked.spec.kind == "sweep" and grid is not None and len(grid) == 2:
            self._show("heatmap", (state["id"], n, y), lambda: heatmap(table, grid, y))
        else:
            self._hide("heatmap")
        lines = [f"**{n} members**, {int(table.feasible.sum())} meet every constraint"]
        if checked.uncertain:
            values = table.column(y)
            finite = values[np.isfinite(values)]
            p = (float(np.percentile(finite, 5)), float(np.percentile(finite, 95))) \
                if finite.size >= 2 else None
            self._show("histogram", (state["id"], slow, y),
                       lambda: histogram(values, y, _bounds(checked, y), p))
            ranked = _ranking(state, table, checked, y)
            if ranked is not None:
                found, what, ranks = ranked
                self._show("sensitivity", (state["id"], slow, y),
                           lambda: sensitivity_bars(found, y, what))
                lines.append(influence_line(y, found, what, ranks))
            else:
                self._hide("sensitivity")
            lines.append(self._violations(table, state))
        else:
            self._hide("histogram")
            self._hide("sensitivity")
        text = "\n\n".join(lines)
        if text != self.text.content:  # every refresh redraws; only a change is sent
            self.text.content = text

    @staticmethod
    def _violations(table: MemberTable, state: dict[str, Any]) -> str:
        found = state.get("violations") if state["status"] == "done" else None
        found = found or table.violations()
        cells = " · ".join(f"{html.escape(k)} **{100 * v:.0f} %**" for k, v in found.items())
        return f"violation probabilities: {cells}"

    @staticmethod
    def _best_index(state: dict[str, Any], checked: StudyPlan) -> int | None:
        best = state.get("best")
        if not best or best.get("trial") is None:
            return None
        return int(best["trial"]) * checked.draws
