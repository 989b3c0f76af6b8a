"""The ZMP on the real floor (kdmr_core.floor): pivot-plane figures kept, moment balances met."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from kdmr_core.arm.kernel_loop import simulate_compiled
from kdmr_core.arm.run import arm_of
from kdmr_core.arm.trajectory import arm_inputs
from kdmr_core.arm.zmp import zmp_m
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.floor import (
    PIVOT_PLANE,
    FloorGeometry,
    cart_pendulum_zmp_m,
    nonlinear_vertical_force_n,
    whole_system_series,
    whole_system_zmp_m,
)
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model, nonlinear_derivative
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.run import arm_model, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.simulate import simulate_axis, time_grid

MODEL = arm_model()
FLOOR = FloorGeometry(0.28, 0.13)


@pytest.fixture(scope="module")
def fig5_run():  # noqa: ANN201
    """The default scenario (both panels of Fig. 5)."""
    return run_scenario(resolve(ScenarioIn()))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_pivot_plane_reproduces_every_linear_zmp_bit_for_bit(fig5_run, axis: str) -> None:  # noqa: ANN001
    """h_p = h_c = 0 gives eq. (3) exactly: the run's zmp_m and zmp_norm series unchanged."""
    r = fig5_run.axis(axis).response
    plant = fig5_run.scenario.plant
    p = cart_pendulum_zmp_m(axis, r.tau_nm, r.f_n, r.accel_mps2, plant.m_c_kg, plant.m_p_kg,
                            plant.g_mps2, PIVOT_PLANE)
    assert np.array_equal(p, r.zmp_m)
    assert np.array_equal(p / plant.half_span_m(axis), r.zmp_norm)
    assert np.abs(r.zmp_norm).max() > 0  # a real figure, not zeros


@settings(max_examples=40, deadline=None)
@given(q=arrays(float, 5, elements=st.floats(-1.2, 1.2)),
       qd=arrays(float, 5, elements=st.floats(-3, 3)),
       qdd=arrays(float, 5, elements=st.floats(-30, 30)),
       a=arrays(float, 2, elements=st.floats(-8, 8)))
def test_pivot_plane_whole_system_zmp_is_zmp_py_bit_for_bit(q, qd, qdd, a) -> None:  # noqa: ANN001
    """With PIVOT_PLANE the whole-system floor ZMP is kdmr_core.zmp.zmp_m, exactly."""
    a_base = np.array([a[0], a[1], 0.0])
    got = whole_system_zmp_m(MODEL, 9.81, 93.05, q, qd, qdd, a_base, PIVOT_PLANE)
    assert np.array_equal(got, zmp_m(MODEL, 9.81, 93.05, q, qd, qdd, a_base))


def test_pivot_plane_reproduces_the_arm_runs_zmp(fig5_run) -> None:  # noqa: ANN001
    """The arm loop's whole-system ZMP series is recomputed from its own trace.

    theta'' is recovered from the link-side torque, M theta'' + V + G = tau (eq. (4)), so the
    match is to rounding, not bit for bit.
    """
    sc = fig5_run.scenario
    plant = sc.plant
    inputs = arm_inputs(MODEL, arm_of().nominal, plant, fig5_run.pitch.response,
                        fig5_run.roll.response, sc.dt_s)
    trace = simulate_compiled(MODEL, sc.arm, plant.g_mps2, plant.m_c_kg,
                                      inputs, 1, 1)
    ks = np.arange(0, trace.theta_rad.shape[1], 97)
    q, qd, tau = trace.theta_rad.T[ks], trace.theta_dot_radps.T[ks], trace.tau_nm.T[ks]
    a = inputs.a_base_mps2[ks]
    qdd = np.array([np.linalg.solve(MODEL.mass_matrix(q[i]), tau[i] - MODEL.coriolis(q[i], qd[i])
                                    - MODEL.gravity(q[i], plant.g_mps2, a[i]))
                    for i in range(len(ks))])
    zmp, _ = whole_system_series(MODEL, plant.g_mps2, plant.m_c_kg, q, qd, qdd, a)
    np.testing.assert_allclose(zmp.T, trace.zmp_m[:, ks], rtol=0, atol=1e-12)


