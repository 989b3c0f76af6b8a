"""Step-response and ZMP metrics of one axis' response (the registry's ``pitch.*``, ``roll.*``).

Each change of the velocity command is a *step*; a step's window runs from its time to the
next step (or the end of the run). Per step:

* undershoot (reverse action): the largest excursion of v *against* the step direction,
  measured from v at the step time, and how long v stays on the wrong side of that value;
* overshoot: the largest excursion of v *beyond* the new command;
* settling time: from the step until |v - v_des| stays within the settling band (2 % of the
  step size by default, the axis' ``settling_band``) (None when it has not settled by the end
  of the window);
* rise and peak time as python-control's ``step_info`` defines them on the step's window,
  from the step instant (rise: 10 % to 90 % of the step; peak: the largest |v - v_from|),
  by :func:`kdmr_core.step_info.velocity_step_info`.

The axis metrics report the worst step, plus ZMP figures over the whole run, and what the
real machine's limits add (docs/model.md, 13-15): the ZMP on the floor, the wheels' traction,
the time the inputs spent clipped and how far the nonlinear pendulum's ZMP strays.

Which ZMP each reads: ``zmp_peak_norm`` and ``zmp_margin_*`` the linear model's in the pivot
plane (eq. (3), the paper's figure); ``zmp_floor_*``, ``tipover`` and the traction the floor's,
which is where the robot tips and the wheels push. With ``plant.pivot_height_m = 0`` the two
ZMPs are the same, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Annotated, TypeVar

import numpy as np
from pydantic import Field

from kdmr_core.command import VelocityCommand
from kdmr_core.registry import MetricGroup, MetricValues, Thresholds
from kdmr_core.simulate import AxisResponse
from kdmr_core.step_info import SETTLING_BAND, StepInfo, settling_time
from kdmr_core.step_kernel import step_figures, step_timing
from kdmr_core.traction import TractionResponse

if TYPE_CHECKING:
    from kdmr_core.axis_limits import AxisLimits


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step of the command (see module docstring)."""

    t_s: Annotated[float, Field(description="time of the step [s]")]
    from_mps: Annotated[float, Field(description="command before the step [m/s]")]
    to_mps: Annotated[float, Field(description="command after the step [m/s]")]
    undershoot_mps: Annotated[float, Field(
        description="deepest reverse action against the step direction, >= 0 [m/s]")]
    undershoot_duration_s: Annotated[float, Field(
        description="how long v stays on the wrong side, >= 0 [s]")]
    overshoot_mps: Annotated[float, Field(
        description="largest excursion beyond the new command, >= 0 [m/s]")]
    overshoot_pct: Annotated[float, Field(
        description="overshoot in % of the step size, >= 0 [%]")]
    settling_time_s: Annotated[float | None, Field(
        description="until |v - v_des| stays within the settling band of the step [s]; null "
                    "if never")]


def _window(t_s: np.ndarray, t_step: float, t_end: float) -> np.ndarray:
    """Mask of the samples of the step at ``t_step`` whose window ends at ``t_end``."""
    return (t_s >= t_step) & (t_s < t_end) if t_end < t_s[-1] else (t_s >= t_step)


def step_metrics(t_s: np.ndarray, v: np.ndarray, t_step: float, t_end: float,
                 v_from: float, v_to: float, band: float = SETTLING_BAND) -> StepMetrics:
    """Undershoot, overshoot and settling of the step at ``t_step`` inside [t_step, t_end).

    Settled means within ``band`` x |step| of the new command.
    """
    size = v_to - v_from
    direction = np.sign(size)
    inside = _window(t_s, t_step, t_end)
    tw, vw = t_s[inside], v[inside]
    if tw.size == 0:
        return StepMetrics(t_step, v_from, v_to, 0.0, 0.0, 0.0, 0.0, None)
    progress = direction * (vw - vw[0])
    undershoot = float(max(0.0, -progress.min()))
    wrong_side = progress < 0
    if wrong_side.any():
        # the reverse action: from the last sample before v turns the wrong way until v is
        # back at its value at the step (or the window ends)
        first = max(int(np.argmax(wrong_side)), 1)
        back = np.flatnonzero(~wrong_side[first:])
        stop = first + int(back[0]) if back.size else len(tw) - 1
        reverse_s = float(tw[stop] - tw[first - 1])
    else:
        reverse_s = 0.0
    beyond = direction * (vw - v_to)
    overshoot = float(max(0.0, beyond.max()))
    settle = settling_time(tw, vw, v_to, band * abs(size))
    return StepMetrics(t_step, v_from, v_to, undershoot, reverse_s, overshoot,
                       100.0 * overshoot / abs(size), settle)


