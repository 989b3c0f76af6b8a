"""The arm in the loop: pendulum motion -> end-effector trajectory -> CCT on the moving base.

The pitch and roll closed loops give the platform's acceleration (a_x, a_y) and the pendulum
angles (phi_y, phi_x). The arm's centre of mass is made to follow the pendulum mass
(docs/model.md, section 9): ``dc = h (phi_y, -phi_x, 0)`` with h the nominal CoM height
(roll: positive phi_x tilts toward -y). That CoM displacement is mapped to the end-effector
through the Jacobians at the nominal posture with the wrist holding the tool level,
``dX = T dc``, ``T = J_X C (J_c C)^-1`` where C maps theta1..3 to all five joints
(theta4 = -(theta2 + theta3), theta5 = -theta1). Velocities and accelerations follow from
phi_dot and phi_ddot = (A x + B u)_3 of the linear model.

The arm starts at rest at the level-tool posture of X_d(0) (with a matched model that is an
equilibrium: the computed torque carries the gravity load) and is integrated at the control
period with the controller's torque held over each period by semi-implicit (symplectic) Euler:
one dynamics evaluation per period, shared with the controller (docs/model.md, section 9).
Both paths, :func:`simulate_reference` (numpy) and the compiled kernel, do this.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core import arm_kernel
from kdmr_core.arm import ArmModel
from kdmr_core.cct import LEVEL_TOOL, CctParams, control, joint_acceleration
from kdmr_core.zmp import zmp_m


@dataclass(frozen=True)
class ArmInputs:
    """What the arm loop is driven by, on its integration grid (n + 1 samples).

    Attributes:
        dt_s: integration step: the shorter of the control period and the output step [s].
        a_base_mps2: (n+1, 3) platform acceleration (a_x, a_y, 0).
        x_d_m, x_d_dot_mps, x_d_ddot_mps2: (n+1, 3) desired end-effector trajectory in B.
        theta0_rad: (5,) initial joint angles (at rest).
    """

    dt_s: float
    a_base_mps2: np.ndarray
    x_d_m: np.ndarray
    x_d_dot_mps: np.ndarray
    x_d_ddot_mps2: np.ndarray
    theta0_rad: np.ndarray


@dataclass(frozen=True)
class ArmTrace:
    """Raw loop output at the output samples, channel-major (channels x samples).

    Each series is contiguous; samples past ``valid`` hold the last valid one.

    Attributes:
        theta_rad, theta_dot_radps, tau_nm, voltage_v: (5, m) joint angles, rates, link-side
            joint torques (eq. (4)'s tau) and motor voltages (eq. (17), as applied).
        x_m: (3, m) end-effector position in B; zmp_m: (2, m) whole-system ZMP.
        status: 0 ok, 1 blow-up, 2 singular Jacobian; fail_step: control step it happened.
        peak_demand_v: largest |voltage| the controller asked for (before any clipping).
        over_limit_step: first control step whose demand exceeded the supply, or -1.
        valid: number of valid output rows.
    """

    theta_rad: np.ndarray
    theta_dot_radps: np.ndarray
    tau_nm: np.ndarray
    voltage_v: np.ndarray
    x_m: np.ndarray
    zmp_m: np.ndarray
    status: int
    fail_step: int
    peak_demand_v: float
    over_limit_step: int
    valid: int


def com_jacobian(model: ArmModel, theta: np.ndarray) -> np.ndarray:
    """3x5 Jacobian of the CoM of links 2..5 + payload (the pendulum's mass)."""
    masses = model.body_masses_kg[1:]
    J = sum(m * model.point_jacobian(theta, i, model.body_coms_m[i])
            for m, i in zip(masses, range(1, 5), strict=True))
    return J / masses.sum()


def com_to_tool_map(model: ArmModel) -> np.ndarray:
    """T = J_X C (J_c C)^-1 at the nominal posture: end-effector shift per CoM shift."""
    q = np.asarray(model.theta_nominal_rad)
    return model.jacobian(q) @ LEVEL_TOOL @ np.linalg.inv(com_jacobian(model, q) @ LEVEL_TOOL)


_MAPS: dict[int, tuple[ArmModel, float, np.ndarray, np.ndarray]] = {}


def _nominal_map(model: ArmModel) -> tuple[float, np.ndarray, np.ndarray]:
    """(h, T, X_nominal) of ``model``, computed once per model object."""
    hit = _MAPS.get(id(model))
    if hit is None or hit[0] is not model:
        q = np.asarray(model.theta_nominal_rad)
        hit = (model, float(model.com(q)[2]), com_to_tool_map(model),
               model.forward_kinematics(q))
        _MAPS.clear()
        _MAPS[id(model)] = hit
    return hit[1], hit[2], hit[3]


def desired_trajectory(model: ArmModel, phi_y: np.ndarray, phi_x: np.ndarray,
                       derivs_y: tuple[np.ndarray, np.ndarray],
                       derivs_x: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, ...]:
    """X_d, X_d', X_d'' (n, 3) from the pendulum angles and their first two derivatives."""
    h, T, x0 = _nominal_map(model)

    def mapped(py: np.ndarray, px: np.ndarray, offset: np.ndarray) -> np.ndarray:
        # T dc with dc = h (phi_y, -phi_x, 0), column by column (a (n, 3) @ (3, 3) product
        # is 4x slower on these shapes)
        out = np.empty((len(py), 3))
        for r in range(3):
            out[:, r] = offset[r] + h * (T[r, 0] * py - T[r, 1] * px)
        return out

    zero = np.zeros(3)
    return (mapped(phi_y, phi_x, x0), mapped(derivs_y[0], derivs_x[0], zero),
            mapped(derivs_y[1], derivs_x[1], zero))


def level_tool_ik(model: ArmModel, x_m: np.ndarray) -> np.ndarray:
    """Joint angles (n, 5) that put the end-effector at ``x_m`` (n, 3) with the tool level.

    With theta2 + theta3 + theta4 = 0 and theta5 = -theta1 the tool axis is B's x axis whatever
    theta1 is, so the wrist is W = X - (l4 + l5) e_x; theta1 turns the arm's plane to W and
    theta2, theta3 are the elbow-forward solution of the planar two-link arm. Out-of-reach
    points are clipped to the stretched arm (the CCT then reports what happens).
    """
    x = np.atleast_2d(np.asarray(x_m, dtype=float))
    l2, l3 = model.offsets_m[2][2], model.offsets_m[3][2]
    w = x - np.array([model.offsets_m[4][0] + model.tool_m[0], 0.0, 0.0])
    t1 = np.arctan2(-w[:, 1], w[:, 2])
    up = np.hypot(w[:, 1], w[:, 2])
    c3 = np.clip((w[:, 0] ** 2 + up**2 - l2**2 - l3**2) / (2 * l2 * l3), -1.0, 1.0)
    t3 = -np.arccos(c3)
    t2 = np.arctan2(w[:, 0], up) - np.arctan2(l3 * np.sin(t3), l2 + l3 * np.cos(t3))
    return np.stack([t1, t2, t3, -(t2 + t3), -t1], axis=1)


def _hold_tail(trace: dict[str, np.ndarray], valid: int) -> None:
    for a in trace.values():
        if 0 < valid < a.shape[1]:
            a[:, valid:] = a[:, valid - 1:valid]
        elif valid == 0:
            a[:] = 0.0


def simulate_reference(model: ArmModel, params: CctParams, g_mps2: float,
                       cart_mass_kg: float, inputs: ArmInputs, stride: int = 1,
                       hold: int = 1) -> ArmTrace:
    """The arm loop in plain numpy, step by step (slow; the readable reference).

    Args:
        model: the arm.
        params: its controller.
        g_mps2: gravitational acceleration [m/s^2].
        cart_mass_kg: m_c, for the whole-system ZMP [kg].
        inputs: base motion and desired trajectory on the integration grid (``dt_s``).
        stride: integration steps per output sample.
        hold: integration steps per control update (the command is held in between).
    """
    n = len(inputs.a_base_mps2) - 1
    m = n // stride + 1
    out = {k: np.zeros((s, m)) for k, s in (("theta", 5), ("qd", 5), ("tau", 5), ("volt", 5),
                                            ("x", 3), ("zmp", 2))}
    theta, qd = np.array(inputs.theta0_rad, float), np.zeros(5)
    dt, a = inputs.dt_s, inputs.a_base_mps2
    status, fail, peak, over, valid = 0, n + 1, 0.0, -1, m
    for k in range(n + 1):
        if k % hold == 0:
            ctl = control(model, params, g_mps2, theta, qd, a[k], inputs.x_d_m[k],
                          inputs.x_d_dot_mps[k], inputs.x_d_ddot_mps2[k])
            if ctl.singular:
                status, fail = arm_kernel.STATUS_SINGULAR, k
                break
        demand = ctl.peak_demand_v
        tau = ctl.tau_motor_nm
        qdd = joint_acceleration(model, g_mps2, theta, qd, tau, a[k])
        if not (np.all(np.isfinite(qdd)) and np.all(np.isfinite(theta))
                and np.all(np.abs(qd) <= arm_kernel.QD_MAX)
                and np.all(np.abs(qdd) <= arm_kernel.QDD_MAX) and np.isfinite(demand)):
            status, fail = arm_kernel.STATUS_BLOWUP, k
            break
        if k % hold == 0:  # only control updates that are kept count
            peak = max(peak, demand)
            if demand > params.supply_v and over < 0:
                over = k
        if k % stride == 0:
            row = k // stride
            out["theta"][:, row], out["qd"][:, row] = theta, qd
            out["tau"][:, row] = (tau - model.drive_inertia_kgm2 * qdd
                                  - model.drive_damping_nms * qd)
            out["volt"][:, row] = ctl.voltage_v
            out["x"][:, row] = model.forward_kinematics(theta)
            out["zmp"][:, row] = zmp_m(model, g_mps2, cart_mass_kg, theta, qd, qdd, a[k])
        qd = qd + dt * qdd  # semi-implicit Euler, torque held over the period
        theta = theta + dt * qd
    if status:
        valid = (fail - 1) // stride + 1 if fail > 0 else 0
    _hold_tail(out, valid)
    return ArmTrace(out["theta"], out["qd"], out["tau"], out["volt"], out["x"], out["zmp"],
                    status, fail, peak, over, valid)


_ARRAYS: dict[int, tuple[ArmModel, tuple[np.ndarray, ...]]] = {}


def _kernel_arrays(model: ArmModel) -> tuple[np.ndarray, ...]:
    """The model's kernel arrays, built once per model object."""
    hit = _ARRAYS.get(id(model))
    if hit is None or hit[0] is not model:
        hit = (model, arm_kernel.model_arrays(model))
        _ARRAYS.clear()
        _ARRAYS[id(model)] = hit
    return hit[1]


def simulate_compiled(model: ArmModel, params: CctParams, g_mps2: float,
                      cart_mass_kg: float, inputs: ArmInputs, stride: int = 1,
                      hold: int = 1) -> ArmTrace:
    """The same loop through the numba kernel."""
    n = len(inputs.a_base_mps2) - 1
    m = n // stride + 1
    out = {k: np.empty((s, m)) for k, s in (("theta", 5), ("qd", 5), ("tau", 5), ("volt", 5),
                                            ("x", 3), ("zmp", 2))}
    stats = np.zeros(2)
    c = np.ascontiguousarray
    status, fail = arm_kernel.simulate(  # type: ignore[call-arg]
        *_kernel_arrays(model), params.as_array(), float(g_mps2), float(cart_mass_kg),
        float(inputs.dt_s), int(stride), int(hold), c(inputs.a_base_mps2), c(inputs.x_d_m),
        c(inputs.x_d_dot_mps), c(inputs.x_d_ddot_mps2), c(inputs.theta0_rad, dtype=float),
        np.zeros(5), out["theta"], out["qd"], out["tau"], out["volt"], out["x"], out["zmp"],
        stats)
    valid = m if status == 0 else ((fail - 1) // stride + 1 if fail > 0 else 0)
    _hold_tail(out, valid)
    return ArmTrace(out["theta"], out["qd"], out["tau"], out["volt"], out["x"], out["zmp"],
                    int(status), int(fail), float(stats[0]), int(stats[1]), valid)
