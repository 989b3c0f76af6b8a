"""A study's member table as arrays for the Study tab's plots, and what is read from it.

The member rows are the study store's (``index``, ``status``, ``values`` in path order,
``metrics`` by registry name); a column is a path's values or a metric's, NaN where a
member has none (failed, or a step that never settled). The Pareto front of two axes uses
each metric's ``better`` direction from the registry; the statistics of a study that is
still running (violations, SRC ranking) are the core's own (:mod:`kdmr_core.study.stats`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from kdmr_core.metric_catalog import scalar_metrics
from kdmr_core.study.goals import Constraint, feasible
from kdmr_core.study.stats import numeric_metrics, sensitivity, violations

#: Most members drawn (a study may hold 100,000; a scatter of more shows nothing new).
DRAWN_MAX = 5000


def better(name: str) -> str | None:
    """``lower``, ``higher`` or None (a parameter, or a metric without a direction)."""
    return next((m.better for m in scalar_metrics() if m.name == name), None)


@dataclass(frozen=True)
class MemberTable:
    """The members of a study (in index order) and the columns the plots read.

    Attributes:
        paths: the design then uncertain paths (the order of each row's values).
        rows: the member rows (at most :data:`DRAWN_MAX`).
        constraints: the study's constraints.
        log_paths: the design parameters the spec samples on a log scale.
    """

    paths: tuple[str, ...]
    rows: tuple[dict[str, Any], ...]
    constraints: tuple[Constraint, ...]
    log_paths: frozenset[str] = frozenset()

    @classmethod
    def of(cls, paths: Sequence[str], rows: Sequence[dict[str, Any]],
           constraints: Sequence[Constraint], log_paths: Iterable[str] = ()) -> MemberTable:
        """The table of ``rows`` (the first DRAWN_MAX)."""
        return cls(tuple(paths), tuple(rows[:DRAWN_MAX]), tuple(constraints),
                   frozenset(log_paths))

    def scale(self, name: str) -> str | None:
        """A path's axis scale as the spec samples it (``log`` or ``linear``).

        None for a metric: the plot then judges by its values.
        """
        if name in self.paths:
            return "log" if name in self.log_paths else "linear"
        return None

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def indices(self) -> np.ndarray:
        """Each member's index."""
        return np.array([r["index"] for r in self.rows], dtype=int)

    def column(self, name: str) -> np.ndarray:
        """A path's values or a metric's, NaN where missing (or not a number)."""
        if name in self.paths:
            j = self.paths.index(name)
            return np.array([r["values"][j] for r in self.rows], dtype=float)
        out = np.full(len(self.rows), np.nan)
        for i, r in enumerate(self.rows):
            v = r["metrics"].get(name)
            if isinstance(v, int | float) and not isinstance(v, bool):
                out[i] = float(v)
        return out

    @property
    def ran(self) -> np.ndarray:
        """True for the members whose run was not refused."""
        return np.array([r["status"] != "failed" for r in self.rows], dtype=bool)

    @property
    def feasible(self) -> np.ndarray:
        """True for the members that ran and meet every constraint."""
        return np.array([feasible(r, self.constraints) for r in self.rows], dtype=bool)

    def failures(self) -> str | None:
        """Why members failed, most common reason first (None if none did)."""
        reasons = Counter(r["reason"] or "no reason given" for r in self.rows
                          if r["status"] == "failed")
        if not reasons:
            return None
        reason, n = reasons.most_common(1)[0]
        return f"{sum(reasons.values())} of {len(self.rows)} failed; most often ({n}×): {reason}"

    def violations(self) -> dict[str, float]:
        """Probability of each violation over the members so far (the core's statistics)."""
        return violations(self.rows, self.constraints)

    def sensitivity(self, metric: str) -> dict[str, Any] | None:
        """SRC sensitivity of ``metric`` to every path over the members so far.

        One regression on all of them (a robust tune's design and uncertain paths): each
        coefficient holds the others.
        """
        if not self.paths:
            return None
        return sensitivity(self.rows, self.paths, [metric]).get(metric)

    def worst(self, metric: str) -> int | None:
        """Index of the member with the worst value of ``metric`` (None if none has one)."""
        y = self.column(metric)
        if not np.isfinite(y).any():
            return None
        pick = np.nanargmin(y) if better(metric) == "higher" else np.nanargmax(y)
        return int(self.rows[int(pick)]["index"])


def axis_options(paths: Sequence[str]) -> tuple[str, ...]:
    """What a scatter axis can show: the study's paths, then every numeric metric."""
    return (*paths, *numeric_metrics())


def pareto_front(x: np.ndarray, y: np.ndarray, x_better: str | None,
                 y_better: str | None, keep: np.ndarray) -> np.ndarray:
    """Positions (sorted by x) of the points of ``keep`` that no other point dominates.

    Both axes need a direction (a metric's ``better``); otherwise there is no front. A point
    dominates another when it is no worse on both axes and better on one.
    """
    if x_better is None or y_better is None:
        return np.zeros(0, dtype=int)
    sx = 1.0 if x_better == "lower" else -1.0
    sy = 1.0 if y_better == "lower" else -1.0
    ok = np.flatnonzero(keep & np.isfinite(x) & np.isfinite(y))
    order = ok[np.lexsort((sy * y[ok], sx * x[ok]))]
    front, best = [], np.inf
    for i in order:
        if sy * y[i] < best:
            front.append(i)
            best = sy * y[i]
    return np.array(sorted(front, key=lambda i: x[i]), dtype=int)


def envelope(series: Sequence[Mapping[str, np.ndarray]], name: str) -> np.ndarray | None:
    """p5, p50, p95 (3, n) of series ``name`` over runs of one time grid (None if < 2 runs)."""
    stack = [np.asarray(s[name], dtype=float) for s in series if name in s]
    if len(stack) < 2:
        return None
    n = min(len(y) for y in stack)
    return np.percentile(np.stack([y[:n] for y in stack]), [5, 50, 95], axis=0)
