"""The compiled arm kernels against the numpy reference, function by function.

Each kernel is called from Python with its reference's inputs: frames, the mass matrix, RNEA,
the whole-system ZMP and the controller, then the loop's blow-up and singular paths; and the
controller array the kernels index is the arm settings' named fields.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from kdmr_core.arm import kernel_control, kernel_math
from kdmr_core.arm.cct import control, volts_per_nm
from kdmr_core.arm.kernel_control import CONTROLLER_FIELDS, controller_array
from kdmr_core.arm.kernel_loop import model_arrays, simulate_compiled
from kdmr_core.arm.loop import STATUS_BLOWUP, STATUS_SINGULAR, simulate_reference
from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.arm.trajectory import ArmInputs
from kdmr_core.arm.zmp import zmp_m

MODEL = ArmModel.from_params(inertia_diagonals_kgm2=np.array(
    [[0.02, 0.03, 0.04], [0.05, 0.02, 0.03], [0.024, 0.03, 0.01], [0.06, 0.02, 0.05],
     [0.06, 0.07, 0.02]]))  # anisotropic, so the rotated inertias are really exercised
ARRAYS = model_arrays(MODEL)
AXES, OFF, MASS, COM, INERT, TOOL, JM, BM, GEAR = ARRAYS
G = 9.81
Q_NOM = np.asarray(MODEL.theta_nominal_rad)

angles = arrays(float, 5, elements=st.floats(-1.2, 1.2))
rates = arrays(float, 5, elements=st.floats(-3.0, 3.0))
accel3 = arrays(float, 3, elements=st.floats(-5.0, 5.0))


def kernel_frames(theta: np.ndarray) -> tuple[np.ndarray, ...]:
    R, Iw = np.empty((5, 3, 3)), np.empty((5, 3, 3))
    o, z, u, c = np.empty((5, 3)), np.empty((5, 3)), np.empty((5, 3)), np.empty((5, 3))
    kernel_math.frames(AXES, OFF, COM, INERT, theta, R, o, z, u, c, Iw)
    return R, o, z, u, c, Iw


def work() -> tuple[np.ndarray, ...]:
    return tuple(np.empty((5, 3)) for _ in range(4))


def reference_wrench(theta: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                     a0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sum m c'' and the moment about B's origin of every body's m c'' and I w' + w x I w."""
    b = MODEL.body_motion(theta, qd, qdd, a0)
    F, N = np.zeros(3), np.zeros(3)
    for i in range(5):
        I_world = b["R"][i] @ MODEL.body_inertias_kgm2[i] @ b["R"][i].T
        f = MODEL.body_masses_kg[i] * b["c_ddot"][i]
        F += f
        N += (I_world @ b["w_dot"][i] + np.cross(b["w"][i], I_world @ b["w"][i])
              + np.cross(b["c"][i], f))
    return F, N


