"""The Study tab's figures in Plotly: scatter and Pareto front, heat map, histogram, bars.

Plotly, not uPlot, for these: uPlot draws series over a shared, sorted x (viser sends its
options as JSON, so none of uPlot's path functions for points, bars or cells can be given),
while a scatter of members, a heat map of a grid, a histogram with bound lines and a bar
chart are Plotly's own trace types, and Plotly reports which point was clicked
(``plotly_click`` with the point's ``customdata``: the member's index), which picking a
member needs. Figures are SVG traces (not WebGL), so they never compete with the 3D view
for a GL context.

Each figure is plotly.js's JSON (``{"data": [...], "layout": {...}}``) built as plain data
and encoded by orjson (:func:`figure_json`): plotly.py's figure objects validate every
property, which costs many times more (README), and the study's refresh runs several times
a second beside the cluster's workers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import orjson

from web.study_data import MemberTable, better, pareto_front

BLUE, GREY, ORANGE, RED, REF = "#1f77b4", "#c4c4c4", "#e8590c", "#e03131", "#495057"
GRID = "#ebedf0"
Mark = tuple[float, float] | None
Figure = dict[str, Any]


def figure_json(figure: Figure) -> str:
    """The figure as the JSON plotly.js reads (NaN as null: a gap, a blank cell)."""
    return orjson.dumps(figure, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def _axis(title: str, values: np.ndarray | None = None,
          scale: str | None = None) -> dict[str, Any]:
    """A plotly axis on ``scale`` if given (a parameter's, as its spec samples it).

    Without it (a metric): log for positive values spanning 20x or more.
    """
    log = scale == "log"
    if scale is None and values is not None:
        finite = values[np.isfinite(values)]
        log = bool(finite.size and finite.min() > 0 and finite.max() / finite.min() >= 20)
    return {"title": {"text": title, "font": {"size": 11}}, "gridcolor": GRID,
            "zeroline": False, "type": "log" if log else "linear"}


def _figure(data: list[dict[str, Any]], title: str, x: dict[str, Any],
            y: dict[str, Any], **layout: Any) -> Figure:
    return {"data": data, "layout": {
        "title": {"text": title, "font": {"size": 13}, "x": 0.02},
        "margin": {"l": 56, "r": 12, "t": 30, "b": 44}, "paper_bgcolor": "white",
        "plot_bgcolor": "white", "font": {"size": 10},
        "legend": {"orientation": "h", "y": -0.22, "font": {"size": 10}},
        "xaxis": x, "yaxis": y, "hovermode": "closest", "clickmode": "event", **layout}}


def _points(name: str, x: Any, y: Any, customdata: Any, marker: dict[str, Any],
            **more: Any) -> dict[str, Any]:
    return {"type": "scatter", "mode": "markers", "name": name, "x": x, "y": y,
            "customdata": customdata, "marker": marker, **more}


def scatter(table: MemberTable, x: str, y: str, best: int | None = None,
            current: Mark = None, reference: Mark = None) -> Figure:
    """Members of ``y`` against ``x``: feasible ones blue, constraint breakers grey.

    The Pareto front of the feasible members (when both axes are metrics with a direction)
    is an orange line; ``best`` (a member index) a star, drawn first so that a click on it
    wins over members drawn at its place; the run on screen and the pinned reference are
    marked. Every member point carries its index as ``customdata``.
    """
    xs, ys, idx = table.column(x), table.column(y), table.indices
    ok, ran = table.feasible, table.ran
    starred = idx == best
    data = []
    if starred.any():
        i = int(np.flatnonzero(starred)[0])
        data.append(_points("best", [xs[i]], [ys[i]], ["best"],
                            {"symbol": "star", "size": 16, "color": "#f59f00",
                             "line": {"color": "#000", "width": 1}}))
    hover = "member %{customdata}<br>x %{x:.4g}<br>y %{y:.4g}<extra></extra>"
    for name, keep, colour in (("violates a constraint", ran & ~ok & ~starred, GREY),
                               ("meets every constraint", ok & ~starred, BLUE)):
        data.append(_points(name, xs[keep], ys[keep], idx[keep],
                            {"color": colour, "size": 7, "line": {"width": 0}},
                            hovertemplate=hover))
    front = pareto_front(xs, ys, better(x), better(y), ok)
    if front.size:
        data.append(_points("Pareto front", xs[front], ys[front], idx[front],
                            {"color": ORANGE, "size": 8}, mode="lines+markers",
                            line={"color": ORANGE, "width": 1.5}, hovertemplate=hover))
    for name, mark, symbol, colour in (("this run", current, "x", RED),
                                       ("reference", reference, "diamond-open", REF)):
        if mark is not None and all(np.isfinite(mark)):
            data.append(_points(name, [mark[0]], [mark[1]], None,
                                {"symbol": symbol, "size": 13, "color": colour,
                                 "line": {"width": 2, "color": colour}}, hoverinfo="skip"))
    return _figure(data, f"{len(table)} members", _axis(x, xs, table.scale(x)),
                   _axis(y, ys, table.scale(y)))


def heatmap(table: MemberTable, counts: Sequence[int], metric: str) -> Figure:
    """``metric`` over a 2-parameter grid (rows: the first parameter, columns: the second).

    The grid's last parameter varies fastest (:func:`kdmr_core.study.designs.grid_points`),
    so member ``i * n2 + j`` is cell (i, j); cells not run yet, or without a value, are
    blank; each cell's ``customdata`` is its member index (-1: none).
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
    trace = {"type": "heatmap", "z": z, "x": p2, "y": p1, "customdata": cell,
             "colorscale": "Viridis", "reversescale": better(metric) == "higher",
             "colorbar": {"title": {"text": metric, "side": "right", "font": {"size": 10}},
                          "thickness": 10},
             "hovertemplate": "member %{customdata}<br>%{y:.4g}, %{x:.4g}<br>%{z:.4g}"
                              "<extra></extra>"}
    blank = " (blank: no value)" if np.isnan(z).any() else ""
    return _figure([trace], f"{metric} over the grid{blank}",
                   _axis(table.paths[1], p2, table.scale(table.paths[1])),
                   _axis(table.paths[0], p1, table.scale(table.paths[0])))


def _vline(x: float, label: str, colour: str, dash: str = "solid",
           width: float = 2.0) -> tuple[dict[str, Any], dict[str, Any]]:
    shape = {"type": "line", "xref": "x", "yref": "paper", "x0": x, "x1": x, "y0": 0,
             "y1": 1, "line": {"color": colour, "width": width, "dash": dash}}
    note = {"x": x, "xref": "x", "y": 1, "yref": "paper", "text": label, "showarrow": False,
            "xanchor": "left", "yanchor": "top", "font": {"size": 9, "color": colour}}
    return shape, note


def histogram(values: np.ndarray, metric: str, bounds: Sequence[tuple[str, float]],
              p5_p95: tuple[float, float] | None) -> Figure:
    """The members' distribution of ``metric``.

    Each constraint's bound on it is a red line, the p5 / p95 percentiles dashed ones.
    """
    finite = values[np.isfinite(values)]
    lines = [_vline(v, label, RED) for label, v in bounds]
    if p5_p95 is not None:
        lines += [_vline(v, label, REF, "dash", 1.0)
                  for label, v in zip(("p5", "p95"), p5_p95, strict=True)]
    trace = {"type": "histogram", "x": finite, "name": metric, "marker": {"color": BLUE},
             "nbinsx": min(40, max(8, finite.size // 4))}
    return _figure([trace], f"{metric}: {finite.size} members", _axis(metric),
                   _axis("members"), shapes=[s for s, _ in lines],
                   annotations=[n for _, n in lines], bargap=0.02)


def sensitivity_bars(found: dict[str, float], metric: str, what: str) -> Figure:
    """One bar per parameter (uncertain, and a tune's design ones), the largest on top."""
    order = sorted(found, key=lambda k: abs(found[k]))
    trace = {"type": "bar", "orientation": "h", "x": [abs(found[k]) for k in order],
             "y": order, "marker": {"color": ORANGE}}
    width = max((len(k) for k in order), default=0)
    categories = {**_axis(""), "type": "category"}  # names, not numbers: a linear axis drops them
    return _figure([trace], f"what matters for {metric}", _axis(what), categories,
                   showlegend=False, margin={"l": 16 + 6 * width, "r": 12, "t": 30, "b": 44})
