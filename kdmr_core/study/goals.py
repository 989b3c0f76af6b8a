"""Objectives and constraints of a study, on a member's metrics by dotted name.

A constraint is met or not (:meth:`Constraint.met`) and has a violation, <= 0 when met and
the larger the worse (:meth:`Constraint.violation`: what optuna's ``constraints_func``
takes). A metric that is missing (``None``: a step that never settled, a member that
failed) meets no constraint and has no objective value.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping, Sequence
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from kdmr_core.errors import ParameterError
from kdmr_core.metric_catalog import metric

Op = Literal[">=", "<=", ">", "<", "==", "!="]
_OPS = {">=": operator.ge, "<=": operator.le, ">": operator.gt, "<": operator.lt,
        "==": operator.eq, "!=": operator.ne}
#: The violation of a constraint on a missing value, or of a flag or text constraint.
MISSING_VIOLATION = 1e9


class Objective(BaseModel):
    """A metric to minimize or maximize."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    metric: str = Field(max_length=100, description="registry name, e.g. "
                                                    "pitch.settling_time_s")
    goal: Literal["minimize", "maximize"] = Field(description="minimize or maximize")

    def value(self, metrics: Mapping[str, Any]) -> float | None:
        """The objective of a member (None when missing)."""
        v = metrics.get(self.metric)
        return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


class Constraint(BaseModel):
    """A bound every feasible member meets: ``metric op value``."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    metric: str = Field(max_length=100, description="registry name, e.g. pitch.peak_accel_g")
    op: Op = Field(description=">=, <=, >, <, == or !=")
    value: float | bool | str = Field(description="the bound: a number, a flag (true/false) "
                                                   "or a text (arm.status == ok)")

    def met(self, metrics: Mapping[str, Any]) -> bool:
        """Whether a member's metrics meet the constraint (False when the metric is missing)."""
        v = metrics.get(self.metric)
        if v is None:
            return False
        return bool(_OPS[self.op](v, self.value))

    def violation(self, metrics: Mapping[str, Any]) -> float:
        """<= 0 when met; for numbers the distance past the bound, else MISSING_VIOLATION."""
        v = metrics.get(self.metric)
        numeric = isinstance(v, int | float) and not isinstance(v, bool)
        if v is None:
            return MISSING_VIOLATION
        if numeric and self.op in (">=", ">", "<=", "<"):
            d = float(self.value) - float(v) if self.op[0] == ">" else float(v) - float(self.value)
            return d if self.met(metrics) else max(d, 1e-300)
        return 0.0 if self.met(metrics) else MISSING_VIOLATION

    @property
    def label(self) -> str:
        """``metric op value`` as text (a column of the violation table)."""
        value = str(self.value).lower() if isinstance(self.value, bool) else self.value
        return f"{self.metric} {self.op} {value}"


def check_goals(objectives: Sequence[Objective], constraints: Sequence[Constraint]) -> None:
    """Check every metric name and the type of every bound against the registry.

    Raises:
        ParameterError: naming ``objective[i].metric``, ``constraints[i].metric``, ``.op`` or
            ``.value``.
    """
    for i, o in enumerate(objectives):
        field = "objective.metric" if len(objectives) == 1 else f"objective[{i}].metric"
        m = metric(o.metric, field)
        if m.annotation not in (float, float | None, int):
            raise ParameterError(field, f"{o.metric} is not a number ({m.annotation}); an "
                                        "objective must be")
    for i, c in enumerate(constraints):
        field = f"constraints[{i}]"
        m = metric(c.metric, f"{field}.metric")
        if m.annotation not in (float, float | None, int, bool, str):
            raise ParameterError(f"{field}.metric", f"{c.metric} is not a scalar")
        number = m.annotation in (float, float | None, int)
        if number and (isinstance(c.value, bool) or not isinstance(c.value, int | float)):
            raise ParameterError(f"{field}.value", f"{c.metric} is a number: give a number")
        if number and not math.isfinite(float(c.value)):
            raise ParameterError(f"{field}.value", "must be finite")
        if m.annotation is bool and not isinstance(c.value, bool):
            raise ParameterError(f"{field}.value", f"{c.metric} is a flag: give true or false")
        if m.annotation is str and not isinstance(c.value, str):
            raise ParameterError(f"{field}.value", f"{c.metric} is a text: give a string")
        if not number and c.op not in ("==", "!="):
            raise ParameterError(f"{field}.op", f"{c.metric} is not a number: use == or !=")


def feasible(member: Mapping[str, Any], constraints: Sequence[Constraint]) -> bool:
    """A member that ran (ok or with a diverged arm) and meets every constraint."""
    if member["status"] == "failed":
        return False
    return all(c.met(member["metrics"]) for c in constraints)


def reduce_values(values: Sequence[float | None], goal: str, how: str) -> float | None:
    """One value of a candidate's draws: the worst (for ``goal``) or the mean.

    None if any draw has none.
    """
    if not values or any(v is None for v in values):
        return None
    present = [float(v) for v in values if v is not None]
    if how == "mean":
        return math.fsum(present) / len(present)
    return max(present) if goal == "minimize" else min(present)