@settings(max_examples=25, deadline=None)
@given(theta=angles)
def test_frames_and_world_inertias(theta: np.ndarray) -> None:
    R, o, z, u, c, Iw = kernel_frames(theta)
    R_ref, o_ref = MODEL.frames(theta)
    z_ref = MODEL.joint_axes(R_ref)
    np.testing.assert_allclose(R, R_ref, atol=1e-12)
    np.testing.assert_allclose(o, o_ref, atol=1e-12)
    np.testing.assert_allclose(z, z_ref, atol=1e-12)
    np.testing.assert_allclose(u, np.cross(z_ref, o_ref), atol=1e-12)
    for i in range(5):
        np.testing.assert_allclose(c[i], o_ref[i] + R_ref[i] @ MODEL.body_coms_m[i],
                                   atol=1e-12)
        np.testing.assert_allclose(Iw[i], R_ref[i] @ MODEL.body_inertias_kgm2[i] @ R_ref[i].T,
                                   atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(theta=angles)
def test_mass_matrix_by_composite_bodies_is_the_jacobian_one(theta: np.ndarray) -> None:
    """M to 1e-12 of its largest entry, and S's rows the base wrench of a unit qdd_i."""
    R, o, z, u, c, Iw = kernel_frames(theta)
    M, S = np.empty((5, 5)), np.empty((5, 6))
    kernel_math.mass_matrix(MASS, o, z, u, c, Iw, M, S)
    M_ref = MODEL.mass_matrix(theta)
    np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-12 * np.abs(M_ref).max())
    for i in range(5):
        F, N = reference_wrench(theta, np.zeros(5), np.eye(5)[i], np.zeros(3))
        np.testing.assert_allclose(S[i], np.concatenate([F, N]), atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(theta=angles, a_base=accel3)
def test_gravity_is_the_joints_momenta_against_the_field(theta: np.ndarray,
                                                         a_base: np.ndarray) -> None:
    """G_i = S[i, :3] . a0, the loop's G when the controller's V and G scales differ."""
    R, o, z, u, c, Iw = kernel_frames(theta)
    M, S = np.empty((5, 5)), np.empty((5, 6))
    kernel_math.mass_matrix(MASS, o, z, u, c, Iw, M, S)
    a0 = a_base + np.array([0.0, 0.0, G])
    np.testing.assert_allclose(S[:, :3] @ a0, MODEL.gravity(theta, G, a_base), atol=1e-11)


@settings(max_examples=25, deadline=None)
@given(theta=angles, qd=rates, qdd=rates, a_base=accel3)
def test_rnea_is_the_references_inverse_dynamics(theta: np.ndarray, qd: np.ndarray,
                                                 qdd: np.ndarray, a_base: np.ndarray) -> None:
    """Joint torques and the base wrench (the ZMP's sums) of the numpy reference."""
    R, o, z, u, c, Iw = kernel_frames(theta)
    tau = np.empty(5)
    a0 = a_base + np.array([0.0, 0.0, G])
    F, N = kernel_math.rnea(MASS, o, z, u, c, Iw, qd, qdd, a0, tau, *work())
    np.testing.assert_allclose(tau, MODEL.inverse_dynamics(theta, qd, qdd, a0), atol=1e-10)
    F_ref, N_ref = reference_wrench(theta, qd, qdd, a0)
    np.testing.assert_allclose(F, F_ref, atol=1e-10)
    np.testing.assert_allclose(N, N_ref, atol=1e-10)


@settings(max_examples=25, deadline=None)
@given(A=arrays(float, (5, 5), elements=st.floats(-1, 1)),
       b=arrays(float, 5, elements=st.floats(-5, 5)), d=arrays(float, 5, elements=st.floats(0, 2)))
def test_ldlt_solve(A: np.ndarray, b: np.ndarray, d: np.ndarray) -> None:
    spd = A @ A.T + 0.5 * np.eye(5)
    x, L = np.empty(5), np.zeros((6, 5))
    kernel_math.solve_spd(spd, d, b, x, L)
    np.testing.assert_allclose(x, np.linalg.solve(spd + np.diag(d), b), rtol=1e-9, atol=1e-10)


@settings(max_examples=25, deadline=None)
@given(theta=angles, qd=rates, qdd=rates, a_base=accel3)
def test_whole_system_zmp(theta: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                          a_base: np.ndarray) -> None:
    """The loop's ZMP: the bias pass's wrench plus S qdd, link 1's mass off, = zmp_m."""
    R, o, z, u, c, Iw = kernel_frames(theta)
    w, wd, ao, cdd = work()
    M, S, tau = np.empty((5, 5)), np.empty((5, 6)), np.empty(5)
    kernel_math.mass_matrix(MASS, o, z, u, c, Iw, M, S)
    F, N = kernel_math.rnea(MASS, o, z, u, c, Iw, qd, np.zeros(5), a_base + [0.0, 0.0, G], tau,
                            w, wd, ao, cdd)
    force, moment = kernel_control.arm_wrench(MASS, o, z, c, cdd, S, F, N, qdd)
    out, out_floor = np.empty((2, 1)), np.empty((2, 1))
    kernel_control.zmp_floor(force, moment, G, 93.05, a_base[0], a_base[1], 0.0, 0.0, out,
                             out_floor, 0)
    ref = zmp_m(MODEL, G, 93.05, theta, qd, qdd, a_base)
    np.testing.assert_allclose(out[:, 0], ref, atol=1e-12)
    np.testing.assert_allclose(out_floor[:, 0], ref, atol=1e-12)


def distinct_settings(seed: int) -> ArmScenario:
    """Arm settings with a different, valid value in every field the controller reads."""
    rng = np.random.default_rng(seed)
    return ArmScenario(
        kp_x=rng.uniform(50, 400), kp_y=rng.uniform(10, 100), kp_z=rng.uniform(10, 100),
        kv_x=rng.uniform(5, 40), kv_y=rng.uniform(2, 20), kv_z=rng.uniform(2, 20),
        kp_wrist_pitch=rng.uniform(100, 800), kp_wrist_roll=rng.uniform(100, 800),
        kv_wrist_pitch=rng.uniform(10, 80), kv_wrist_roll=rng.uniform(10, 80),
        mismatch_m=rng.uniform(0.7, 1.3), mismatch_v=rng.uniform(0.7, 1.3),
        mismatch_g=rng.uniform(0.7, 1.3), mismatch_drive=rng.uniform(0.7, 1.3),
        motor_resistance_ohm=rng.uniform(0.5, 2), motor_torque_constant_nmpa=rng.uniform(
            0.03, 0.1), supply_v=rng.uniform(5, 60), saturate=bool(seed % 2))


def test_the_controller_array_is_the_settings_named_fields() -> None:
    """Every index the kernels read holds the field of that name."""
    arm = distinct_settings(3)
    packed = controller_array(arm)
    for i, name in enumerate(CONTROLLER_FIELDS):
        assert packed[i] == float(getattr(arm, name)), name
    reads = {"KP_X": "kp_x", "KV_X": "kv_x", "KP_WRIST_PITCH": "kp_wrist_pitch",
             "KP_WRIST_ROLL": "kp_wrist_roll", "KV_WRIST_PITCH": "kv_wrist_pitch",
             "KV_WRIST_ROLL": "kv_wrist_roll", "MISMATCH_M": "mismatch_m",
             "MISMATCH_V": "mismatch_v", "MISMATCH_G": "mismatch_g",
             "MISMATCH_DRIVE": "mismatch_drive", "RESISTANCE": "motor_resistance_ohm",
             "TORQUE_CONSTANT": "motor_torque_constant_nmpa", "SUPPLY_V": "supply_v",
             "SATURATE": "saturate"}
    for constant, field in reads.items():
        assert CONTROLLER_FIELDS[getattr(kernel_control, constant)] == field, constant
    for axis in range(3):  # the x, y, z gains are read as KP_X + r, KV_X + r
        assert CONTROLLER_FIELDS[kernel_control.KP_X + axis] == f"kp_{'xyz'[axis]}"
        assert CONTROLLER_FIELDS[kernel_control.KV_X + axis] == f"kv_{'xyz'[axis]}"
    assert set(CONTROLLER_FIELDS) <= set(ArmScenario.model_fields)


@pytest.mark.parametrize("seed", range(6))
def test_controller_equals_the_reference(seed: int) -> None:
    """The kernel's CCT + wrist PD with the reference's M, bias and J' theta' as its inputs."""
    rng = np.random.default_rng(100 + seed)
    arm = distinct_settings(seed)
    theta = Q_NOM + rng.uniform(-0.2, 0.2, 5)
    qd = rng.uniform(-1, 1, 5)
    a_base = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), 0.0])
    x_nom = MODEL.forward_kinematics(Q_NOM)
    xd, xd_dot, xd_ddot = x_nom + rng.uniform(-0.02, 0.02, 3), rng.normal(size=3), \
        rng.normal(size=3)
    ref = control(MODEL, arm, G, theta, qd, a_base, xd, xd_dot, xd_ddot)
    s_m, s_v, s_g, s_d = arm.mismatch
    R, o = MODEL.frames(theta)
    z = MODEL.joint_axes(R)
    gravity = MODEL.gravity(theta, G, a_base)
    bias = s_v * MODEL.coriolis(theta, qd) + s_g * gravity
    jdqd = MODEL.jacobian_dot(theta, qd) @ qd
    qdd, tau, volt = np.empty(5), np.empty(5), np.empty(5)
    det, peak = kernel_control.cct_control(
        tuple(MODEL.forward_kinematics(theta)), JM, BM, volts_per_nm(MODEL, arm),
        controller_array(arm), theta, qd, MODEL.mass_matrix(theta), bias, jdqd, o, z, xd, xd_dot,
        xd_ddot, qdd, tau, volt)
    assert not ref.singular and abs(det) > 1e-9
    np.testing.assert_allclose(qdd, ref.theta_ddot_cp, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tau, ref.tau_motor_nm, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(volt, ref.voltage_v, rtol=1e-9, atol=1e-9)
    assert peak == pytest.approx(ref.peak_demand_v, rel=1e-9)


def test_singular_jacobian_is_reported_by_both() -> None:
    """The elbow straight (theta3 = 0) with the tool level: J_c of eq. (11) loses rank."""
    theta = np.array([0.0, 0.3, 0.0, -0.3, 0.0])
    zero = np.zeros(3)
    x = MODEL.forward_kinematics(theta)
    assert control(MODEL, ArmScenario(), G, theta, np.zeros(5), zero, x, zero, zero).singular
    inputs = ArmInputs(1e-3, np.zeros((3, 3)), np.tile(x, (3, 1)), np.zeros((3, 3)),
                       np.zeros((3, 3)), theta)
    for sim in (simulate_reference, simulate_compiled):
        trace = sim(MODEL, ArmScenario(), G, 93.05, inputs)
        assert (trace.status, trace.fail_step, trace.valid) == (STATUS_SINGULAR, 0, 0), sim


def test_blow_up_is_reported_at_the_same_step_by_both() -> None:
    """Kp = 10^5 held over 10 ms: omega dt = 3.2 > 2, semi-implicit Euler diverges."""
    arm = ArmScenario(kp_x=1e5, kv_x=0.0, control_rate_hz=100.0)
    n = 200
    x = MODEL.forward_kinematics(Q_NOM) + np.array([0.01, 0.0, 0.0])
    inputs = ArmInputs(0.01, np.zeros((n, 3)), np.tile(x, (n, 1)), np.zeros((n, 3)),
                       np.zeros((n, 3)), Q_NOM)
    ref = simulate_reference(MODEL, arm, G, 93.05, inputs)
    fast = simulate_compiled(MODEL, arm, G, 93.05, inputs)
    assert ref.status == fast.status == STATUS_BLOWUP
    assert ref.fail_step == fast.fail_step and 0 < ref.fail_step < n - 1
    assert ref.valid == fast.valid
    np.testing.assert_allclose(fast.theta_rad, ref.theta_rad, atol=1e-9)
