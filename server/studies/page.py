"""A study as a plain HTML page (``/s/{id}/summary``; ``/s/{id}`` without the dashboard).

Status, progress, the best design (or the Pareto front) with links to their runs, the
violation probabilities and the per-metric statistics; everything from the study is escaped.
"""

from __future__ import annotations

import json
from html import escape
from typing import Any

from server.studies.schemas import StudyResponse


def _num(value: Any) -> str:
    return escape(f"{value:.6g}") if isinstance(value, float) else escape(str(value))


def _chosen(rows: list[dict[str, Any]]) -> str:
    out = []
    for c in rows:
        params = ", ".join(f"{escape(k)} = {_num(v)}" for k, v in c["parameters"].items())
        goals = ", ".join(f"{escape(k)} = {_num(v)}" for k, v in c["objectives"].items())
        out.append(f'<li><a href="{escape(c["share_url"])}">run {escape(c["run_id"])}</a>: '
                   f"{params}; {goals}</li>")
    return f"<ul>{''.join(out)}</ul>"


def render_study_page(study: StudyResponse) -> str:
    """The page of ``study``."""
    sid = escape(study.id)
    api = escape(study.share_url.rsplit("/s/", 1)[0])  # the reader's address (a proxy's too)
    p = study.progress
    answer = ""
    if study.best:
        answer = f"<h2>Best design</h2>{_chosen([study.best])}"
    elif study.pareto:
        answer = f"<h2>Pareto front</h2>{_chosen(study.pareto)}"
    elif study.status == "done" and study.kind != "robustness":
        answer = "<h2>No feasible design</h2><p>no member met every constraint</p>"
    if study.base_run:
        answer += (f'<p>base design: <a href="{escape(study.base_run["share_url"])}">run '
                   f'{escape(study.base_run["run_id"])}</a></p>')
    viol = "".join(f"<tr><td>{escape(k)}</td><td>{_num(v)}</td></tr>"
                   for k, v in study.violations.items())
    stats = "".join(
        f"<tr><td>{escape(k)}</td>" + "".join(f"<td>{_num(v.get(c))}</td>" for c in
                                               ("mean", "p5", "p50", "p95", "worst")) + "</tr>"
        for k, v in study.summary.items() if v.get("count"))
    spec = escape(json.dumps(study.spec, indent=2))
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>KDMR Tuner study {sid}</title>
<style>body {{ font-family: system-ui, sans-serif; margin: 2rem auto; max-width: 60rem; }}
td, th {{ padding: 0.2rem 0.8rem; text-align: right; }} td:first-child {{ text-align: left; }}
pre {{ background: #f4f4f4; padding: 1rem; }}</style></head><body>
<h1>KDMR Tuner study <code>{sid}</code></h1>
<p>{escape(study.kind)} &middot; <b>{escape(study.status)}</b> &middot; {p.done} / {p.total}
members ({p.failed} failed) &middot; {study.elapsed_s:.1f} s</p>
<p><a href="{api}/api/v1/studies/{sid}">JSON</a> &middot;
<a href="{api}/api/v1/studies/{sid}/members.csv">members as CSV</a></p>
{answer}
<h2>Violations</h2><table><tr><th>violation</th><th>probability</th></tr>{viol}</table>
<h2>Statistics</h2><table><tr><th>metric</th><th>mean</th><th>p5</th><th>p50</th><th>p95</th>
<th>worst</th></tr>{stats}</table>
<h2>Spec</h2><pre>{spec}</pre></body></html>
"""
