"""The metrics panel: the registry's table rows as HTML, with pass / warn / fail colours.

The axes share one table (pitch and roll side by side, each with its pinned reference in
grey); the arm's rows follow, one value spanning the columns.
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

from kdmr_core import METRIC_GROUPS, RunResult, TableRow, Verdict, table_rows

COLOURS: dict[Verdict, str] = {"pass": "#2f9e44", "warn": "#f08c00", "fail": "#e03131",
                               "info": "#495057"}
REFERENCE = "#adb5bd"
_PAD = "padding:1px 3px"


def _cell(text: str, colour: str, span: int = 1) -> str:
    spans = f' colspan="{span}"' if span > 1 else ""
    return (f'<td{spans} style="color:{colour};text-align:right;{_PAD}">'
            f"{html.escape(text)}</td>")


def _values(run: RunResult, prefix: str) -> Mapping[str, Any]:
    return run.arm.metrics if prefix == "arm" else run.axis(prefix).metrics  # type: ignore[arg-type]


def _row_cells(row: TableRow, run: RunResult, reference: RunResult | None,
               prefixes: tuple[str, ...], span: int) -> str:
    cells = []
    for prefix in prefixes:
        text, verdict = row.cell(_values(run, prefix))
        if len(prefixes) == 1 and reference is not None:
            text = f"{text}  (ref {row.cell(_values(reference, prefix))[0]})"
        cells.append(_cell(text, COLOURS[verdict], span))
        if len(prefixes) > 1 and reference is not None:
            cells.append(_cell(row.cell(_values(reference, prefix))[0], REFERENCE))
    return "".join(cells)


def metrics_html(run: RunResult, reference: RunResult | None = None) -> str:
    """Metrics of ``run`` (and of the pinned reference, in grey) as an HTML table."""
    axes = METRIC_GROUPS[0].prefixes
    columns = len(axes) * (2 if reference is not None else 1)
    head = "".join(
        f'<th style="text-align:right;{_PAD}">{a}</th>'
        + (f'<th style="text-align:right;color:{REFERENCE};{_PAD}">ref</th>'
           if reference is not None else "")
        for a in axes)
    rows = [f"<tr><th></th>{head}</tr>"]
    for group in METRIC_GROUPS:
        span = 1 if len(group.prefixes) > 1 else columns
        if len(group.prefixes) == 1:
            rows.append(f'<tr><th colspan="{columns + 1}" style="text-align:left;'
                        f'padding:4px 3px 1px">{html.escape(group.title)}</th></tr>')
        for row in table_rows(group):
            rows.append(f'<tr><td style="{_PAD}">{html.escape(row.label)}</td>'
                        f"{_row_cells(row, run, reference, group.prefixes, span)}</tr>")
    return ('<table style="font-size:0.75em;border-collapse:collapse;width:96%">'
            f'{"".join(rows)}</table>')
