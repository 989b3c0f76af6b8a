"""Robustness statistics of a member table: percentiles, worst case, violations, sensitivity.

Percentiles are numpy's (linear interpolation, ``np.percentile``'s default) over the members
that ran (``ok`` or ``diverged``) and have the metric; ``worst`` is the maximum of a
``better="lower"`` metric and the minimum of a ``better="higher"`` one (the maximum when the
registry gives no direction). The sensitivity ranking is the standardized regression
coefficients (SRC) of each metric on the uncertain parameters, by least squares: for a
near-linear response, SRC^2 is the share of the variance each parameter explains, and R^2
says how near linear it is. (The server adds SALib's RBD-FAST first-order Sobol indices of
the same sample.)
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from kdmr_core.metric_catalog import scalar_metrics
from kdmr_core.study.goals import Constraint

#: Percentiles the summary reports.
PERCENTILES = (5, 50, 95)
#: Violations every robustness summary reports: name -> (metric, value meaning violated).
FLAG_VIOLATIONS = {
    "tipover": ("pitch.tipover", "roll.tipover", "arm.tipover"),
    "voltage_limit": ("arm.voltage_limit_exceeded",),
}


def numeric_metrics() -> tuple[str, ...]:
    """Names of the metrics that are numbers (summarized), in registry order."""
    return tuple(m.name for m in scalar_metrics()
                 if m.annotation in (float, float | None, int))


def ran(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The members that ran (``ok`` or ``diverged``; not ``failed``), in order."""
    return [r for r in rows if r["status"] != "failed"]


def metric_table(rows: Sequence[Mapping[str, Any]], names: Sequence[str]) -> np.ndarray:
    """(members, metrics) array of the rows' metric values; NaN where one is not a number.

    One pass over the rows for every metric at once (the statistics read each metric's
    column of it): a flag (bool), a missing value or None is NaN. Metric values are finite
    (JSON), so NaN means "no value" only.
    """
    table = np.full((len(rows), len(names)), np.nan)
    for i, r in enumerate(rows):
        table[i] = [v if isinstance(v, int | float) and not isinstance(v, bool) else np.nan
                    for v in map(r["metrics"].get, names)]
    return table


def column(rows: Sequence[Mapping[str, Any]], name: str) -> np.ndarray:
    """The values of metric ``name`` of the members that ran and have it."""
    values = metric_table(ran(rows), [name])[:, 0]
    return values[~np.isnan(values)]


def summarize(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float | int | None]]:
    """Per numeric metric: mean, p5, p50, p95, worst, and how many members had a value."""
    better = {m.name: m.better for m in scalar_metrics()}
    out: dict[str, dict[str, float | int | None]] = {}
    names = numeric_metrics()
    members = ran(rows)
    table = metric_table(members, names)
    for j, name in enumerate(names):
        x = table[:, j][~np.isnan(table[:, j])]
        if x.size == 0:
            out[name] = {"mean": None, "p5": None, "p50": None, "p95": None, "worst": None,
                         "count": 0, "missing": len(members)}
            continue
        p5, p50, p95 = (float(v) for v in np.percentile(x, PERCENTILES))
        worst = float(x.min() if better[name] == "higher" else x.max())
        out[name] = {"mean": float(x.mean()), "p5": p5, "p50": p50, "p95": p95,
                     "worst": worst, "count": int(x.size),
                     "missing": len(members) - int(x.size)}
    return out


def violations(rows: Sequence[Mapping[str, Any]],
               constraints: Sequence[Constraint]) -> dict[str, float]:
    """Probability (fraction of members) of each violation.

    ``tipover`` (any ZMP left the polygon), ``voltage_limit``, ``diverged`` (the arm loop,
    or an axis loop that stopped), ``failed`` (the run was refused: unstabilizable,
    overflow), each constraint by its label, and ``any_constraint``.
    """
    n = len(rows)
    if n == 0:
        return {}
    out: dict[str, float] = {}
    for name, flags in FLAG_VIOLATIONS.items():
        out[name] = sum(any(r["metrics"].get(f) is True for f in flags) for r in rows) / n
    out["diverged"] = sum(r["status"] == "diverged" for r in rows) / n
    out["failed"] = sum(r["status"] == "failed" for r in rows) / n
    for c in constraints:
        out[c.label] = sum(r["status"] == "failed" or not c.met(r["metrics"]) for r in rows) / n
    if constraints:
        out["any_constraint"] = sum(
            r["status"] == "failed" or not all(c.met(r["metrics"]) for c in constraints)
            for r in rows) / n
    return out


def regression_sensitivity(x: np.ndarray, y: np.ndarray,
                           names: Sequence[str]) -> dict[str, Any] | None:
    """Standardized regression coefficients of ``y`` on the columns of ``x``, ranked.

    Returns:
        ``{"r2", "src": {name: coefficient}, "ranking": [names, most influential first]}``;
        None when y does not vary (every value the same: np.std of equal values need not be
        exactly 0, the mean rounds) or there are too few members (fewer than k + 2).
    """
    n, k = x.shape
    if n < k + 2 or np.ptp(y) == 0 or np.std(y) == 0:
        return None
    sx = x.std(axis=0)
    keep = sx > 0
    z = np.zeros_like(x)
    z[:, keep] = (x[:, keep] - x[:, keep].mean(axis=0)) / sx[keep]
    zy = (y - y.mean()) / y.std()
    coef, *_ = np.linalg.lstsq(np.column_stack([np.ones(n), z]), zy, rcond=None)
    src = coef[1:]
    fitted = np.column_stack([np.ones(n), z]) @ coef
    r2 = 1.0 - float(np.sum((zy - fitted) ** 2) / np.sum(zy ** 2))
    order = np.argsort(-np.abs(src))
    return {"r2": r2, "src": {names[j]: float(src[j]) for j in range(k)},
            "ranking": [names[j] for j in order]}


def regressions(rows: Sequence[Mapping[str, Any]], paths: Sequence[str],
                names: Sequence[str]) -> Iterator[tuple[str, np.ndarray, np.ndarray,
                                                        np.ndarray, dict[str, Any]]]:
    """Per metric of ``names`` with an SRC result: (name, keep, x, y, its SRC).

    ``keep`` indexes the members that ran and have a value, ``x`` their uncertain values,
    ``y`` the metric's. Every column comes from one table built in one pass over the
    members (:func:`metric_table`).
    """
    members = ran(rows)
    table = metric_table(members, names)
    values = np.array([r["values"] for r in members], dtype=float).reshape(len(members),
                                                                            len(paths))
    for j, name in enumerate(names):
        keep = np.flatnonzero(~np.isnan(table[:, j]))
        x, y = values[keep], table[keep, j]
        found = regression_sensitivity(x, y, paths)
        if found is not None:
            yield name, keep, x, y, found


def sensitivity(rows: Sequence[Mapping[str, Any]], paths: Sequence[str],
                metrics: Sequence[str] | None = None) -> dict[str, dict[str, Any]]:
    """SRC sensitivity of each numeric metric to the uncertain ``paths`` (the row values)."""
    return {name: found for name, _, _, _, found
            in regressions(rows, paths, tuple(metrics or numeric_metrics()))}