@dataclass(frozen=True)
class AxisContext:
    """What the axis metrics are computed from (the response carries its ``limits``)."""

    response: AxisResponse
    command: VelocityCommand
    g_mps2: float
    half_span_m: float
    band: float = SETTLING_BAND

    @property
    def limits(self) -> AxisLimits | None:
        """The real machine's limits of the response; None for the paper's model alone."""
        return self.response.limits

    @cached_property
    def windows(self) -> tuple[tuple[float, float, float, float], ...]:
        """(t_step, t_end, from, to) of every step that happens inside the run."""
        changes = self.command.steps()
        t_last = self.response.t_s[-1]
        return tuple((ts, changes[i + 1][0] if i + 1 < len(changes) else float("inf"), a, b)
                     for i, (ts, a, b) in enumerate(changes) if ts <= t_last)

    @cached_property
    def steps(self) -> tuple[StepMetrics, ...]:
        """Per-step metrics, in time order (:func:`step_metrics`, compiled).

        :func:`kdmr_core.step_kernel.step_figures` computes them, bit for bit
        :func:`step_metrics`' figures.
        """
        r = self.response
        out = []
        for t0, t1, a, b in self.windows:
            figures = step_figures(r.t_s, r.v_mps, t0, t1, a, b, self.band)
            out.append(StepMetrics(t0, a, b, *(figures or (0.0, 0.0, 0.0, 0.0, None))))
        return tuple(out)

    @cached_property
    def step_infos(self) -> tuple[StepInfo | None, ...]:
        """Rise, peak and settling times of every step (python-control's step_info).

        None for a step whose window holds no sample (the next step follows within one).
        :func:`kdmr_core.step_kernel.step_timing` computes them, bit for bit
        :func:`kdmr_core.step_info.velocity_step_info`'s.
        """
        r = self.response
        return tuple(step_timing(r.t_s, r.v_mps, t0, t1, a, b, self.band)
                     for t0, t1, a, b in self.windows)

    @cached_property
    def zmp_peak(self) -> float:
        """Max |ZMP| over the half span [-]."""
        return float(np.abs(self.response.zmp_norm).max())

    @cached_property
    def zmp_floor_norm(self) -> np.ndarray:
        """The ZMP on the floor over the half span (without limits: the pivot plane's) [-]."""
        return self.response.zmp_norm if self.limits is None else self.limits.zmp_floor_norm

    @cached_property
    def zmp_floor_peak(self) -> float:
        """Max |floor ZMP| over the half span [-]."""
        return float(np.abs(self.zmp_floor_norm).max())

    @cached_property
    def outside(self) -> np.ndarray:
        """Indices of the samples whose floor ZMP is outside the support polygon."""
        if self.zmp_floor_peak <= 1.0:
            return np.empty(0, dtype=np.intp)
        return np.flatnonzero(np.abs(self.zmp_floor_norm) > 1.0)

    @property
    def traction(self) -> TractionResponse | None:
        """The wheels' traction, if the run modelled it."""
        return None if self.limits is None else self.limits.traction

    @cached_property
    def traction_peak(self) -> float | None:
        """Peak traction ratio [-]; None without a traction model."""
        return None if self.traction is None else self.traction.traction_ratio_peak

    def worst(self, key: str) -> StepMetrics | None:
        """The step with the largest value of ``key`` (None without steps)."""
        return max(self.steps, key=lambda s: getattr(s, key), default=None)


C = TypeVar("C")

