"""CCT error dynamics (eq. (15)-(16)), mismatch, motor voltages (eq. (17)) and the ZMP."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from kdmr_core.arm.cct import control
from kdmr_core.arm.kernel_loop import simulate_compiled
from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.arm.trajectory import ArmInputs
from kdmr_core.arm.zmp import zmp_m

MODEL = ArmModel.from_params()
Q_NOM = np.asarray(MODEL.theta_nominal_rad)
X_NOM = MODEL.forward_kinematics(Q_NOM)


def step_response(params: ArmScenario, offset_m: np.ndarray, duration_s: float) -> np.ndarray:
    """E(t) = X_d - X for a constant X_d = X_nominal + offset, arm starting at rest."""
    n = round(duration_s / params.control_dt_s)
    xd = np.tile(X_NOM + offset_m, (n + 1, 1))
    zero = np.zeros((n + 1, 3))
    run = simulate_compiled(MODEL, params, 9.81, 93.0,
                            ArmInputs(params.control_dt_s, zero, xd, zero, zero, Q_NOM))
    assert run.status == 0
    return xd - run.x_m.T


def second_order(kp: float, kv: float, e0: float, t: np.ndarray) -> np.ndarray:
    """E'' + Kv E' + Kp E = 0, E(0) = e0, E'(0) = 0, from the poles of eq. (16)."""
    s1, s2 = np.roots([1.0, kv, kp]).astype(complex)
    if abs(s1 - s2) < 1e-9:
        return (e0 * (1 - s1 * t) * np.exp(s1 * t)).real
    return (e0 * (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)).real


def test_matched_model_error_follows_eq15_with_the_papers_gains() -> None:
    """Each axis is its own second-order system with the poles of eq. (16) (10 kHz loop)."""
    params = ArmScenario(control_rate_hz=1e4)
    offset = np.array([0.01, -0.008, 0.006])
    e = step_response(params, offset, 1.5)
    t = np.arange(len(e)) * params.control_dt_s
    for i in range(3):
        expected = second_order(params.kp[i], params.kv[i], offset[i], t)
        assert np.abs(e[:, i] - expected).max() < 5e-3 * abs(offset[i]), i


def test_mismatched_model_breaks_eq15() -> None:
    """With G^ = 0.8 G (eq. (14) violated) the error leaves the eq. (15) response by far more."""
    offset = np.array([0.01, 0.0, 0.0])
    base = ArmScenario(control_rate_hz=1e4)
    t = np.arange(round(1.5 / 1e-4) + 1) * 1e-4
    expected = second_order(base.kp[0], base.kv[0], offset[0], t)
    matched = np.abs(step_response(base, offset, 1.5)[:, 0] - expected).max()
    bad = base.model_copy(update={"mismatch_g": 0.8})
    broken = np.abs(step_response(bad, offset, 1.5)[:, 0] - expected).max()
    assert broken > 20 * matched
    assert broken > 1e-4  # a visible steady offset, not rounding


def test_voltages_by_hand_at_rest() -> None:
    """At rest on target, the CCT torque is the gravity load and V = Rm / (n K_T) tau.

    Tool level: links 4, 5 (8.5 kg each, CoM at 0.075 and 0.225 m) and the 6 kg payload
    (0.3 m) hang off joint 4; joint 1 sees its load straight above the roll axis.
    """
    p = ArmScenario()
    z = np.zeros(3)
    out = control(MODEL, p, 9.81, Q_NOM, np.zeros(5), z, X_NOM, z, z)
    tau4 = -9.81 * (8.5 * 0.075 + 8.5 * 0.225 + 6.0 * 0.3)  # holds the tool up
    assert out.tau_motor_nm[3] == pytest.approx(tau4, rel=1e-9)
    assert out.voltage_v[3] == pytest.approx(1.16 / (187.5 * 0.0603) * tau4, rel=1e-9)
    assert out.tau_motor_nm[0] == pytest.approx(0.0, abs=1e-9)
    assert out.tau_motor_nm[4] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(out.voltage_v,
                               1.16 / (np.array([296.3, 190, 120, 187.5, 181.3]) * 0.0603)
                               * out.tau_motor_nm, rtol=1e-12)


def test_voltage_includes_the_drive_terms_of_eq17() -> None:
    """Moving joint 1 at 0.5 rad/s adds Bm_1 theta_dot = 81.3 N m to its drive torque."""
    p = ArmScenario()
    z = np.zeros(3)
    qd = np.array([0.5, 0, 0, 0, -0.5])  # roll with the tool kept level: theta5 = -theta1
    v_x = MODEL.jacobian(Q_NOM) @ qd
    moving = control(MODEL, p, 9.81, Q_NOM, qd, z, X_NOM, v_x, z)
    still = control(MODEL, p, 9.81, Q_NOM, np.zeros(5), z, X_NOM, z, z)
    coriolis = MODEL.coriolis(Q_NOM, qd)
    jdqd = MODEL.jacobian_dot(Q_NOM, qd) @ qd
    assert np.abs(jdqd).max() > 0  # the CCT must cancel it, which costs inertial torque
    extra = moving.tau_motor_nm[0] - still.tau_motor_nm[0]
    inertial = (MODEL.mass_matrix(Q_NOM) + MODEL.drive_matrix())[0] @ moving.theta_ddot_cp
    assert extra == pytest.approx(162.6 * 0.5 + coriolis[0] + inertial, rel=1e-9)


def test_saturation_clips_at_the_supply() -> None:
    p = ArmScenario(supply_v=2.0, saturate=True)
    z = np.zeros(3)
    out = control(MODEL, p, 9.81, Q_NOM, np.zeros(5), z, X_NOM, z, z)
    assert np.abs(out.voltage_v).max() == pytest.approx(2.0)
    assert out.peak_demand_v > 4.0


@settings(max_examples=30, deadline=None)
@given(q=arrays(float, 5, elements=st.floats(-1.5, 1.5)))
def test_static_robot_zmp_is_its_com_projection(q: np.ndarray) -> None:
    m_c = 93.0
    m = MODEL.body_masses_kg[1:]
    c = MODEL.com(q)
    expected = m.sum() * c[:2] / (m.sum() + m_c)
    z = np.zeros(5)
    np.testing.assert_allclose(zmp_m(MODEL, 9.81, m_c, q, z, z, np.zeros(3)), expected,
                               atol=1e-14)


def test_rigid_arm_on_an_accelerating_base_shifts_the_zmp_back() -> None:
    """p_x = (sum m x g - sum m z a) / (M g) for a frozen arm on a base accelerating at a."""
    m_c, a = 93.0, 3.0
    m = MODEL.body_masses_kg[1:]
    c = MODEL.com(Q_NOM)
    z = np.zeros(5)
    p = zmp_m(MODEL, 9.81, m_c, Q_NOM, z, z, np.array([a, 0.0, 0.0]))
    total = m.sum() + m_c
    assert p[0] == pytest.approx(m.sum() * (c[0] * 9.81 - c[2] * a) / (total * 9.81), rel=1e-12)
    assert p[1] == pytest.approx(0.0, abs=1e-15)
