"""The Study tab's figures in Plotly: scatter and Pareto front, heat map, histogram, bars.

Plotly, not uPlot, for these: uPlot draws series over a shared, sorted x (viser sends its
options as JSON, so none of uPlot's path functions for points, bars or cells can be given),
while a scatter of members, a heat map of a grid, a histogram with bound lines and a bar
chart are Plotly's own trace types, and Plotly reports which point was clicked
(``plotly_click`` with the point's ``customdata``: the member's index), which picking a
member needs. Figures are SVG traces (not WebGL), so they never compete with the 3D view
for a GL context.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go

try:  # plotly's validators look pandas up in sys.modules: never let them meet a pandas that
    import pandas  # noqa: F401  another thread is still importing (Dask's, as a study starts)
except ImportError:  # pragma: no cover - plotly works without it
    pass

from web.study_data import MemberTable, better, pareto_front

BLUE, GREY, ORANGE, RED, REF = "#1f77b4", "#c4c4c4", "#e8590c", "#e03131", "#495057"
Mark = tuple[float, float] | None


def _layout(fig: go.Figure, x_title: str, y_title: str, title: str) -> go.Figure:
    fig.update_layout(
        title={"text": title, "font": {"size": 13}, "x": 0.02},
        margin={"l": 56, "r": 12, "t": 30, "b": 44}, template="plotly_white",
        legend={"orientation": "h", "y": -0.22, "font": {"size": 10}},
        xaxis={"title": {"text": x_title, "font": {"size": 11}}},
        yaxis={"title": {"text": y_title, "font": {"size": 11}}},
        font={"size": 10}, hovermode="closest", clickmode="event")
    return fig


def _log_axis(values: np.ndarray) -> bool:
    finite = values[np.isfinite(values)]
    return bool(finite.size and finite.min() > 0 and finite.max() / finite.min() >= 20)


def scatter(table: MemberTable, x: str, y: str, best: int | None = None,
            current: Mark = None, reference: Mark = None) -> go.Figure:
    """Members of ``y`` against ``x``: feasible ones blue, constraint breakers grey.

    The Pareto front of the feasible members (when both axes are metrics with a direction)
    is an orange line; ``best`` (a member index) a star; the run on screen and the pinned
    reference are marked. Every member point carries its index as ``customdata``.
    """
    xs, ys, idx = table.column(x), table.column(y), table.indices
    ok, ran = table.feasible, table.ran
    fig = go.Figure()
    starred = idx == best
    if starred.any():  # first, so that a click on it wins over members drawn at its place
        i = int(np.flatnonzero(starred)[0])
        fig.add_trace(go.Scatter(x=[xs[i]], y=[ys[i]], mode="markers", name="best",
                                 customdata=["best"],
                                 marker={"symbol": "star", "size": 16, "color": "#f59f00",
                                         "line": {"color": "#000", "width": 1}}))
    for name, keep, colour in (("violates a constraint", ran & ~ok & ~starred, GREY),
                               ("meets every constraint", ok & ~starred, BLUE)):
        fig.add_trace(go.Scatter(
            x=xs[keep], y=ys[keep], mode="markers", name=name, customdata=idx[keep],
            marker={"color": colour, "size": 7, "line": {"width": 0}},
            hovertemplate="member %{customdata}<br>x %{x:.4g}<br>y %{y:.4g}<extra></extra>"))
    front = pareto_front(xs, ys, better(x), better(y), ok)
    if front.size:
        fig.add_trace(go.Scatter(x=xs[front], y=ys[front], mode="lines+markers",
                                 name="Pareto front", customdata=idx[front],
                                 line={"color": ORANGE, "width": 1.5},
                                 marker={"color": ORANGE, "size": 8}))
    for name, mark, symbol, colour in (("this run", current, "x", RED),
                                       ("reference", reference, "diamond-open", REF)):
        if mark is not None and all(np.isfinite(mark)):
            fig.add_trace(go.Scatter(x=[mark[0]], y=[mark[1]], mode="markers", name=name,
                                     hoverinfo="skip",
                                     marker={"symbol": symbol, "size": 13, "color": colour,
                                             "line": {"width": 2, "color": colour}}))
    _layout(fig, x, y, f"{len(table)} members")
    fig.update_xaxes(type="log" if _log_axis(xs) else "linear")
    fig.update_yaxes(type="log" if _log_axis(ys) else "linear")
    return fig


def heatmap(table: MemberTable, counts: Sequence[int], metric: str) -> go.Figure:
    """``metric`` over a 2-parameter grid (rows: the first parameter, columns: the second).

    The grid's last parameter varies fastest (:func:`kdmr_core.study.designs.grid_points`),
    so member ``i * n2 + j`` is cell (i, j); cells not run yet, or without a value, are
    blank; each cell's ``customdata`` is its member index.
    """
    n1, n2 = int(counts[0]), int(counts[1])
    z = np.full((n1, n2), np.nan)
    cell = np.full((n1, n2), -1, dtype=int)
    p1, p2 = np.full(n1, np.nan), np.full(n2, np.nan)
    values = table.column(metric)
    a, b = table.column(table.paths[0]), table.column(table.paths[1])
    for k, index in enumerate(table.indices):
        i, j = divmod(int(index), n2)
        if i < n1:
            z[i, j], cell[i, j], p1[i], p2[j] = values[k], index, a[k], b[k]
    fig = go.Figure(go.Heatmap(
        z=z, x=p2, y=p1, customdata=cell, colorscale="Viridis",
        reversescale=better(metric) == "higher",
        colorbar={"title": {"text": metric, "side": "right", "font": {"size": 10}},
                  "thickness": 10},
        hovertemplate="member %{customdata}<br>%{y:.4g}, %{x:.4g}<br>%{z:.4g}<extra></extra>"))
    blank = " (blank: no value)" if np.isnan(z).any() else ""
    _layout(fig, table.paths[1], table.paths[0], f"{metric} over the grid{blank}")
    fig.update_xaxes(type="log" if _log_axis(p2) else "linear")
    fig.update_yaxes(type="log" if _log_axis(p1) else "linear")
    return fig


def histogram(values: np.ndarray, metric: str, bounds: Sequence[tuple[str, float]],
              p5_p95: tuple[float, float] | None) -> go.Figure:
    """The members' distribution of ``metric``.

    Each constraint's bound on it is a red line, the p5 / p95 percentiles dashed ones.
    """
    finite = values[np.isfinite(values)]
    fig = go.Figure(go.Histogram(x=finite, nbinsx=min(40, max(8, finite.size // 4)),
                                 marker={"color": BLUE}, name=metric))
    for label, value in bounds:
        fig.add_vline(x=value, line={"color": RED, "width": 2},
                      annotation={"text": label, "font": {"size": 9, "color": RED}})
    if p5_p95 is not None:
        for label, value in zip(("p5", "p95"), p5_p95, strict=True):
            fig.add_vline(x=value, line={"color": REF, "width": 1, "dash": "dash"},
                          annotation={"text": label, "font": {"size": 9}})
    return _layout(fig, metric, "members", f"{metric}: {finite.size} members")


def sensitivity_bars(found: dict[str, float], metric: str, what: str) -> go.Figure:
    """One bar per uncertain parameter, the most influential on top."""
    order = sorted(found, key=lambda k: abs(found[k]))
    fig = go.Figure(go.Bar(x=[abs(found[k]) for k in order], y=order, orientation="h",
                           marker={"color": ORANGE}))
    return _layout(fig, what, "", f"what matters for {metric}")
