"""The sampled-and-held axis controller against independent discretizations and the limit T -> 0."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest

from kdmr_core.axis_loop import simulate_axis_loop
from kdmr_core.command import VelocityCommand
from kdmr_core.discrete import design_discrete_axis
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.run import run_scenario
from kdmr_core.sampled import simulate_sampled_axis
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.simulate import simulate_axis, time_grid

WEIGHTS = {"fixed-zmp": (MODEL1_Q, MODEL1_R), "relaxed-zmp": (MODEL2_Q, MODEL2_R)}
SERIES = ("v_mps", "phi_rad", "phi_dot_radps", "f_n", "tau_nm", "accel_mps2", "zmp_m")


def _kd(plant: Plant, axis: str, preset: str, T: float) -> np.ndarray:
    Q, R = WEIGHTS[preset]
    return design_discrete_axis(plant, axis, Q, R, T).K


def _recursion(plant: Plant, axis: str, K: np.ndarray, T: float, command: VelocityCommand,
               n: int) -> tuple[np.ndarray, np.ndarray]:
    """x_{k+1} = Phi x_k + Gamma u_k from python-control's zero-order-hold c2d at T, with
    u_k = K (x_d(kT) - x_k): the states and inputs at the control instants."""
    A, B = linear_model(plant, axis)
    d = ct.c2d(ct.ss(A, B, np.eye(3), 0), T, method="zoh")
    x, u = np.zeros((n, 3)), np.zeros((n, 2))
    for k in range(n):
        e = np.array([command.sample(np.array([k * T]))[0], 0.0, 0.0]) - x[k]
        u[k] = K @ e
        if k + 1 < n:
            x[k + 1] = d.A @ x[k] + d.B @ u[k]
    return x, u


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
@pytest.mark.parametrize("hold", [1, 5])
def test_states_at_the_control_instants_are_the_c2d_recursion(plant: Plant, axis: str,
                                                              preset: str, hold: int) -> None:
    """Every control instant's state and input equal python-control's ZOH recursion (c2d of
    the open-loop plant at T, fed back by hand) within 1e-10 of each series' peak; with the
    control period 5 output steps, the samples between instants carry the held input."""
    h = 1e-3
    T = hold * h
    t = time_grid(4.0, h)
    command = VelocityCommand.from_breakpoints([(0.5, 2.0), (2.2, -1.0)])
    K = _kd(plant, axis, preset, T)
    r = simulate_sampled_axis(plant, axis, K, T, command, t)
    x, u = _recursion(plant, axis, K, T, command, (len(t) - 1) // hold + 1)
    states = np.column_stack([r.v_mps, r.phi_rad, r.phi_dot_radps])[::hold]
    inputs = np.column_stack([r.f_n, r.tau_nm])[::hold]
    for ours, ref in ((states, x), (inputs, u)):
        scale = np.abs(ref).max(axis=0) + 1e-300
        assert np.all(np.abs(ours - ref) <= 1e-10 * scale)
    f = r.f_n.reshape(-1)[:-1].reshape(-1, hold)  # each period's samples hold one input
    assert np.array_equal(f, np.repeat(f[:, :1], hold, axis=1))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("T", [0.5e-3, 1e-3, 20e-3])
def test_equals_the_axis_loops_sample_and_hold(plant: Plant, axis: str, T: float) -> None:
    """The same sampled loop by the other implementation (RK4 between events, exact for a
    linear plant to rounding: docs/model.md 15): within 1e-9 of each series' peak, control
    faster and slower than the 1 ms output."""
    t = time_grid(3.0, 1e-3)
    command = VelocityCommand.from_breakpoints([(0.3, 1.5), (1.7, 0.0)])
    K = _kd(plant, axis, "relaxed-zmp", T)
    ours = simulate_sampled_axis(plant, axis, K, T, command, t)
    ref = simulate_axis_loop(plant, axis, K, command, t, control_dt_s=T)
    for name in SERIES:
        a, b = getattr(ours, name), getattr(ref, name)
        assert np.abs(a - b).max() <= 1e-9 * np.abs(b).max(), name


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
def test_converges_to_the_continuous_loop(plant: Plant, axis: str, preset: str) -> None:
    """At the control instants the lqrd loop tracks the continuous one to O(T^2) in the state
    and O(T) in the input: Phi - Gamma K_d = e^{(A - BK) T} + O(T^3) per period (docs/model.md
    12) sums to O(T^2) over a fixed time, while u_k = K_d x_k ~ K x(t_k + T/2) leads the
    continuous input by half a period. Halving T (4, 2, 1, 0.5 ms) divides the velocity error
    by 4 +- 0.4 and the force error by 2 +- 0.2."""
    Q, R = WEIGHTS[preset]
    h = 0.25e-3
    t = time_grid(3.0, h)
    command = VelocityCommand.from_breakpoints([(0.5, 1.0)])
    cont = simulate_axis(plant, axis, design_axis(plant, axis, Q, R), command, t)
    v_err, f_err = [], []
    for T in (4e-3, 2e-3, 1e-3, 0.5e-3):
        r = simulate_sampled_axis(plant, axis, _kd(plant, axis, preset, T), T, command, t)
        k = int(round(T / h))
        v_err.append(np.abs(r.v_mps - cont.v_mps)[::k].max())
        f_err.append(np.abs(r.f_n - cont.f_n)[::k].max())
    v_ratio, f_ratio = np.array(v_err[:-1]) / v_err[1:], np.array(f_err[:-1]) / f_err[1:]
    assert np.all(np.abs(v_ratio - 4.0) < 0.4), v_ratio
    assert np.all(np.abs(f_ratio - 2.0) < 0.2), f_ratio
    assert v_err[-1] < 1e-5  # m/s, on a 1 m/s step


def test_a_breakpoint_between_instants_acts_at_the_next_one(plant: Plant) -> None:
    """A 10 ms controller sees a step commanded at 1.004 s only at 1.010 s: the input is 0
    before (the loop at rest) and K_d[:, 0] v_des from 1.010 s on; v_des itself is the
    command at each sample."""
    T = 10e-3
    t = time_grid(1.1, 1e-3)
    command = VelocityCommand.from_breakpoints([(1.004, 2.0)])
    K = _kd(plant, "pitch", "fixed-zmp", T)
    r = simulate_sampled_axis(plant, "pitch", K, T, command, t)
    k_step = int(round(1.010 / 1e-3))
    assert np.all(r.f_n[:k_step] == 0.0) and np.all(r.tau_nm[:k_step] == 0.0)
    assert r.f_n[k_step] == pytest.approx(K[0, 0] * 2.0, rel=1e-12)
    assert np.array_equal(r.v_des_mps, command.sample(t))


def test_rates_that_do_not_fit_the_grid_are_named(plant: Plant) -> None:
    t = time_grid(1.0, 1e-3)
    command = VelocityCommand.from_breakpoints([(0.1, 1.0)])
    K = _kd(plant, "roll", "relaxed-zmp", 1e-3)
    with pytest.raises(ParameterError) as err:
        simulate_sampled_axis(plant, "roll", K, 1 / 300, command, t, field="roll.control_rate_hz")
    assert err.value.field == "roll.control_rate_hz" and "whole multiple" in str(err.value)
    with pytest.raises(ParameterError) as err:
        simulate_sampled_axis(plant, "roll", K, 1e-6, command, time_grid(60.0, 1e-3),
                              field="roll.control_rate_hz")
    assert "must not exceed" in str(err.value)


def test_a_scenario_runs_the_discrete_controller_and_defaults_to_the_continuous(
        plant: Plant) -> None:
    """run_scenario: the default (continuous) pitch response is simulate_axis' bit for bit;
    `controller: discrete` at 20 Hz is the sampled loop of the lqrd gain at 50 ms (the arm
    driven by it, the run finite); at 1 kHz its metrics are within 1 % of the continuous."""
    base = run_scenario(resolve(ScenarioIn(duration_s=5.0)))
    spec = base.scenario.pitch
    command = VelocityCommand.from_breakpoints(spec.v_des)
    ref = simulate_axis(plant, "pitch", base.pitch.design, command, base.t_s)
    assert np.array_equal(base.pitch.response.v_mps, ref.v_mps)
    slow = run_scenario(resolve(ScenarioIn(duration_s=5.0, pitch={
        "controller": "discrete", "control_rate_hz": 20.0})))
    K = design_discrete_axis(plant, "pitch", spec.Q, spec.R, 0.05).K
    held = simulate_sampled_axis(plant, "pitch", K, 0.05, command, base.t_s)
    assert np.array_equal(slow.pitch.response.f_n, held.f_n)
    assert slow.arm.metrics.status == "ok"
    assert slow.pitch.metrics.peak_accel_g != base.pitch.metrics.peak_accel_g
    fast = run_scenario(resolve(ScenarioIn(duration_s=5.0, pitch={"controller": "discrete"})))
    for key in ("peak_accel_g", "undershoot_mps", "settling_time_s"):
        assert fast.pitch.metrics[key] == pytest.approx(base.pitch.metrics[key], rel=1e-2), key


def test_settling_band_sets_the_settling_metric(plant: Plant) -> None:
    """With settling_band 0.05 the settling time is the instant after which |v - v_des|
    stays within 5 % of the step, found by hand on the series; 2 % is later."""
    run = run_scenario(resolve(ScenarioIn(duration_s=6.0, pitch={"settling_band": 0.05})))
    r = run.pitch.response
    t0, size = 1.0, 3.5
    outside = np.flatnonzero((r.t_s >= t0) & (np.abs(r.v_mps - 3.5) > 0.05 * size))
    expected = r.t_s[outside[-1] + 1] - t0
    assert run.pitch.metrics.settling_time_s == pytest.approx(expected, abs=1e-12)
    assert run.pitch.metrics.settling_band == 0.05
    default = run_scenario(resolve(ScenarioIn(duration_s=6.0)))
    assert default.pitch.metrics.settling_time_s > expected


def test_the_axis_fields_at_their_defaults_leave_run_ids_unchanged() -> None:
    """controller, control_rate_hz and settling_band at their defaults are not in the id (the
    runs and links stored before them hold); any other value is."""
    from kdmr_core.run import MODEL_VERSION
    from kdmr_core.scenario import canonical_json, run_id

    base = resolve(ScenarioIn())
    data = json.loads(canonical_json(base))
    for axis in ("pitch", "roll"):
        assert not {"controller", "control_rate_hz", "settling_band"} & set(data[axis])
    ids = {run_id(resolve(ScenarioIn(pitch=change)), MODEL_VERSION) for change in (
        {"controller": "discrete"}, {"control_rate_hz": 500.0}, {"settling_band": 0.05})}
    assert len(ids) == 3 and run_id(base, MODEL_VERSION) not in ids


def test_the_discrete_controller_under_input_limits_and_beside_the_nonlinear_pendulum(
        plant: Plant) -> None:
    """With f clipped at 300 N the run goes through the axis loop, sampled and held at the
    controller's 100 Hz with the lqrd gain (the same loop called directly gives the same
    series); the input holds over each 10 ms; the nonlinear pendulum runs the same
    controller; a rate that does not fit the grid is refused there too."""
    from kdmr_core.floor import floor_of

    spec = {"controller": "discrete", "control_rate_hz": 100.0, "f_max_n": 300.0,
            "nonlinear": True}
    run = run_scenario(resolve(ScenarioIn(duration_s=3.0, pitch=spec)))
    s = run.scenario.pitch
    K = design_discrete_axis(plant, "pitch", s.Q, s.R, 0.01).K
    command = VelocityCommand.from_breakpoints(s.v_des)
    ref = simulate_axis_loop(plant, "pitch", K, command, run.t_s, f_max_n=300.0,
                             control_dt_s=0.01, floor=floor_of(plant))
    assert np.array_equal(run.pitch.response.f_n, ref.f_n)
    assert np.array_equal(run.pitch.response.v_mps, ref.v_mps)
    f = run.pitch.response.f_n[:-1].reshape(-1, 10)
    assert np.array_equal(f, np.repeat(f[:, :1], 10, axis=1)) and np.abs(f).max() == 300.0
    assert run.pitch.nonlinear is not None
    nl = run.pitch.nonlinear.loop.f_n[:-1].reshape(-1, 10)
    assert np.array_equal(nl, np.repeat(nl[:, :1], 10, axis=1))
    with pytest.raises(ParameterError) as err:
        run_scenario(resolve(ScenarioIn(duration_s=1.0, pitch={**spec, "control_rate_hz": 300.0})))
    assert err.value.field == "pitch.control_rate_hz"
