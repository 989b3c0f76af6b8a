"""The study spec: one object for REST, CLI and dashboard, and its checks (issue 12).

:class:`StudySpec` is what a client sends (YAML or JSON); :func:`plan` checks it against the
scenario schema's limits (:mod:`kdmr_core.study.paths`) and the metric registry
(:mod:`kdmr_core.metric_catalog`) and returns a :class:`StudyPlan`: the resolved base
scenario, the parsed paths, the goals and the number of members. Every refusal is a
:class:`~kdmr_core.errors.ParameterError` naming the spec field (``parameters[0].low``,
``constraints[1].metric``, ``samples``).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import prod
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from kdmr_core.errors import ParameterError
from kdmr_core.plant import AXES
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.study.goals import Constraint, Objective, check_goals
from kdmr_core.study.paths import FieldPath, field_path, set_values

#: Most members a study may have unless the server is configured otherwise.
MEMBERS_MAX_DEFAULT = 100_000

Kind = Literal["sweep", "robustness", "tune"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class DesignParameter(_Model):
    """A design parameter of a sweep or a tune: a scenario field and its range."""

    path: str = Field(max_length=200, description="scenario field, e.g. pitch.R[0][0], "
                                                  "arm.kp_x; an off-diagonal Q/R entry sets "
                                                  "its mirror too (symmetric)")
    low: float = Field(allow_inf_nan=False, description="lower end, in the field's unit")
    high: float = Field(allow_inf_nan=False, description="upper end, in the field's unit")
    scale: Literal["linear", "log"] = Field(default="linear", description="log: sampled "
                                            "uniformly in log10 (low > 0)")


class UncertainParameter(_Model):
    """An uncertain scenario field and its distribution (robustness, robust tune)."""

    path: str = Field(max_length=200, description="scenario field, e.g. arm.payload_kg")
    dist: Literal["uniform", "normal"] = Field(description="uniform on [low, high], or "
                                               "normal(mean, sd) truncated to [low, high]")
    low: float | None = Field(default=None, allow_inf_nan=False,
                              description="uniform: lower end (required); normal: truncation "
                                          "(default the field's minimum)")
    high: float | None = Field(default=None, allow_inf_nan=False,
                               description="uniform: upper end (required); normal: truncation "
                                           "(default the field's maximum)")
    mean: float | None = Field(default=None, allow_inf_nan=False, description="normal: mean")
    sd: float | None = Field(default=None, allow_inf_nan=False, gt=0,
                             description="normal: standard deviation (> 0)")


class Robust(_Model):
    """Tune each candidate under ``samples`` draws of the uncertain parameters."""

    samples: int = Field(ge=1, le=10_000, description="uncertainty draws per candidate (the "
                                                      "same draws for every candidate)")
    reduce: Literal["worst", "mean"] = Field(default="worst", description="how a candidate's "
                                             "draws combine: the worst value, or the mean")


class StudySpec(_Model):
    """A design study: a sweep, a robustness analysis or a constrained auto-tuning."""

    kind: Kind = Field(description="sweep | robustness | tune")
    base: ScenarioIn = Field(default_factory=ScenarioIn,  # type: ignore[arg-type]
                             description="the scenario every member starts from: any "
                                         "POST /api/v1/runs body")
    parameters: list[DesignParameter] = Field(default_factory=list, max_length=32,
                                              description="design parameters (sweep, tune)")
    uncertain: list[UncertainParameter] = Field(default_factory=list, max_length=32,
                                                description="uncertain parameters "
                                                            "(robustness, robust tune)")
    samples: int | None = Field(default=None, ge=1, description="members (sweep, "
                                "robustness) or trials (tune)")
    grid: list[int] | None = Field(default=None, description="sweep: points per parameter "
                                   "of a full grid, instead of samples")
    design: Literal["sobol", "lhs", "random"] = Field(
        default="sobol", description="sweep: space-filling design (scipy.stats.qmc Sobol, "
                                     "Latin hypercube) or plain random; robustness always "
                                     "draws a Latin hypercube")
    robust: Robust | None = Field(default=None, description="tune: evaluate each candidate "
                                                            "under uncertainty")
    objective: Objective | list[Objective] | None = Field(
        default=None, description="metric to minimize or maximize; a list: a Pareto front")
    constraints: list[Constraint] = Field(default_factory=list, max_length=32,
                                          description="every member (every draw of a robust "
                                                      "candidate) must meet them")
    batch: int = Field(default=16, ge=1, le=1024, description="tune: trials asked and "
                                                              "evaluated in parallel at once")
    seed: int = Field(default=0, ge=0, le=2**32 - 1, description="seed of every random draw")
    gains: Literal["nominal", "redesigned"] = Field(
        default="nominal",
        description="the gains a member with uncertain values runs: nominal, the LQR design "
                    "of the nominal robot (the base with the member's design values) run on "
                    "the changed one, as a real controller that does not know the truth; "
                    "redesigned, designed again on each member's robot (a gain schedule "
                    "that knows it)")


@dataclass(frozen=True)
class StudyPlan:
    """A checked spec: what the runner needs.

    Attributes:
        spec: the spec as sent.
        base_request: the base as a run request (JSON form).
        base: the complete base scenario (JSON form).
        parameters: (spec, parsed path) of each design parameter.
        uncertain: (spec, parsed path) of each uncertain parameter.
        objectives: the objectives (empty for a plain sweep / robustness).
        members: how many members the study runs.
        trials: tune: how many candidates; else the number of members.
    """

    spec: StudySpec
    base_request: dict[str, Any]
    base: dict[str, Any]
    parameters: tuple[tuple[DesignParameter, FieldPath], ...]
    uncertain: tuple[tuple[UncertainParameter, FieldPath], ...]
    objectives: tuple[Objective, ...]
    members: int
    trials: int

    @property
    def draws(self) -> int:
        """Members per trial: the robust samples of a tune, else 1."""
        robust = self.spec.robust
        return robust.samples if self.spec.kind == "tune" and robust else 1

    @property
    def nominal_from(self) -> int | None:
        """Where a member's uncertain values start if it runs the nominal gains, else None.

        ``gains: nominal`` with uncertain parameters: after the design values.
        """
        if self.spec.gains == "nominal" and self.uncertain:
            return len(self.parameters)
        return None

    @property
    def paths(self) -> tuple[str, ...]:
        """Every design then uncertain path, in spec order (the member table's columns)."""
        return tuple(p.path for p, _ in self.parameters) + tuple(u.path for u, _ in
                                                                 self.uncertain)


def plan(spec: StudySpec, members_max: int = MEMBERS_MAX_DEFAULT) -> StudyPlan:
    """Check ``spec`` and return its plan.

    Raises:
        ParameterError: naming the spec field and the rule.
    """
    try:
        base = resolve(spec.base)
    except ParameterError as exc:
        raise ParameterError(f"base.{exc.field}", exc.rule) from None
    request = spec.base.model_dump(mode="json", exclude_none=True)
    kind = spec.kind
    if kind == "robustness" and spec.parameters:
        raise ParameterError("parameters", "a robustness study evaluates the base design: "
                                           "put the design into base, not parameters")
    if kind != "robustness" and not spec.parameters:
        raise ParameterError("parameters", f"a {kind} needs at least one design parameter")
    if kind == "robustness" and not spec.uncertain:
        raise ParameterError("uncertain", "a robustness study needs uncertain parameters")
    if kind == "sweep" and spec.uncertain:
        raise ParameterError("uncertain", "a sweep varies design parameters only; use "
                                          "robustness, or a tune with robust")
    if kind == "tune" and spec.uncertain and spec.robust is None:
        raise ParameterError("robust", "a tune with uncertain parameters needs robust: "
                                       "{samples: N, reduce: worst}")
    if spec.robust is not None and (kind != "tune" or not spec.uncertain):
        raise ParameterError("robust", "robust applies to a tune with uncertain parameters")
    seen: dict[tuple[tuple[str, ...], tuple[int, ...]], str] = {}
    parameters = tuple((p, _design_path(p, i, seen)) for i, p in enumerate(spec.parameters))
    uncertain = tuple((u, _uncertain_path(u, i, seen)) for i, u in enumerate(spec.uncertain))
    base_json = base.model_dump(mode="json")
    for name, items in (("parameters", parameters), ("uncertain", uncertain)):
        for i, (_, fp) in enumerate(items):
            try:  # the path reaches into the base (an array it indexes is there)
                set_values(request, base_json, {fp: 0.0})
            except ParameterError as exc:
                raise ParameterError(f"{name}[{i}].path", exc.rule) from None
    if spec.gains == "nominal" and uncertain:
        _check_nominal(uncertain, base_json)
    objectives = _objectives(spec)
    check_goals(objectives, spec.constraints)
    trials, members = _count(spec)
    if members > members_max:
        raise ParameterError("samples" if spec.grid is None else "grid",
                             f"{members} members; at most {members_max} (the server's "
                             "member cap)")
    return StudyPlan(spec, request, base_json, parameters, uncertain,
                     objectives, members, trials)


#: Axis fields that only shape the design: an uncertain one changes nothing under nominal gains.
_DESIGN_ONLY = ("Q", "R", "K")


def _check_nominal(uncertain: tuple[tuple[UncertainParameter, FieldPath], ...],
                   base: dict[str, Any]) -> None:
    """Refuse what nominal gains cannot mean: an uncertain weight, a discrete base axis."""
    for i, (_, fp) in enumerate(uncertain):
        if fp.names[0] in AXES and fp.names[1] in _DESIGN_ONLY:
            raise ParameterError(f"uncertain[{i}].path", f"{fp.path!r} only shapes the design: "
                                 "with gains: nominal every member runs the nominal gain, so "
                                 "it changes nothing; make it a design parameter, or set "
                                 "gains: redesigned")
    for axis in AXES:
        if base[axis]["controller"] != "continuous":
            raise ParameterError("gains", f"nominal gains are continuous gains ({axis}.K) and "
                                 f"the base's {axis} runs the discrete controller: set "
                                 "gains: redesigned, or the continuous controller")


def _objectives(spec: StudySpec) -> tuple[Objective, ...]:
    objective = spec.objective
    objectives = () if objective is None else (
        tuple(objective) if isinstance(objective, list) else (objective,))
    if spec.kind == "tune" and not objectives:
        raise ParameterError("objective", "a tune needs an objective")
    if isinstance(objective, list) and not objectives:
        raise ParameterError("objective", "an empty list: name at least one metric")
    return objectives


def _count(spec: StudySpec) -> tuple[int, int]:
    if spec.kind == "sweep" and spec.grid is not None:
        if spec.samples is not None:
            raise ParameterError("grid", "give grid or samples, not both")
        if len(spec.grid) != len(spec.parameters) or min(spec.grid) < 1:
            raise ParameterError("grid", f"one count >= 1 per parameter "
                                         f"({len(spec.parameters)})")
        n = prod(spec.grid)
        return n, n
    if spec.grid is not None:
        raise ParameterError("grid", "only a sweep takes a grid")
    if spec.samples is None:
        raise ParameterError("samples", f"a {spec.kind} needs samples")
    draws = spec.robust.samples if spec.robust is not None else 1
    return spec.samples, spec.samples * draws


def _claim(fp: FieldPath, field: str,
           seen: dict[tuple[tuple[str, ...], tuple[int, ...]], str]) -> None:
    keys = [(fp.names, fp.indices)] + ([(fp.names, fp.mirror)] if fp.mirror else [])
    for key in keys:
        if key in seen:
            raise ParameterError(field, f"{fp.path!r} is already set by {seen[key]}")
    for key in keys:
        seen[key] = field


def _design_path(p: DesignParameter, i: int,
                 seen: dict[tuple[tuple[str, ...], tuple[int, ...]], str]) -> FieldPath:
    field = f"parameters[{i}]"
    fp = field_path(p.path, f"{field}.path")
    _claim(fp, f"{field}.path", seen)
    fp.check(p.low, f"{field}.low")
    fp.check(p.high, f"{field}.high")
    if not p.low < p.high:
        raise ParameterError(f"{field}.high", f"must exceed low ({p.low:g})")
    if p.scale == "log" and p.low <= 0:
        raise ParameterError(f"{field}.low", "a log scale needs low > 0")
    return fp


def _uncertain_path(u: UncertainParameter, i: int,
                    seen: dict[tuple[tuple[str, ...], tuple[int, ...]], str]) -> FieldPath:
    field = f"uncertain[{i}]"
    fp = field_path(u.path, f"{field}.path")
    _claim(fp, f"{field}.path", seen)
    if u.dist == "uniform":
        for name in ("low", "high"):
            if getattr(u, name) is None:
                raise ParameterError(f"{field}.{name}", "a uniform distribution needs low "
                                                        "and high")
        if u.mean is not None or u.sd is not None:
            raise ParameterError(f"{field}.mean", "a uniform distribution takes low and "
                                                  "high only")
    else:
        for name in ("mean", "sd"):
            if getattr(u, name) is None:
                raise ParameterError(f"{field}.{name}", "a normal distribution needs mean "
                                                        "and sd")
    low, high = truncation(u, fp)
    fp.check(low, f"{field}.low")
    fp.check(high, f"{field}.high")
    if not low < high:
        raise ParameterError(f"{field}.high", f"must exceed low ({low:g})")
    if u.mean is not None and not low <= u.mean <= high:
        raise ParameterError(f"{field}.mean", f"must lie in [low, high] = [{low:g}, {high:g}]")
    return fp


def truncation(u: UncertainParameter, fp: FieldPath) -> tuple[float, float]:
    """The support [low, high] of an uncertain parameter (a normal's default: the limits)."""
    low = u.low if u.low is not None else _bound(fp.minimum, fp.exclusive_minimum, -1)
    high = u.high if u.high is not None else _bound(fp.maximum, fp.exclusive_maximum, 1)
    return low, high


def _bound(inclusive: float | None, exclusive: float | None, side: int) -> float:
    if inclusive is not None:
        return inclusive
    if exclusive is not None:  # the nearest float inside an open limit
        import math
        return math.nextafter(exclusive, side * math.inf)
    return side * 1e12