@pytest.mark.parametrize("q", [MODEL.theta_nominal_rad, np.array([0.3, -0.2, -1.0, 0.4, 0.1])])
@pytest.mark.parametrize("a", [(3.0, 0.0), (-2.0, 1.5)])
def test_frozen_arm_on_accelerating_base_matches_the_hand_formula(q, a) -> None:  # noqa: ANN001
    """p = (sum m x g - sum m z a) / (M g), z from the floor.

    Bodies: the cart m_c at (0, 0, h_c) (platform + link 1), links 2..5 and the payload at
    their CoMs, raised by h_p. A frozen arm has no angular momentum rate and no vertical
    acceleration, so nothing else enters.
    """
    m_c, g = 93.0, 9.81
    a_base = np.array([a[0], a[1], 0.0])
    R, o = MODEL.frames(q)
    masses = MODEL.body_masses_kg[1:]
    coms = np.array([o[i] + R[i] @ MODEL.body_coms_m[i] for i in range(1, 5)])
    z_floor = coms[:, 2] + FLOOR.pivot_height_m
    total = masses.sum() + m_c
    expected = [(masses @ coms[:, j] * g - (masses @ z_floor + m_c * FLOOR.cart_com_height_m)
                 * a_base[j]) / (total * g) for j in (0, 1)]
    z = np.zeros(5)
    got = whole_system_zmp_m(MODEL, g, m_c, q, z, z, a_base, FLOOR)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("axis,Q,R", [("pitch", MODEL1_Q, MODEL1_R), ("roll", MODEL2_Q, MODEL2_R)])
