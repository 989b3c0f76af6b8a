"""Closed-loop responses: exactness, the paper's Model 1 / Model 2 behaviour, steady state."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.metrics import axis_metrics
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.run import run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.simulate import simulate_axis, time_grid


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_zoh_response_matches_an_adaptive_ode_solver(plant: Plant, axis: str) -> None:
    """The exact discretization agrees with RK45 at tight tolerance, off-grid breakpoints too."""
    design = design_axis(plant, axis, MODEL2_Q, MODEL2_R)
    command = VelocityCommand.from_breakpoints([[0.2345, 1.0], [1.1111, -0.5]])
    t = time_grid(2.0, 0.01)
    resp = simulate_axis(plant, axis, design, command, t)
    A, B = linear_model(plant, axis)
    K = design.K

    def rhs(tt: float, x: np.ndarray) -> np.ndarray:
        r = command.sample(np.array([tt]))[0]
        return A @ x + B @ (K @ (np.array([r, 0, 0]) - x))

    x = np.zeros(3)
    ref = [x]
    edges = sorted({0.0, 2.0, *command.times_s})
    for a, b in zip(edges[:-1], edges[1:], strict=True):  # integrate each constant piece
        ts = t[(t > a) & (t <= b)]
        sol = solve_ivp(rhs, (a, b), x, t_eval=ts, rtol=1e-11, atol=1e-13, method="DOP853",
                        first_step=1e-6)
        ref.extend(sol.y.T)
        x = solve_ivp(rhs, (a, b), x, rtol=1e-11, atol=1e-13, method="DOP853").y[:, -1]
    ref = np.array(ref)
    np.testing.assert_allclose(resp.v_mps, ref[:, 0], atol=1e-7)
    np.testing.assert_allclose(resp.phi_rad, ref[:, 1], atol=1e-7)


def test_model1_reverse_action_fixed_zmp_and_paper_peak(plant: Plant) -> None:
    """Fig. 5 left: v first goes backwards, |ZMP| stays ~0, peak |a| = 0.7 g (+-5 %)."""
    run = run_scenario(resolve(ScenarioIn(preset="paper-fig5-left")))
    m = run.pitch.metrics
    assert m.undershoot_mps > 0.1
    assert m.undershoot_duration_s > 0.05
    assert run.pitch.response.v_mps[run.t_s < 1.0].max() == 0.0
    assert m.zmp_peak_norm < 1e-3
    assert m.peak_accel_g == pytest.approx(0.7, rel=0.05)
    assert not m.tipover


def test_model1_peak_is_the_reverse_jolt_at_the_step(plant: Plant) -> None:
    """At the step x = 0, so dv/dt jumps to (B K)_11 v_des: an analytic check of the peak."""
    A, B = linear_model(plant, "pitch")
    K = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R).K
    jolt_g = (B @ K)[0, 0] * 3.5 / plant.g_mps2
    run = run_scenario(resolve(ScenarioIn(preset="paper-fig5-left")))
    assert jolt_g < 0  # backwards
    assert run.pitch.metrics.peak_accel_g == pytest.approx(abs(jolt_g), rel=1e-9)


def test_model2_no_undershoot_zmp_moves_but_stays_inside() -> None:
    """Fig. 5 right: relaxed ZMP tracks without reverse action; the ZMP moves within +-1."""
    run = run_scenario(resolve(ScenarioIn(preset="paper-fig5-right")))
    m = run.roll.metrics
    assert m.undershoot_mps < 1e-9
    assert 0.05 < m.zmp_peak_norm < 1.0
    assert not m.tipover
    # and the pendulum leans the other way from Model 1's (Section III.B)
    m1 = run_scenario(resolve(ScenarioIn(preset="paper-fig5-left",
                                         pitch={"v_des": [[1.0, 1.0]]})))
    phi1 = m1.pitch.response.phi_rad
    phi2_as_pitch = -run.roll.response.phi_rad  # roll convention: phi_x = -phi_y'
    assert phi1[np.argmax(np.abs(phi1))] * phi2_as_pitch[np.argmax(np.abs(phi2_as_pitch))] < 0


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("weights", [(MODEL1_Q, MODEL1_R), (MODEL2_Q, MODEL2_R)])
def test_velocity_has_no_steady_state_error(plant: Plant, axis: str,
                                            weights: tuple) -> None:
    """DC gain from v_des to v is exactly 1, and a long run ends on the command."""
    A, B = linear_model(plant, axis)
    K = design_axis(plant, axis, *weights).K
    Acl, b = A - B @ K, B @ K[:, 0]
    assert -np.linalg.solve(Acl, b)[0] == pytest.approx(1.0, abs=1e-12)
    design = design_axis(plant, axis, *weights)
    cmd = VelocityCommand.from_breakpoints([[0.5, 2.0]])
    resp = simulate_axis(plant, axis, design, cmd, time_grid(30.0, 0.01))
    assert resp.v_mps[-1] == pytest.approx(2.0, abs=1e-6)


def test_same_scenario_is_bit_for_bit_deterministic() -> None:
    a = run_scenario(resolve(ScenarioIn(preset="paper-fig6")))
    b = run_scenario(resolve(ScenarioIn(preset="paper-fig6")))
    for name, values in a.series().items():
        assert np.array_equal(values, b.series()[name]), name


def test_duration_must_be_whole_steps() -> None:
    with pytest.raises(ParameterError, match="duration_s"):
        time_grid(1.0005, 0.001 * 1.7)


def test_series_are_read_only() -> None:
    run = run_scenario(resolve(ScenarioIn(duration_s=1.0)))
    with pytest.raises(ValueError):
        run.pitch.response.v_mps[0] = 1.0


def test_fig6_stop_brings_both_axes_back_to_rest(plant: Plant) -> None:
    run = run_scenario(resolve(ScenarioIn(preset="paper-fig6")))
    for axis in ("pitch", "roll"):
        r = run.axis(axis)
        assert len(r.metrics.steps) == 2
        stop = r.metrics.steps[1]
        assert stop.to_mps == 0.0
        assert stop.settling_time_s is not None  # back inside 2 % of the step by the end
        assert abs(r.response.v_mps[-1]) <= 0.02 * abs(stop.from_mps)
    m = axis_metrics(run.pitch.response, VelocityCommand.from_breakpoints([[1, 3.6], [4, 0]]),
                     plant.g_mps2, plant.half_span_pitch_m)
    assert m == run.pitch.metrics
