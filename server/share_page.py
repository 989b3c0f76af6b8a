"""A stored run as a plain HTML page: its scenario, metrics and main curves (no WebGL).

``/r/{id}/summary`` serves it, and ``/r/{id}`` does when the dashboard is off. Everything
that comes from the run is escaped; the page needs no script and no other file.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from html import escape
from typing import Any

import numpy as np

from server.store import StoredRun

#: Plots of the page: title, then the series drawn (those the run has).
PLOTS = (
    ("pitch velocity [m/s]: command and response", ("pitch.v_des_mps", "pitch.v_mps")),
    ("pitch ZMP / half span [-]", ("pitch.zmp_norm",)),
    ("roll velocity [m/s]: command and response", ("roll.v_des_mps", "roll.v_mps")),
    ("roll ZMP / half span [-]", ("roll.zmp_norm",)),
)
_COLOURS = ("#999999", "#1f6fb4")
_WIDTH, _HEIGHT, _POINTS_MAX = 640, 160, 640

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2rem auto; max-width: 60rem; color: #222; }
table { border-collapse: collapse; } td, th { padding: 0.2rem 0.8rem; text-align: right; }
th:first-child, td:first-child { text-align: left; } tr:nth-child(even) { background: #f4f4f4; }
pre { background: #f4f4f4; padding: 1rem; overflow-x: auto; } .notes { white-space: pre-wrap; }
svg { background: #fafafa; border: 1px solid #ddd; }
"""


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return escape(f"{value:.6g}")
    return escape(json.dumps(value) if not isinstance(value, str) else value)


def metrics_table(metrics: dict[str, Any]) -> str:
    """Every scalar metric the run stored, one column a group (pitch, roll, arm, ...)."""
    groups = [g for g, v in metrics.items() if isinstance(v, dict)]
    names = list(dict.fromkeys(
        k for g in groups for k, v in metrics[g].items() if not isinstance(v, list | dict)))
    head = "".join(f"<th>{escape(g)}</th>" for g in groups)
    rows = "".join(
        f"<tr><td>{escape(n)}</td>"
        + "".join(f"<td>{_cell(metrics[g].get(n, ''))}</td>" for g in groups) + "</tr>"
        for n in names)
    return f"<table><tr><th>metric</th>{head}</tr>{rows}</table>"


def _plot(title: str, t_s: np.ndarray, curves: Sequence[np.ndarray]) -> str:
    stride = max(1, int(np.ceil(t_s.size / _POINTS_MAX)))
    t = t_s[::stride]
    ys = [c[::stride] for c in curves]
    lo, hi = min(float(y.min()) for y in ys), max(float(y.max()) for y in ys)
    span_t, span_y = float(t[-1] - t[0]) or 1.0, (hi - lo) or 1.0
    lines = []
    for colour, y in zip(_COLOURS[-len(ys):], ys, strict=True):
        px = (t - t[0]) / span_t * (_WIDTH - 20) + 10
        py = _HEIGHT - 10 - (y - lo) / span_y * (_HEIGHT - 20)
        points = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(px, py, strict=True))
        lines.append(f'<polyline fill="none" stroke="{colour}" points="{points}"/>')
    return (f"<h3>{escape(title)}</h3><p>{lo:.4g} to {hi:.4g}, t = {t[0]:g} to {t[-1]:g} s</p>"
            f'<svg width="{_WIDTH}" height="{_HEIGHT}" role="img" aria-label="{escape(title)}">'
            f'{"".join(lines)}</svg>')


def plots_html(series: Mapping[str, np.ndarray],
               plots: Sequence[tuple[str, tuple[str, ...]]] = PLOTS) -> str:
    """The plots (title, series drawn) of the run that has all of their series, as SVG."""
    t = series.get("t_s")
    return "".join(_plot(title, t, [series[n] for n in names]) for title, names in plots
                   if t is not None and t.size and all(n in series for n in names))


def render_share_page(run: StoredRun, base: str, key: str | None = None) -> str:
    """The HTML page of ``run``: header, links, metrics, curves and the full scenario.

    Its links start at ``base`` (the reader's address, a proxy's prefix included) and carry
    the read-only ``key`` the page was opened with, if any.
    """
    rid = escape(run.id)
    api = f"{escape(base)}/api/v1/runs/{rid}"
    q = f"?key={escape(key)}" if key else ""
    docs = "" if key else f' &middot; <a href="{escape(base)}/docs">API docs</a>'
    plots = plots_html(run.series)
    scenario = escape(json.dumps(run.scenario, indent=2))
    meta = run.meta
    record = "".join((
        f"<p class='name'><b>{escape(meta.name)}</b></p>" if meta.name else "",
        "<p>" + " ".join(f"<code>{escape(t)}</code>" for t in meta.tags) + "</p>"
        if meta.tags else "",
        f"<p class='notes'>{escape(meta.notes)}</p>" if meta.notes else ""))
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>KDMR Tuner run {rid}</title><style>{STYLE}</style></head>
<body>
<h1>KDMR Tuner run <code>{rid}</code></h1>
{record}
<p>preset <b>{escape(run.preset or "none")}</b> &middot; model version
{escape(run.model_version)} &middot; stored {escape(run.created_at.isoformat())}</p>
<p><a href="{api}{q}">JSON</a> &middot;
<a href="{api}/series.csv{q}">series as CSV</a> &middot;
<a href="{api}/metrics.csv{q}">metrics as CSV</a> &middot;
<a href="{api}/scenario.yaml{q}">scenario as YAML</a> &middot;
<a href="{escape(base)}/r/{rid}/offline.html{q}">offline copy</a>{docs}</p>
<h2>Metrics</h2>
{metrics_table(run.metrics)}
<h2>Curves</h2>
{plots}
<h2>Scenario</h2>
<pre>{scenario}</pre>
</body></html>
"""
