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

from collections.abc import Iterable, Iterator, Mapping, Sequence, Sized
from dataclasses import dataclass
from functools import cache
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


@cache
def numeric_metrics() -> tuple[str, ...]:
    """Names of the metrics that are numbers (summarized), in registry order."""
    return tuple(m.name for m in scalar_metrics()
                 if m.annotation in (float, float | None, int))


@cache
def _numeric_names() -> frozenset[str]:
    return frozenset(numeric_metrics())


def ran(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The members that ran (``ok`` or ``diverged``; not ``failed``), in order."""
    return [r for r in rows if r["status"] != "failed"]


def metric_table(rows: Sequence[Mapping[str, Any]], names: Sequence[str]) -> np.ndarray:
    """(members, metrics) array of the rows' metric values; NaN where one is not a number.

    One pass over the rows for every metric at once (the statistics read each metric's
    column of it): a flag (bool), a missing value or None is NaN. Metric values are finite
    (JSON), so NaN means "no value" only. When every name is a numeric metric (the
    registry's type: a number, or None when it has no value) numpy converts the rows as
    they are, None to NaN, ~3x sooner than checking each value (built twice, it was ~15 %
    of a 1,000-member robustness study's result phase).
    """
    if _numeric_names().issuperset(names):
        try:
            return np.array([list(map(r["metrics"].get, names)) for r in rows],
                            dtype=float).reshape(len(rows), len(names))
        except (TypeError, ValueError):  # a value of another type after all: check each
            pass
    table = np.full((len(rows), len(names)), np.nan)
    for i, r in enumerate(rows):
        table[i] = [v if isinstance(v, int | float) and not isinstance(v, bool) else np.nan
                    for v in map(r["metrics"].get, names)]
    return table


def column(rows: Sequence[Mapping[str, Any]], name: str) -> np.ndarray:
    """The values of metric ``name`` of the members that ran and have it."""
    values = metric_table(ran(rows), [name])[:, 0]
    return values[~np.isnan(values)]


def summary_of(table: np.ndarray,
               names: Sequence[str]) -> dict[str, dict[str, float | int | None]]:
    """:func:`summarize` of the members that ran, from their :func:`metric_table`."""
    better = {m.name: m.better for m in scalar_metrics()}
    out: dict[str, dict[str, float | int | None]] = {}
    members = table.shape[0]
    for j, name in enumerate(names):
        x = table[:, j][~np.isnan(table[:, j])]
        if x.size == 0:
            out[name] = {"mean": None, "p5": None, "p50": None, "p95": None, "worst": None,
                         "count": 0, "missing": members}
            continue
        p5, p50, p95 = (float(v) for v in np.percentile(x, PERCENTILES))
        worst = float(x.min() if better[name] == "higher" else x.max())
        out[name] = {"mean": float(x.mean()), "p5": p5, "p50": p50, "p95": p95,
                     "worst": worst, "count": int(x.size), "missing": members - int(x.size)}
    return out


def summarize(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float | int | None]]:
    """Per numeric metric: mean, p5, p50, p95, worst, and how many members had a value."""
    names = numeric_metrics()
    return summary_of(metric_table(ran(rows), names), names)


class ViolationCounts:
    """Counts of each violation over members added one at a time (see :func:`violations`).

    Args:
        constraints: the study's constraints (each counted by its label).
    """

    def __init__(self, constraints: Sequence[Constraint]) -> None:
        self.constraints = tuple(constraints)
        self.members = 0
        self.counts: dict[str, int] = dict.fromkeys(
            [*FLAG_VIOLATIONS, "diverged", "failed", *(c.label for c in self.constraints)], 0)
        if self.constraints:
            self.counts["any_constraint"] = 0

    def add(self, row: Mapping[str, Any]) -> None:
        """Count one member's violations."""
        self.members += 1
        metrics, status = row["metrics"], row["status"]
        for name, flags in FLAG_VIOLATIONS.items():
            self.counts[name] += any(metrics.get(f) is True for f in flags)
        self.counts["diverged"] += status == "diverged"
        failed = status == "failed"
        self.counts["failed"] += failed
        if self.constraints:
            met = [not failed and c.met(metrics) for c in self.constraints]
            for c, ok in zip(self.constraints, met, strict=True):
                self.counts[c.label] += not ok
            self.counts["any_constraint"] += not all(met)

    def fractions(self) -> dict[str, float]:
        """Each violation's probability (fraction of the members); empty with no members."""
        if self.members == 0:
            return {}
        return {name: count / self.members for name, count in self.counts.items()}

    @property
    def feasible(self) -> int:
        """Members that ran and met every constraint."""
        if self.constraints:
            return self.members - self.counts["any_constraint"]
        return self.members - self.counts["failed"]


def violations(rows: Sequence[Mapping[str, Any]],
               constraints: Sequence[Constraint]) -> dict[str, float]:
    """Probability (fraction of members) of each violation.

    ``tipover`` (any ZMP left the polygon), ``voltage_limit``, ``diverged`` (the arm loop,
    or an axis loop that stopped), ``failed`` (the run was refused: unstabilizable,
    overflow), each constraint by its label, and ``any_constraint``.
    """
    counts = ViolationCounts(constraints)
    for r in rows:
        counts.add(r)
    return counts.fractions()


@dataclass(frozen=True)
class MemberColumns:
    """What a study's statistics read of its members, gathered in one pass over them.

    Attributes:
        names: the metrics, the columns of ``table``.
        table: (members that ran, names): their :func:`metric_table`.
        values: (members that ran, parameters): their parameter values.
        violations: the violation counts over every member (None: not asked for).
    """

    names: tuple[str, ...]
    table: np.ndarray
    values: np.ndarray
    violations: ViolationCounts | None


def member_columns(rows: Iterable[Mapping[str, Any]], parameters: int,
                   constraints: Sequence[Constraint] | None,
                   names: Sequence[str] | None = None,
                   capacity: int | None = None, chunk: int = 2000) -> MemberColumns:
    """:class:`MemberColumns` of ``rows``, streamed: at most ``chunk`` row dicts held at once.

    So a study of any size up to the member cap gets its statistics from arrays (100,000
    members x ~70 metrics: ~55 MB), not a list of every member's dict (~10 kB each). With
    ``capacity`` (at least the number of rows; a sequence's length by default) the arrays
    are allocated once and filled, so they are never held twice. ``constraints`` None
    counts no violations (a later pass over the same members).
    """
    names = tuple(numeric_metrics() if names is None else names)
    if capacity is None and isinstance(rows, Sized):
        capacity = len(rows)
    counts = ViolationCounts(constraints) if constraints is not None else None
    table = np.empty((capacity or 0, len(names)))
    values = np.empty((capacity or 0, parameters))
    parts: list[tuple[np.ndarray, np.ndarray]] = []  # past the capacity (None: all rows)
    filled = 0
    pending: list[Mapping[str, Any]] = []

    def flush() -> None:
        nonlocal filled
        t = metric_table(pending, names)
        v = np.array([r["values"] for r in pending], dtype=float).reshape(len(pending),
                                                                          parameters)
        room = max(0, min(len(pending), table.shape[0] - filled))
        table[filled:filled + room], values[filled:filled + room] = t[:room], v[:room]
        filled += room
        if room < len(pending):
            parts.append((t[room:], v[room:]))
        pending.clear()

    for r in rows:
        if counts is not None:
            counts.add(r)
        if r["status"] != "failed":
            pending.append(r)
            if len(pending) >= chunk:
                flush()
    if pending:
        flush()
    if parts:
        return MemberColumns(names, np.concatenate([table[:filled], *(t for t, _ in parts)]),
                             np.concatenate([values[:filled], *(v for _, v in parts)]),
                             counts)
    return MemberColumns(names, table[:filled], values[:filled], counts)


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


def regressions_of(table: np.ndarray, values: np.ndarray, paths: Sequence[str],
                   names: Sequence[str]) -> Iterator[tuple[str, np.ndarray, np.ndarray,
                                                           np.ndarray, dict[str, Any]]]:
    """Per metric of ``names`` with an SRC result: (name, keep, x, y, its SRC).

    ``table`` (its columns ``names``) and ``values`` are the members that ran
    (:class:`MemberColumns`); ``keep`` indexes those that have a value, ``x`` their
    uncertain values, ``y`` the metric's.
    """
    for j, name in enumerate(names):
        keep = np.flatnonzero(~np.isnan(table[:, j]))
        x, y = values[keep], table[keep, j]
        found = regression_sensitivity(x, y, paths)
        if found is not None:
            yield name, keep, x, y, found


def regressions(rows: Sequence[Mapping[str, Any]], paths: Sequence[str],
                names: Sequence[str]) -> Iterator[tuple[str, np.ndarray, np.ndarray,
                                                        np.ndarray, dict[str, Any]]]:
    """:func:`regressions_of` the members ``rows`` (one table, one pass over them)."""
    columns = member_columns(rows, len(paths), None, names)
    return regressions_of(columns.table, columns.values, paths, columns.names)


def sensitivity(rows: Sequence[Mapping[str, Any]], paths: Sequence[str],
                metrics: Sequence[str] | None = None) -> dict[str, dict[str, Any]]:
    """SRC sensitivity of each numeric metric to the ``paths`` (the row values, all in one fit)."""
    return {name: found for name, _, _, _, found
            in regressions(rows, paths, tuple(metrics or numeric_metrics()))}
