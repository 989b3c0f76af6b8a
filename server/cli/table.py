"""A run's metrics as aligned text, the rows the metric registry declares."""

from __future__ import annotations

from typing import Any


def metrics_table(metrics: dict[str, dict[str, Any]]) -> str:
    """A run's metrics as aligned text: the axes side by side, then the arm.

    The rows are the registry's (:func:`kdmr_core.registry.table_rows`).
    """
    from kdmr_core.metric_catalog import METRIC_GROUPS
    from kdmr_core.registry import table_rows

    blocks = []
    for group in METRIC_GROUPS:
        columns = [p for p in group.prefixes if p in metrics]
        if not columns:
            continue
        title = "" if len(columns) > 1 else columns[0]
        rows = [[title, *columns]] if len(columns) > 1 else []
        for row in table_rows(group):
            label = row.label if len(columns) > 1 else f"{columns[0]} {row.label}"
            rows.append([label, *(row.cell(metrics[c])[0] for c in columns)])
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        blocks.append("\n".join(
            "  ".join(c.ljust(w) if i == 0 or len(columns) == 1 else c.rjust(w)
                      for i, (c, w) in enumerate(zip(r, widths, strict=True))).rstrip()
            for r in rows))
    return "\n\n".join(blocks)
