"""Step-response and ZMP metrics of one axis' response.

Each change of the velocity command is a *step*; a step's window runs from its time to the
next step (or the end of the run). Per step:

* undershoot (reverse action): the largest excursion of v *against* the step direction,
  measured from v at the step time, and how long v stays on the wrong side of that value;
* overshoot: the largest excursion of v *beyond* the new command;
* settling time: from the step until |v - v_des| stays within 2 % of the step size
  (None when it has not settled by the end of the window).

The axis metrics report the worst step, plus ZMP figures over the whole run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core.command import VelocityCommand
from kdmr_core.simulate import AxisResponse

#: Settling band as a fraction of the step size.
SETTLING_BAND = 0.02


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step of the command (see module docstring)."""

    t_s: float
    from_mps: float
    to_mps: float
    undershoot_mps: float
    undershoot_duration_s: float
    overshoot_mps: float
    overshoot_pct: float
    settling_time_s: float | None


@dataclass(frozen=True)
class AxisMetrics:
    """Figures of merit of one axis (worst step; ZMP over the whole run).

    Attributes:
        peak_accel_g: max |dv/dt| / g [-].
        undershoot_mps, undershoot_duration_s: deepest reverse action and its duration.
        overshoot_mps, overshoot_pct: largest overshoot, absolute and in % of its step.
        settling_time_s: longest 2 % settling time; None if a step never settles.
        steady_state_error_mps: v_des - v at the end of the run.
        zmp_peak_norm: max |ZMP| over the half span [-].
        zmp_margin_min_norm: 1 - zmp_peak_norm, the closest approach to the edge [-].
        zmp_margin_min_m: the same in metres.
        tipover: the ZMP left the support polygon.
        tipover_time_s: first instant it did, else None.
        steps: per-step metrics.
    """

    peak_accel_g: float
    undershoot_mps: float
    undershoot_duration_s: float
    overshoot_mps: float
    overshoot_pct: float
    settling_time_s: float | None
    steady_state_error_mps: float
    zmp_peak_norm: float
    zmp_margin_min_norm: float
    zmp_margin_min_m: float
    tipover: bool
    tipover_time_s: float | None
    steps: tuple[StepMetrics, ...]


def settling_time(t_s: np.ndarray, y: np.ndarray, target: float, band: float) -> float | None:
    """Time from t_s[0] after which |y - target| <= band for good; None if never."""
    outside = np.flatnonzero(np.abs(y - target) > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == len(y) - 1:
        return None
    return float(t_s[last + 1] - t_s[0])


def step_metrics(t_s: np.ndarray, v: np.ndarray, t_step: float, t_end: float,
                 v_from: float, v_to: float) -> StepMetrics:
    """Undershoot, overshoot and settling of the step at ``t_step`` inside [t_step, t_end)."""
    size = v_to - v_from
    direction = np.sign(size)
    inside = (t_s >= t_step) & (t_s < t_end) if t_end < t_s[-1] else (t_s >= t_step)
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
    settle = settling_time(tw, vw, v_to, SETTLING_BAND * abs(size))
    return StepMetrics(t_step, v_from, v_to, undershoot, reverse_s, overshoot,
                       100.0 * overshoot / abs(size), settle)


def axis_metrics(response: AxisResponse, command: VelocityCommand, g_mps2: float,
                 half_span_m: float) -> AxisMetrics:
    """Compute :class:`AxisMetrics` of ``response`` to ``command``."""
    t, v = response.t_s, response.v_mps
    changes = command.steps()
    steps = tuple(
        step_metrics(t, v, ts, changes[i + 1][0] if i + 1 < len(changes) else float("inf"),
                     a, b)
        for i, (ts, a, b) in enumerate(changes)
        if ts <= t[-1]
    )
    zmp_abs = np.abs(response.zmp_norm)
    peak = float(zmp_abs.max())
    out = np.flatnonzero(zmp_abs > 1.0)
    settles = [s.settling_time_s for s in steps]
    worst_under = max(steps, key=lambda s: s.undershoot_mps, default=None)
    worst_over = max(steps, key=lambda s: s.overshoot_mps, default=None)
    return AxisMetrics(
        peak_accel_g=float(np.abs(response.accel_mps2).max() / g_mps2),
        undershoot_mps=worst_under.undershoot_mps if worst_under else 0.0,
        undershoot_duration_s=worst_under.undershoot_duration_s if worst_under else 0.0,
        overshoot_mps=worst_over.overshoot_mps if worst_over else 0.0,
        overshoot_pct=worst_over.overshoot_pct if worst_over else 0.0,
        settling_time_s=(None if any(s is None for s in settles)
                         else max((s for s in settles if s is not None), default=0.0)),
        steady_state_error_mps=float(response.v_des_mps[-1] - v[-1]),
        zmp_peak_norm=peak,
        zmp_margin_min_norm=1.0 - peak,
        zmp_margin_min_m=(1.0 - peak) * half_span_m,
        tipover=bool(out.size),
        tipover_time_s=float(t[out[0]]) if out.size else None,
        steps=steps,
    )
