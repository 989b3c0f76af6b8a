"""Metrics on signals whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.metrics import axis_metrics, settling_time, step_metrics
from kdmr_core.simulate import AxisResponse


def response(t: np.ndarray, v: np.ndarray, zmp_norm: np.ndarray | None = None,
             v_des: np.ndarray | None = None) -> AxisResponse:
    zero = np.zeros_like(t)
    z = zero if zmp_norm is None else zmp_norm
    return AxisResponse("pitch", t, v, zero if v_des is None else v_des, np.gradient(v, t),
                        zero, zero, zero, zero, z * 0.15, z)


def test_first_order_settles_at_tau_ln50() -> None:
    """1 - exp(-t/T) enters the 2 % band at T ln(50)."""
    t = np.arange(0, 10, 1e-4)
    T = 0.5
    ts = settling_time(t, 1 - np.exp(-t / T), 1.0, 0.02)
    assert ts == pytest.approx(T * np.log(50), abs=2e-4)


def test_second_order_overshoot_matches_formula() -> None:
    """Underdamped step: overshoot exp(-zeta pi / sqrt(1 - zeta^2))."""
    zeta, wn = 0.3, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    t = np.arange(0, 10, 1e-4)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    s = step_metrics(t, 2.0 * y, 0.0, np.inf, 0.0, 2.0)
    expected = np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert s.overshoot_pct == pytest.approx(100 * expected, rel=1e-4)
    assert s.overshoot_mps == pytest.approx(2.0 * expected, rel=1e-4)
    assert s.undershoot_mps == 0.0


def test_reverse_action_depth_and_duration() -> None:
    """v = -a sin(pi t / d) on [0, d], then positive: depth a, duration d."""
    t = np.arange(0, 3, 1e-3)
    a, d = 0.4, 0.6
    v = np.where(t < d, -a * np.sin(np.pi * t / d), 1.0 - np.exp(-(t - d) * 5))
    s = step_metrics(t, v, 0.0, np.inf, 0.0, 1.0)
    assert s.undershoot_mps == pytest.approx(a, rel=1e-5)
    assert s.undershoot_duration_s == pytest.approx(d, abs=2e-3)


def test_downward_step_measures_against_its_own_direction() -> None:
    """A step from 2 to 0 that first rises to 2.3 has a 0.3 undershoot."""
    t = np.arange(0, 4, 1e-3)
    v = 2.0 + 0.3 * np.sin(np.pi * t) * (t < 1) - 2.0 * (1 - np.exp(-(t - 1) * 4)) * (t >= 1)
    s = step_metrics(t, v, 0.0, np.inf, 2.0, 0.0)
    assert s.undershoot_mps == pytest.approx(0.3, rel=1e-4)


def test_never_settling_gives_none() -> None:
    t = np.linspace(0, 1, 101)
    assert settling_time(t, np.sin(20 * t), 0.0, 0.01) is None


def test_zmp_margin_and_tipover_flag() -> None:
    t = np.linspace(0, 2, 201)
    z = 1.2 * np.sin(np.pi * t / 2)  # leaves the polygon once it passes 1
    m = axis_metrics(response(t, np.zeros_like(t), z), VelocityCommand((), ()), 9.81, 0.15)
    assert m.zmp_peak_norm == pytest.approx(1.2, rel=1e-3)
    assert m.tipover
    assert m.tipover_time_s == pytest.approx(2 / np.pi * np.arcsin(1 / 1.2), abs=0.011)
    assert m.zmp_margin_min_m == pytest.approx(-0.2 * 0.15, rel=1e-2)


def test_peak_acceleration_in_g() -> None:
    t = np.linspace(0, 1, 10001)
    v = 9.81 * 0.5 * np.sin(2 * np.pi * t) / (2 * np.pi)  # a = 0.5 g cos(2 pi t)
    m = axis_metrics(response(t, v), VelocityCommand((), ()), 9.81, 0.15)
    assert m.peak_accel_g == pytest.approx(0.5, rel=1e-3)


@pytest.mark.parametrize("points,rule", [
    ([[1.0, 1.0], [0.5, 0.0]], "increase strictly"),
    ([[1.0, 1.0], [1.0, 0.0]], "increase strictly"),
    ([[-1.0, 1.0]], ">= 0"),
    ([[1.0, float("nan")]], "finite"),
    ([[1.0]], "pair"),
])
def test_bad_breakpoints_are_named(points: list, rule: str) -> None:
    with pytest.raises(ParameterError, match=rule) as info:
        VelocityCommand.from_breakpoints(points, field="pitch.v_des")
    assert info.value.field.startswith("pitch.v_des[")


def test_command_is_zero_before_first_breakpoint_and_right_continuous() -> None:
    c = VelocityCommand.from_breakpoints([[1.0, 2.0], [2.0, -1.0]])
    np.testing.assert_array_equal(c.sample(np.array([0.0, 0.999, 1.0, 1.5, 2.0, 5.0])),
                                  [0, 0, 2, 2, -1, -1])
    assert c.steps() == [(1.0, 0.0, 2.0), (2.0, 2.0, -1.0)]
