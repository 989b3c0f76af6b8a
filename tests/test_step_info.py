"""Step timing against closed forms, python-control's step_info and the existing metrics."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.metrics import axis_metrics
from kdmr_core.plant import Plant
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.simulate import simulate_axis, time_grid
from kdmr_core.step_info import velocity_step_info

DT = 1e-3


def _lag(tau: float, t_step: float, v_from: float, v_to: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, t_step + 12 * tau, DT)
    y = np.where(t < t_step, v_from,
                 v_to + (v_from - v_to) * np.exp(-np.clip(t - t_step, 0, None) / tau))
    return t, y


@pytest.mark.parametrize(("v_from", "v_to"), [(0.0, 2.0), (1.5, 3.5), (3.0, -1.0)])
@pytest.mark.parametrize("band", [0.02, 0.05])
def test_first_order_lag_matches_closed_forms(v_from: float, v_to: float, band: float) -> None:
    """v = v_to + (v_from - v_to) e^{-t/tau}: 10-90 % rise tau ln 9, settling tau ln(1/band),
    both within one sample (the times are sample instants); no overshoot, so the peak is the
    last sample of the window."""
    tau, t_step = 0.4, 1.0
    t, y = _lag(tau, t_step, v_from, v_to)
    info = velocity_step_info(t, y, t_step, v_from, v_to, band=band)
    assert info.rise_time_s == pytest.approx(tau * np.log(9.0), abs=DT)
    assert info.settling_time_s == pytest.approx(tau * np.log(1.0 / band), abs=DT)
    assert info.peak_time_s == pytest.approx(t[-1] - t_step, abs=1e-12)
    assert info.peak_mps == pytest.approx(abs(y[-1] - v_from), rel=1e-12)
    assert info.band == band


def test_equals_python_controls_step_info_of_the_system() -> None:
    """An underdamped second order, sampled from control.step_response and shifted to a step
    from 1 to 3 at t = 0.5: the same rise and settling as control.step_info on the system, and
    the peak at pi / (omega_n sqrt(1 - zeta^2)) within a sample."""
    wn, zeta = 4.0, 0.3
    sys_ = ct.tf([wn**2], [1.0, 2 * zeta * wn, wn**2])
    T = np.arange(0.0, 8.0, DT)
    _, y = ct.step_response(sys_, T)
    ref = ct.step_info(sys_, T, SettlingTimeThreshold=0.02)
    t_step, v_from, v_to = 0.5, 1.0, 3.0
    info = velocity_step_info(T + t_step, v_from + (v_to - v_from) * y, t_step, v_from, v_to)
    assert info.rise_time_s == pytest.approx(ref["RiseTime"], abs=1e-12)
    assert info.settling_time_s == pytest.approx(ref["SettlingTime"], abs=1e-12)
    assert info.peak_time_s == pytest.approx(ref["PeakTime"], abs=1e-12)
    assert info.peak_time_s == pytest.approx(np.pi / (wn * np.sqrt(1 - zeta**2)), abs=DT)
    assert info.peak_mps == pytest.approx(2.0 * (1 + np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))),
                                          rel=1e-5)


@pytest.mark.parametrize(("axis", "Q", "R", "v"), [("pitch", MODEL1_Q, MODEL1_R, 3.5),
                                                   ("roll", MODEL2_Q, MODEL2_R, 1.0)])
def test_settling_time_equals_the_metrics_on_an_lqr_step(plant: Plant, axis: str,
                                                         Q: object, R: object, v: float) -> None:
    """The paper's Fig. 5 steps: the 2 % settling time is the one kdmr_core.metrics reports, and
    the rise is after the reverse action (the 10 % level is crossed forward)."""
    design = design_axis(plant, axis, Q, R)
    command = VelocityCommand.from_breakpoints([[1.0, v]])
    r = simulate_axis(plant, axis, design, command, time_grid(6.0, DT))
    m = axis_metrics(r, command, plant.g_mps2, plant.half_span_m(axis))
    info = velocity_step_info(r.t_s, r.v_mps, 1.0, 0.0, v)
    assert info.settling_time_s == pytest.approx(m.settling_time_s, abs=1e-9)
    assert info.rise_time_s is not None and 0 < info.rise_time_s < info.settling_time_s
    k10 = np.flatnonzero((r.t_s >= 1.0) & (r.v_mps >= 0.1 * v))[0]
    k90 = np.flatnonzero((r.t_s >= 1.0) & (r.v_mps >= 0.9 * v))[0]
    assert info.rise_time_s == pytest.approx(r.t_s[k90] - r.t_s[k10], abs=1e-12)


def test_window_ending_before_the_rise_gives_no_rise_and_no_settling() -> None:
    """Cut at 0.5 tau the lag is at 39 %: no rise time, not settled; the peak is the last sample."""
    tau = 0.4
    t, y = _lag(tau, 0.0, 0.0, 1.0)
    info = velocity_step_info(t, y, 0.0, 0.0, 1.0, t_end_s=0.5 * tau)
    assert info.rise_time_s is None and info.settling_time_s is None
    last = np.flatnonzero(t < 0.5 * tau)[-1]
    assert info.peak_time_s == pytest.approx(t[last], abs=1e-12)
    info = velocity_step_info(t, y, 0.0, 0.0, 1.0, t_end_s=0.5 * tau, band=0.7)
    assert info.settling_time_s == pytest.approx(tau * np.log(1 / 0.7), abs=DT)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"band": 0.0}, "band"), ({"band": 1.0}, "band"), ({"band": float("nan")}, "band"),
    ({"v_to": 0.0}, "v_to"), ({"rise_limits": (0.9, 0.1)}, "rise_limits"),
    ({"t_step_s": 100.0}, "t_step_s"), ({"y": np.ones(3)}, "y"),
    ({"t_s": np.zeros(1000)}, "t_s"), ({"v_from": float("inf")}, "v_from"),
])
def test_bad_input_names_the_field(kwargs: dict[str, object], field: str) -> None:
    args: dict[str, object] = {"t_s": np.arange(1000) * DT, "y": np.linspace(0, 1, 1000),
                               "t_step_s": 0.0, "v_from": 0.0, "v_to": 1.0}
    args.update(kwargs)
    with pytest.raises(ParameterError) as err:
        velocity_step_info(**args)  # type: ignore[arg-type]
    assert err.value.field == field