def test_linear_floor_zmp_is_the_moment_balance_of_cart_and_bob(plant: Plant, axis: str,
                                                                 Q: list, R: list) -> None:
    """Linear model: the floor ZMP from f, tau, a equals the bodies' moment balance.

    Cart at (0, h_c) accelerating at a; bob at x = l phi (roll: y = -l phi) and height h_p + l
    with horizontal acceleration a + l phi'' (roll: a - l phi''), the bodies' positions and
    accelerations only (no f or tau):
    p = [m_p (x_b g - (h_p + l) x_b'') - m_c h_c a] / (M g).
    """
    design = design_axis(plant, axis, Q, R)
    r = simulate_axis(plant, axis, design, VelocityCommand.from_breakpoints([[0.5, 2.0]]),
                      time_grid(3.0, 1e-3))
    A, B = linear_model(plant, axis)
    x = np.stack([r.v_mps, r.phi_rad, r.phi_dot_radps], 1)
    phi_ddot = x @ A[2] + r.f_n * B[2, 0] + r.tau_nm * B[2, 1]
    lateral = 1.0 if axis == "pitch" else -1.0
    bob_x = lateral * plant.l_m * r.phi_rad
    bob_acc = r.accel_mps2 + lateral * plant.l_m * phi_ddot
    g, h_p, h_c = plant.g_mps2, FLOOR.pivot_height_m, FLOOR.cart_com_height_m
    expected = (plant.m_p_kg * (bob_x * g - (h_p + plant.l_m) * bob_acc)
                - plant.m_c_kg * h_c * r.accel_mps2) / (plant.total_mass_kg * g)
    got = cart_pendulum_zmp_m(axis, r.tau_nm, r.f_n, r.accel_mps2, plant.m_c_kg, plant.m_p_kg,
                              g, FLOOR)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert np.abs(got - r.zmp_m).max() > 0.02  # the floor moves it by centimetres


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_nonlinear_floor_zmp_is_the_moment_balance_at_large_angles(plant: Plant,
                                                                   axis: str) -> None:
    """Nonlinear model at random states up to 60 deg: N and p from the bodies' motion.

    Bob at (x_b, z_b) = (s l sin phi, h_p + l cos phi) relative to the pivot's projection
    (s = +1 pitch, -1 roll), accelerations by differentiating twice with the nonlinear
    derivative's v', phi''; p = sum m (x (g + z'') - z x'') / sum m (g + z'').
    """
    rng = np.random.default_rng(7)
    s = 1.0 if axis == "pitch" else -1.0
    g, h_p, h_c = plant.g_mps2, FLOOR.pivot_height_m, FLOOR.cart_com_height_m
    mc, mp, ln = plant.m_c_kg, plant.m_p_kg, plant.l_m
    for _ in range(50):
        x = np.array([rng.uniform(-3, 3), rng.uniform(-1.05, 1.05), rng.uniform(-4, 4)])
        u = np.array([rng.uniform(-800, 800), rng.uniform(-200, 200)])
        a, _, phi_dd = nonlinear_derivative(plant, axis, x, u)
        phi, w = x[1], x[2]
        xb = s * ln * np.sin(phi)
        zb = h_p + ln * np.cos(phi)
        xb_dd = a + s * ln * (np.cos(phi) * phi_dd - np.sin(phi) * w**2)
        zb_dd = -ln * (np.sin(phi) * phi_dd + np.cos(phi) * w**2)
        vertical = mc * g + mp * (g + zb_dd)
        expected = (mp * (xb * (g + zb_dd) - zb * xb_dd) - mc * h_c * a) / vertical
        n = nonlinear_vertical_force_n(phi, w, phi_dd, mc, mp, ln, g)
        assert float(n) == pytest.approx(vertical, rel=1e-12)
        got = cart_pendulum_zmp_m(axis, u[1], u[0], a, mc, mp, g, FLOOR, n)
        assert float(got) == pytest.approx(expected, rel=1e-9, abs=1e-12)
        pivot = cart_pendulum_zmp_m(axis, u[1], u[0], a, mc, mp, g, PIVOT_PLANE, n)
        expected_pivot = mp * (xb * (g + zb_dd) - (zb - h_p) * xb_dd) / vertical
        assert float(pivot) == pytest.approx(expected_pivot, rel=1e-9, abs=1e-12)


def test_model1_floor_zmp_at_the_step_is_set_by_the_cart_height(plant: Plant) -> None:
    """Fig. 5 left at the step: the bob does not accelerate yet (x = 0, tau ~ 0), so the floor
    moves the ZMP by -h_c f / (M g) with f = K_11 v_des: the reverse jolt tips it forward.
    """
    design = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R)
    r = simulate_axis(plant, "pitch", design, VelocityCommand.from_breakpoints([[1.0, 3.5]]),
                      time_grid(2.0, 1e-3))
    k = 1000  # t = 1 s, right after the step
    f_step = design.K[0, 0] * 3.5
    tau_step = design.K[1, 0] * 3.5
    expected = (-tau_step - FLOOR.cart_com_height_m * (f_step - tau_step / plant.l_m)
                - FLOOR.pivot_height_m * tau_step / plant.l_m) / (plant.total_mass_kg
                                                                  * plant.g_mps2)
    got = cart_pendulum_zmp_m("pitch", r.tau_nm, r.f_n, r.accel_mps2, plant.m_c_kg,
                              plant.m_p_kg, plant.g_mps2, FLOOR)
    assert got[k] == pytest.approx(expected, rel=1e-9)
    assert expected > 0.3 * plant.half_span_pitch_m  # forward, a third of the way to the edge


@pytest.mark.parametrize("field,kwargs", [
    ("pivot_height_m", {"pivot_height_m": -0.1}),
    ("pivot_height_m", {"pivot_height_m": float("nan")}),
    ("cart_com_height_m", {"cart_com_height_m": float("inf")}),
])
def test_bad_heights_are_named(field: str, kwargs: dict) -> None:
    with pytest.raises(ParameterError, match=field):
        FloorGeometry(**kwargs)