AXIS = MetricGroup[AxisContext]("axis", ("pitch", "roll"),
                                "figures of merit of one axis: the worst step, and the ZMP "
                                "over the whole run")
_NONE_WARNS = Thresholds(none_is="warn")


@AXIS.metric("-", better="lower", label="peak |a| [g]", key_metric=True)
def peak_accel_g(c: AxisContext) -> float:
    """Max |dv/dt| / g over the run."""
    return float(np.abs(c.response.accel_mps2).max() / c.g_mps2)


@AXIS.metric("m/s", better="lower", label="undershoot [m/s]", key_metric=True)
def undershoot_mps(c: AxisContext) -> float:
    """Deepest reverse action of any step, against the step direction, >= 0."""
    worst = c.worst("undershoot_mps")
    return worst.undershoot_mps if worst else 0.0


@AXIS.metric("s", better="lower", label="reverse for [s]")
def undershoot_duration_s(c: AxisContext) -> float:
    """How long v stays on the wrong side in that step, >= 0."""
    worst = c.worst("undershoot_mps")
    return worst.undershoot_duration_s if worst else 0.0


@AXIS.metric("m/s", better="lower")
def overshoot_mps(c: AxisContext) -> float:
    """Largest excursion of any step beyond its new command, >= 0."""
    worst = c.worst("overshoot_mps")
    return worst.overshoot_mps if worst else 0.0


@AXIS.metric("%", better="lower", label="overshoot [%]", fmt="{:.1f}", key_metric=True)
def overshoot_pct(c: AxisContext) -> float:
    """That overshoot in % of its step, >= 0."""
    worst = c.worst("overshoot_mps")
    return worst.overshoot_pct if worst else 0.0


@AXIS.metric("s", annotation=float | None, better="lower", thresholds=_NONE_WARNS,
             label="settling [s]", fmt="{:.2f}", key_metric=True)
def settling_time_s(c: AxisContext) -> float | None:
    """Longest settling time of the steps; null if a step never settled.

    A step has settled when |v - v_des| stays within settling_band of the step size.
    """
    settles = [s.settling_time_s for s in c.steps]
    if any(s is None for s in settles):
        return None
    return max((s for s in settles if s is not None), default=0.0)


@AXIS.metric("-", label="settling band [%]", fmt="{:g}", scale=100.0)
def settling_band(c: AxisContext) -> float:
    """The band settling_time_s uses, as a fraction of each step's size (the axis' setting)."""
    return c.band


@AXIS.metric("s", annotation=float | None, better="lower", thresholds=_NONE_WARNS,
             label="rise 10-90 % [s]")
def rise_time_s(c: AxisContext) -> float | None:
    """Longest 10-90 % rise time of the steps; null if a step never reached 90 %.

    As python-control's step_info defines it, on the step's window (null too for a step
    whose window holds no sample).
    """
    return _slowest(s.rise_time_s if s else None for s in c.step_infos)


@AXIS.metric("s", label="peak time [s]")
def peak_time_s(c: AxisContext) -> float:
    """Latest peak time of the steps, from the step instant (0 without steps).

    The instant of the largest |v - v_from|, as python-control's step_info defines it (for a
    response without overshoot, the end of the step's window); steps without a sample (the
    next follows within one sample) have none.
    """
    return max((s.peak_time_s for s in c.step_infos if s), default=0.0)


@AXIS.metric("m/s", annotation=float | None, label="steady-state error [m/s]", fmt="{:.2g}")
def steady_state_error_mps(c: AxisContext) -> float | None:
    """The velocity error v_des - v at the end of the run; null if the run stopped early.

    A time-stepped loop that stopped (the pendulum fell, the state blew up; ``status``
    says when) holds its last valid sample to the end: that is no steady state.
    """
    if c.limits is not None and c.limits.status != "ok":
        return None
    return float(c.response.v_des_mps[-1] - c.response.v_mps[-1])


_ZMP_LIMITS = Thresholds(warn=0.8, fail=1.0)


@AXIS.metric("-", better="lower", thresholds=_ZMP_LIMITS, label="peak |ZMP| eq. 3 [-]",
             key_metric=True)
