"""Arm kinematics and dynamics against finite differences, pinocchio and conservation laws."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import solve_ivp

from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.trajectory import level_tool_ik
from kdmr_core.urdf import robot_urdf

MODEL = ArmModel.from_params()
ANGLES = arrays(float, 5, elements=st.floats(-2.5, 2.5))
RATES = arrays(float, 5, elements=st.floats(-3.0, 3.0))


def test_nominal_posture_is_the_documented_one() -> None:
    """Tool level, T 0.48 m above S, CoM of links 2..5 + payload above S (docs/model.md)."""
    q = np.asarray(MODEL.theta_nominal_rad)
    np.testing.assert_allclose(np.degrees(q[1:3]), [10.0, -62.0], atol=0.05)
    assert q[1] + q[2] + q[3] == pytest.approx(0.0, abs=1e-12)
    x = MODEL.forward_kinematics(q)
    assert x[2] == pytest.approx(0.48, abs=1e-12)
    assert x[1] == pytest.approx(0.0, abs=1e-12)
    assert MODEL.com(q)[0] == pytest.approx(0.0, abs=1e-9)
    assert MODEL.com(q)[2] == pytest.approx(MODEL.params.pendulum_length_m, rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(q=ANGLES)
def test_jacobian_matches_finite_differences(q: np.ndarray) -> None:
    h = 1e-6
    fd = np.array([(MODEL.forward_kinematics(q + h * e) - MODEL.forward_kinematics(q - h * e))
                   / (2 * h) for e in np.eye(5)]).T
    np.testing.assert_allclose(MODEL.jacobian(q), fd, atol=1e-8)
    np.testing.assert_allclose(MODEL.jacobian_cct(q), fd[:, :3], atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(q=ANGLES, qd=RATES)
def test_jacobian_rate_matches_finite_differences(q: np.ndarray, qd: np.ndarray) -> None:
    """dJ/dt = (J(q + h qd) - J(q - h qd)) / 2h."""
    h = 1e-6
    fd = (MODEL.jacobian(q + h * qd) - MODEL.jacobian(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(MODEL.jacobian_dot(q, qd), fd, atol=1e-7)


@settings(max_examples=30, deadline=None)
@given(dx=arrays(float, 3, elements=st.floats(-0.08, 0.08)))
def test_level_tool_ik_round_trips(dx: np.ndarray) -> None:
    """Every reachable point (wrist within l2 + l3 of S) comes back exactly."""
    x = MODEL.forward_kinematics(np.asarray(MODEL.theta_nominal_rad)) + dx
    assume(np.linalg.norm(x - np.array([0.3, 0.0, 0.0])) < 0.6 - 1e-6)
    q = level_tool_ik(MODEL, x)[0]
    np.testing.assert_allclose(MODEL.forward_kinematics(q), x, atol=1e-12)
    assert q[1] + q[2] + q[3] == pytest.approx(0.0, abs=1e-12)  # tool level
    assert q[2] < 0  # elbow forward


def test_level_tool_ik_stretches_toward_an_unreachable_point() -> None:
    x = np.array([0.3, 0.0, 0.75])  # wrist 0.75 m above S, links 2 + 3 are 0.6 m
    q = level_tool_ik(MODEL, x)[0]
    wrist = MODEL.frames(q)[1][3]
    assert q[2] == pytest.approx(0.0, abs=1e-7)  # straight
    np.testing.assert_allclose(wrist, [0.0, 0.0, 0.6], atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(q=ANGLES)
def test_mass_matrix_is_symmetric_positive_definite(q: np.ndarray) -> None:
    M = MODEL.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0


@settings(max_examples=30, deadline=None)
@given(q=ANGLES, qdd=RATES)
def test_newton_euler_equals_the_jacobian_mass_matrix(q: np.ndarray, qdd: np.ndarray) -> None:
    """Two formulations: RNEA(q, 0, qdd, g = 0) = M(q) qdd, M from body Jacobians."""
    tau = MODEL.inverse_dynamics(q, np.zeros(5), qdd, np.zeros(3))
    np.testing.assert_allclose(tau, MODEL.mass_matrix(q) @ qdd, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(q=ANGLES)
def test_gravity_is_the_gradient_of_the_potential(q: np.ndarray) -> None:
    h = 1e-6
    grad = np.array([(MODEL.potential_energy(q + h * e) - MODEL.potential_energy(q - h * e))
                     / (2 * h) for e in np.eye(5)])
    np.testing.assert_allclose(MODEL.gravity(q), grad, atol=1e-7)


@pytest.mark.parametrize("anisotropic", [False, True])
def test_dynamics_match_pinocchio_on_the_generated_urdf(anisotropic: bool) -> None:
    """M (crba), V and G (rnea), with and without base acceleration, on random states."""
    rng = np.random.default_rng(7)
    diag = rng.uniform(0.01, 0.2, (5, 3)) if anisotropic else None
    model = ArmModel.from_params(inertia_diagonals_kgm2=diag)
    pm = pin.buildModelFromXML(robot_urdf(model))
    data = pm.createData()
    assert pm.nq == 5
    for _ in range(20):
        q, v = rng.uniform(-2.5, 2.5, 5), rng.uniform(-3, 3, 5)
        a_base = np.array([*rng.uniform(-8, 8, 2), 0.0])
        M = pin.crba(pm, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(model.mass_matrix(q), M, atol=1e-12)
        pm.gravity.linear = np.array([0.0, 0.0, -9.81]) - a_base  # pseudo-force of the base
        G = pin.rnea(pm, data, q, np.zeros(5), np.zeros(5)).copy()
        np.testing.assert_allclose(model.gravity(q, 9.81, a_base), G, atol=1e-11)
        pm.gravity.linear = np.zeros(3)
        V = pin.rnea(pm, data, q, v, np.zeros(5)).copy()
        np.testing.assert_allclose(model.coriolis(q, v), V, atol=1e-11)


def test_passive_arm_conserves_energy() -> None:
    """No control, no damping: (M + Jm) qdd + V + G = 0 keeps T + U constant as it falls."""
    D_m = MODEL.drive_matrix()

    def rhs(_: float, s: np.ndarray) -> np.ndarray:
        q, v = s[:5], s[5:]
        h = MODEL.coriolis(q, v) + MODEL.gravity(q)
        return np.concatenate([v, np.linalg.solve(MODEL.mass_matrix(q) + D_m, -h)])

    def energy(s: np.ndarray) -> float:
        q, v = s[:5], s[5:]
        return float(0.5 * v @ (MODEL.mass_matrix(q) + D_m) @ v + MODEL.potential_energy(q))

    s0 = np.concatenate([MODEL.theta_nominal_rad + np.array([0.3, 0.2, -0.1, 0.4, 0.5]),
                         [0.5, -0.3, 0.8, 0.2, 1.0]])
    sol = solve_ivp(rhs, (0, 2.0), s0, method="DOP853", rtol=1e-11, atol=1e-12,
                    dense_output=True)
    e = [energy(sol.sol(t)) for t in np.linspace(0, 2.0, 41)]
    kinetic0 = energy(s0) - MODEL.potential_energy(s0[:5])
    assert np.ptp(e) < 1e-7 * kinetic0
    assert np.ptp(sol.y[1]) > 0.3  # it really moved: the Coriolis terms were exercised
