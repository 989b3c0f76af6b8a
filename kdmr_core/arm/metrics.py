"""Figures of merit of the arm in the loop (the registry's ``arm.*``), over the valid part.

A loop that diverged holds its last valid sample (:mod:`kdmr_core.arm.loop`); these metrics
cover the samples before that, and ``status`` says what happened.

Which ZMP each reads: ``zmp_peak_*``, ``zmp_margin_*`` and ``zmp_linear_diff_*`` the pivot
plane's (docs/model.md 8, the plane of eq. (3)); ``zmp_floor_*`` and ``tipover`` the floor's
(section 13), which is where the robot tips. With ``plant.pivot_height_m = 0`` they agree.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from kdmr_core.arm.loop import STATUS_BLOWUP, STATUS_SINGULAR, ArmTrace
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.metrics import declare_tipover
from kdmr_core.registry import MetricGroup, Thresholds

_REASONS = {STATUS_BLOWUP: "the state blew up (non-finite, |joint rate| > 1000 rad/s or "
                           "|joint acceleration| > 10^6 rad/s^2)",
            STATUS_SINGULAR: "the CCT Jacobian J_c became singular"}


@dataclass(frozen=True)
class ArmContext:
    """What the arm metrics are computed from (output grid, channel-major series).

    Attributes:
        t_s: output sample times [s].
        trace: the loop's raw output.
        x_des_m: (3, m) desired end-effector position [m].
        zmp_norm: (2, m) whole-system ZMP over the half spans [-].
        zmp_linear_norm: (2, m) the linear models' ZMP, eq. (3) [-].
        half_spans_m: (2,) the support polygon's half spans [m].
        params: the arm's settings.
        step_s: the loop's integration step, which turns step counts into times [s].
        zmp_floor_norm: (2, m) the whole-system ZMP on the floor [-]; None: the pivot plane's.
    """

    t_s: np.ndarray
    trace: ArmTrace
    x_des_m: np.ndarray
    zmp_norm: np.ndarray
    zmp_linear_norm: np.ndarray
    half_spans_m: np.ndarray
    params: ArmScenario
    step_s: float
    zmp_floor_norm: np.ndarray | None = None

    @property
    def valid(self) -> int:
        """Number of valid output samples (at least one)."""
        return max(self.trace.valid, 1)

    @cached_property
    def ee_error_peak_m(self) -> np.ndarray:
        """Max |X_d - X| per axis [m]."""
        v = self.valid
        return np.abs(self.x_des_m[:, :v] - self.trace.x_m[:, :v]).max(axis=1)

    @cached_property
    def zmp_peaks(self) -> np.ndarray:
        """Max |ZMP| per axis over the half spans [-]."""
        return np.abs(self.zmp_norm[:, :self.valid]).max(axis=1)

    @cached_property
    def floor(self) -> np.ndarray:
        """(2, m) the whole-system ZMP on the floor (the pivot plane's when not given) [-]."""
        return self.zmp_norm if self.zmp_floor_norm is None else self.zmp_floor_norm

    @cached_property
    def floor_peaks(self) -> np.ndarray:
        """Max |floor ZMP| per axis over the half spans [-]."""
        return np.abs(self.floor[:, :self.valid]).max(axis=1)

    @cached_property
    def outside(self) -> np.ndarray:
        """Indices of the samples whose floor ZMP is outside the polygon."""
        return np.flatnonzero((np.abs(self.floor[:, :self.valid]) > 1.0).any(axis=0))

    @cached_property
    def voltage_peaks_v(self) -> np.ndarray:
        """Max |V_i| applied per joint [V]."""
        return np.abs(self.trace.voltage_v[:, :self.valid]).max(axis=1)

    def linear_diff(self, axis: int) -> float:
        """Max |whole-system - linear-model ZMP| along x (0) or y (1) [-]."""
        v = self.valid
        return float(np.abs(self.zmp_norm[axis, :v] - self.zmp_linear_norm[axis, :v]).max())


ARM = MetricGroup[ArmContext]("arm", ("arm",), "figures of merit of the arm in the loop (CCT, "
                                               "whole-system ZMP, motor voltages)")
_EE: dict[str, Any] = {"better": "lower", "thresholds": Thresholds(warn=0.002), "fmt": "{:.2f}",
       "scale": 1000.0, "row": "EE error x / y / z [mm]"}
_ZMP: dict[str, Any] = {"better": "lower", "thresholds": Thresholds(warn=0.8, fail=1.0),
        "row": "ZMP x / y peak, pivot plane [-]"}
_FLOOR: dict[str, Any] = {**_ZMP, "row": "ZMP x / y peak, floor [-]"}


@ARM.metric("-", annotation=str, thresholds=Thresholds(pass_if="ok"), label="status")
def status(c: ArmContext) -> str:
    """Whether the loop ran to the end: "ok", or "diverged at t = ... s: <why>"."""
    if not c.trace.status:
        return "ok"
    return f"diverged at t = {c.trace.fail_step * c.step_s:.3f} s: {_REASONS[c.trace.status]}"


@ARM.metric("s", annotation=float | None)
def diverged_at_s(c: ArmContext) -> float | None:
    """When the arm loop diverged; null if it did not."""
    return c.trace.fail_step * c.step_s if c.trace.status else None


@ARM.metric("m", label="EE error x [mm]", key_metric=True, **_EE)
def ee_error_peak_x_m(c: ArmContext) -> float:
    """Max |X_d - X| along x."""
    return float(c.ee_error_peak_m[0])


@ARM.metric("m", label="EE error y [mm]", **_EE)
def ee_error_peak_y_m(c: ArmContext) -> float:
    """Max |X_d - X| along y."""
    return float(c.ee_error_peak_m[1])


@ARM.metric("m", label="EE error z [mm]", **_EE)
def ee_error_peak_z_m(c: ArmContext) -> float:
    """Max |X_d - X| along z."""
    return float(c.ee_error_peak_m[2])


@ARM.metric("-", label="ZMP x peak [-]", key_metric=True, **_ZMP)
def zmp_peak_x_norm(c: ArmContext) -> float:
    """Max |whole-system ZMP x| / half span, in the pivot plane."""
    return float(c.zmp_peaks[0])


@ARM.metric("-", label="ZMP y peak [-]", key_metric=True, **_ZMP)
def zmp_peak_y_norm(c: ArmContext) -> float:
    """Max |whole-system ZMP y| / half span, in the pivot plane."""
    return float(c.zmp_peaks[1])


@ARM.metric("-", better="higher", thresholds=Thresholds(warn=0.2, fail=0.0))
def zmp_margin_min_norm(c: ArmContext) -> float:
    """1 - the larger of the two pivot-plane peaks."""
    return float(1.0 - c.zmp_peaks.max())


@ARM.metric("m", better="higher", label="ZMP margin, pivot plane [mm]", fmt="{:.0f}",
            scale=1000.0)
def zmp_margin_min_m(c: ArmContext) -> float:
    """The smallest distance of the pivot-plane whole-system ZMP to an edge of the polygon."""
    return float(((1.0 - c.zmp_peaks) * c.half_spans_m).min())


def _floor_peak(i: int) -> Callable[[ArmContext], float]:
    return lambda c: float(c.floor_peaks[i])


for _i, _c in enumerate("xy"):  # the floor's peaks (docs/model.md 13), where the robot tips
    ARM.declare(f"zmp_floor_peak_{_c}_norm", "-",
                f"Max |whole-system ZMP {_c} on the floor| / half span.", _floor_peak(_i),
                label=f"floor ZMP {_c} peak [-]", **_FLOOR)


@ARM.metric("-", better="higher", thresholds=Thresholds(warn=0.2, fail=0.0))
def zmp_floor_margin_min_norm(c: ArmContext) -> float:
    """1 - the larger of the two floor peaks."""
    return float(1.0 - c.floor_peaks.max())


@ARM.metric("m", better="higher", label="ZMP margin, floor [mm]", fmt="{:.0f}", scale=1000.0)
def zmp_floor_margin_min_m(c: ArmContext) -> float:
    """The smallest distance of the whole-system floor ZMP to an edge of the polygon."""
    return float(((1.0 - c.floor_peaks) * c.half_spans_m).min())


declare_tipover(ARM, "the whole-system ZMP on the floor", lambda c: c.t_s, lambda c: c.outside)


@ARM.metric("-", better="lower")
def zmp_linear_diff_peak_x_norm(c: ArmContext) -> float:
    """Max |whole-system - linear-model ZMP| along x."""
    return c.linear_diff(0)


@ARM.metric("-", better="lower")
def zmp_linear_diff_peak_y_norm(c: ArmContext) -> float:
    """Max |whole-system - linear-model ZMP| along y."""
    return c.linear_diff(1)


@ARM.metric("N m", annotation=list[float])
def torque_peak_nm(c: ArmContext) -> tuple[float, ...]:
    """Max |tau_i| per joint 1..5 (link side)."""
    return tuple(float(x) for x in np.abs(c.trace.tau_nm[:, :c.valid]).max(axis=1))


@ARM.metric("V", better="lower", label="peak voltage [V]", fmt="{:.1f}", key_metric=True)
def voltage_peak_v(c: ArmContext) -> float:
    """Largest |motor voltage| demanded (before any clipping at the supply)."""
    return float(max(c.trace.peak_demand_v, c.voltage_peaks_v.max()))


@ARM.metric("-", annotation=int, label="peak voltage joint")
def voltage_peak_joint(c: ArmContext) -> int:
    """The joint (1..5) with the largest applied voltage."""
    return int(np.argmax(c.voltage_peaks_v)) + 1


@ARM.metric("V", label="supply [V]", fmt="{:g}")
def supply_v(c: ArmContext) -> float:
    """The supply voltage limit."""
    return c.params.supply_v


@ARM.metric("-", annotation=bool, thresholds=Thresholds(fail_if=True),
            label="over the supply")
def voltage_limit_exceeded(c: ArmContext) -> bool:
    """A demanded voltage exceeded the supply."""
    return c.trace.over_limit_step >= 0


@ARM.metric("s", annotation=float | None)
def voltage_limit_time_s(c: ArmContext) -> float | None:
    """First instant a demand exceeded the supply; null if never."""
    over = c.trace.over_limit_step
    return over * c.step_s if over >= 0 else None
