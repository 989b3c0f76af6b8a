"""The real machine's limits among the axis metrics (``pitch.*``, ``roll.*``; docs/model.md 14-15).

Declared on :data:`kdmr_core.metrics.AXIS` beside the paper's figures: the wheels' traction
(required over available friction, from the floor ZMP), the time the LQR's inputs spent at
their limits, the time-stepped loop's status, and how far the nonlinear pendulum's floor ZMP
strays from the linear model's. :mod:`kdmr_core.metrics` imports this module, so the group is
complete wherever it is used.

A response without :class:`~kdmr_core.axis_limits.AxisLimits` (the paper's model alone) has
no traction model: those metrics are null; nothing was clipped (0 s) and no loop
stopped ("ok").
"""

from __future__ import annotations

from kdmr_core.metrics import AXIS, AxisContext
from kdmr_core.registry import Thresholds

_NEED = Thresholds(warn=0.8, fail=1.0)


@AXIS.metric("-", annotation=float | None, better="lower", thresholds=_NEED,
             label="traction need / μN [-]")
def traction_ratio_peak(c: AxisContext) -> float | None:
    """Peak of the horizontal force the wheels must pass over mu times their normal load.

    Pitch: the driven rear pair alone (casters roll free), loaded from the floor ZMP; roll: all
    four tyres. Above 1 the wheels slip (docs/model.md, 14).
    """
    return c.traction_peak


@AXIS.metric("-", annotation=bool | None, thresholds=Thresholds(fail_if=True),
             label="wheels slip")
def slip(c: AxisContext) -> bool | None:
    """The traction ratio exceeded 1 at some sample (flagged; the model still gets f)."""
    return None if c.traction_peak is None else c.traction_peak > 1.0


@AXIS.metric("s", annotation=float | None, better="lower", label="slipping for [s]")
def slip_time_s(c: AxisContext) -> float | None:
    """Total time the wheels slip: every output interval whose left sample slips."""
    if c.traction is None or c.traction_peak is None:
        return None
    return c.traction.slip_time_s if c.traction_peak > 1.0 else 0.0


@AXIS.metric("s", annotation=float | None)
def slip_start_s(c: AxisContext) -> float | None:
    """First instant the wheels slip; null if never (or without a traction model)."""
    if c.traction is None or c.traction_peak is None or c.traction_peak <= 1.0:
        return None
    return c.traction.slip_start_s


@AXIS.metric("s", better="lower", label="saturated for [s]")
def saturated_time_s(c: AxisContext) -> float:
    """Time the LQR's force or torque demand exceeded its limit (f_max_n, tau_max_nm)."""
    return 0.0 if c.limits is None else c.limits.saturated_time_s[0]


@AXIS.metric("s", better="lower")
def saturated_time_f_s(c: AxisContext) -> float:
    """Time the force demand exceeded f_max_n."""
    return 0.0 if c.limits is None else c.limits.saturated_time_s[1]


@AXIS.metric("s", better="lower")
def saturated_time_tau_s(c: AxisContext) -> float:
    """Time the torque demand exceeded tau_max_nm."""
    return 0.0 if c.limits is None else c.limits.saturated_time_s[2]


@AXIS.metric("-", annotation=str, thresholds=Thresholds(pass_if="ok"), label="status")
def status(c: AxisContext) -> str:
    """Whether the axis ran to the end: "ok", or why its time-stepped loop stopped.

    A clipped loop can lose the pendulum (|phi| >= 90 deg); the series then hold the last
    valid sample.
    """
    return "ok" if c.limits is None else c.limits.status


@AXIS.metric("-", annotation=float | None, better="lower",
             thresholds=Thresholds(warn=0.05, fail=0.2), label="nonlinear ZMP Δ [-]")
def nonlinear_zmp_deviation(c: AxisContext) -> float | None:
    """Peak |floor ZMP of the nonlinear pendulum - the linear model's| / half span.

    Same gains, limits and command (``<axis>.nonlinear: true``); null when not run. Where it
    grows, the linear model stops being trustworthy (docs/model.md, 15).
    """
    return None if c.limits is None else c.limits.nonlinear_zmp_deviation


@AXIS.metric("-", annotation=str | None, thresholds=Thresholds(pass_if="ok"))
def nonlinear_status(c: AxisContext) -> str | None:
    """The nonlinear run's status ("ok" or why it stopped); null when not run."""
    return None if c.limits is None else c.limits.nonlinear_status