def zmp_peak_norm(c: AxisContext) -> float:
    """Max |ZMP| / half span in the pivot plane (eq. (3), the paper's figure), >= 0."""
    return c.zmp_peak


@AXIS.metric("-", better="higher", thresholds=Thresholds(warn=0.2, fail=0.0))
def zmp_margin_min_norm(c: AxisContext) -> float:
    """1 - zmp_peak_norm: the pivot-plane ZMP's closest approach to the edge, <= 1."""
    return 1.0 - c.zmp_peak


@AXIS.metric("m", better="higher", label="ZMP margin eq. 3 [mm]", fmt="{:.0f}", scale=1000.0)
def zmp_margin_min_m(c: AxisContext) -> float:
    """The same margin in metres."""
    return (1.0 - c.zmp_peak) * c.half_span_m


# The same three figures on the floor (docs/model.md 13), where the robot tips.
for _key, _unit, _text, _compute, _options in (
        ("zmp_floor_peak_norm", "-", "Max |ZMP on the floor| / half span (docs/model.md 13); "
         "above 1 the robot tips.", lambda c: c.zmp_floor_peak,
         {"better": "lower", "thresholds": _ZMP_LIMITS, "label": "peak |ZMP| floor [-]"}),
        ("zmp_floor_margin_min_norm", "-", "1 - zmp_floor_peak_norm: the floor ZMP's closest "
         "approach to the edge, <= 1.", lambda c: 1.0 - c.zmp_floor_peak,
         {"better": "higher", "thresholds": Thresholds(warn=0.2, fail=0.0)}),
        ("zmp_floor_margin_min_m", "m", "The same floor margin in metres.",
         lambda c: (1.0 - c.zmp_floor_peak) * c.half_span_m,
         {"better": "higher", "label": "ZMP margin floor [mm]", "fmt": "{:.0f}",
          "scale": 1000.0})):
    AXIS.declare(_key, _unit, _text, _compute, **_options)


def declare_tipover(group: MetricGroup[C], zmp: str, times: Callable[[C], np.ndarray],
                    outside: Callable[[C], np.ndarray]) -> None:
    """Declare ``tipover`` and ``tipover_time_s`` of ``group`` for the ZMP called ``zmp``.

    ``outside`` gives the indices of the samples (at ``times``) whose ZMP is outside the
    support polygon.
    """
    group.declare("tipover", "-", f"{zmp[0].upper()}{zmp[1:]} left the support polygon "
                  "(|ZMP| > half span).",
                  lambda c: bool(outside(c).size), annotation=bool,
                  thresholds=Thresholds(fail_if=True), label="tip-over", key_metric=True)
    group.declare("tipover_time_s", "s", f"First instant {zmp} left the support polygon; "
                  "null if never.", lambda c: float(times(c)[outside(c)[0]])
                  if outside(c).size else None, annotation=float | None)


declare_tipover(AXIS, "the ZMP on the floor", lambda c: c.response.t_s, lambda c: c.outside)


@AXIS.metric("-", annotation=list[StepMetrics])
def steps(c: AxisContext) -> tuple[StepMetrics, ...]:
    """Per-step metrics, in time order."""
    return c.steps


def _slowest(times: Iterable[float | None]) -> float | None:
    """The largest of the steps' times; None if any step has none (0 without steps)."""
    values = list(times)
    if any(t is None for t in values):
        return None
    return max((t for t in values if t is not None), default=0.0)


def axis_metrics(response: AxisResponse, command: VelocityCommand, g_mps2: float,
                 half_span_m: float, band: float = SETTLING_BAND) -> MetricValues:
    """Every axis metric of ``response`` to ``command`` (see :data:`AXIS`).

    Steps settle within ``band`` x |step|.
    """
    return AXIS.compute(AxisContext(response, command, g_mps2, half_span_m, band))


# The limits' metrics live in their own module on this group (traction, clipping, the
# nonlinear pendulum); importing it here keeps AXIS complete wherever it is used.
from kdmr_core import limit_metrics  # noqa: E402, F401
