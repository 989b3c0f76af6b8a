"""From the pendulum models to the arm: the desired end-effector trajectory and base motion.

The pitch and roll closed loops give the platform's acceleration (a_x, a_y) and the pendulum
angles (phi_y, phi_x). The arm's centre of mass is made to follow the pendulum mass
(docs/model.md, section 9): ``dc = h (phi_y, -phi_x, 0)`` with h the nominal CoM height
(roll: positive phi_x tilts toward -y). That CoM displacement is mapped to the end-effector
through the Jacobians at the nominal posture with the wrist holding the tool level,
``dX = T dc``, ``T = J_X C (J_c C)^-1`` where C maps theta1..3 to all five joints
(theta4 = -(theta2 + theta3), theta5 = -theta1). Velocities and accelerations follow from
phi_dot and phi_ddot = (A x + B u)_3 of the linear model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core.arm.cct import LEVEL_TOOL
from kdmr_core.arm.kernel_inputs import input_series
from kdmr_core.arm.model import ArmModel
from kdmr_core.plant import Plant, linear_model
from kdmr_core.simulate import AxisResponse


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
class NominalMap:
    """The linearized mapping at the nominal posture (computed once per arm model).

    Attributes:
        com_height_m: h, the height of the pendulum's CoM above the pivot [m].
        com_to_tool: T (3x3), end-effector shift per CoM shift [-].
        tool_nominal_m: X at the nominal posture, in B [m].
    """

    com_height_m: float
    com_to_tool: np.ndarray
    tool_nominal_m: np.ndarray

    @classmethod
    def of(cls, model: ArmModel) -> NominalMap:
        """The map of ``model`` at its nominal posture."""
        q = np.asarray(model.theta_nominal_rad)
        return cls(float(model.com(q)[2]), com_to_tool_map(model), model.forward_kinematics(q))


def com_jacobian(model: ArmModel, theta: np.ndarray) -> np.ndarray:
    """3x5 Jacobian of the CoM of links 2..5 + payload (the pendulum's mass)."""
    masses = model.body_masses_kg[1:]
    jacobians = model.point_jacobians(theta, [(i, model.body_coms_m[i]) for i in range(1, 5)])
    J = sum(m * Ji for m, Ji in zip(masses, jacobians, strict=True))
    return J / masses.sum()


def com_to_tool_map(model: ArmModel) -> np.ndarray:
    """T = J_X C (J_c C)^-1 at the nominal posture: end-effector shift per CoM shift."""
    q = np.asarray(model.theta_nominal_rad)
    return model.jacobian(q) @ LEVEL_TOOL @ np.linalg.inv(com_jacobian(model, q) @ LEVEL_TOOL)


def desired_trajectory(nominal: NominalMap, phi_y: np.ndarray, phi_x: np.ndarray,
                       derivs_y: tuple[np.ndarray, np.ndarray],
                       derivs_x: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, ...]:
    """X_d, X_d', X_d'' (n, 3) from the pendulum angles and their first two derivatives."""
    h, T, x0 = nominal.com_height_m, nominal.com_to_tool, nominal.tool_nominal_m

    def mapped(py: np.ndarray, px: np.ndarray, offset: np.ndarray) -> np.ndarray:
        # T dc with dc = h (phi_y, -phi_x, 0), column by column (a (n, 3) @ (3, 3) product
        # is slower on these shapes)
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


def pendulum_motion(plant: Plant, response: AxisResponse) -> tuple[np.ndarray, ...]:
    """phi, phi_dot, phi_ddot (from eq. (2): (A x + B u)_3) and the cart acceleration."""
    A, B = linear_model(plant, response.axis)
    phi_ddot = (A[2, 0] * response.v_mps + A[2, 1] * response.phi_rad
                + A[2, 2] * response.phi_dot_radps + B[2, 0] * response.f_n
                + B[2, 1] * response.tau_nm)
    return response.phi_rad, response.phi_dot_radps, phi_ddot, response.accel_mps2


def arm_inputs(model: ArmModel, nominal: NominalMap, plant: Plant | tuple[Plant, Plant],
               pitch: AxisResponse, roll: AxisResponse, dt_s: float,
               compiled: bool = True) -> ArmInputs:
    """Base acceleration and desired end-effector trajectory on the integration grid.

    ``plant`` is the axis models' plant, or one per axis (pitch, roll) when they differ (the
    inertia-equivalent pendulum, docs/model.md 16): phi'' comes from each axis' own eq. (2).
    ``compiled`` makes the series in one compiled pass
    (:func:`kdmr_core.arm.kernel_inputs.input_series`, bit for bit the numpy reference's).
    """
    pitch_plant, roll_plant = plant if isinstance(plant, tuple) else (plant, plant)
    if compiled:
        def axis(r: AxisResponse) -> tuple[np.ndarray, ...]:
            return r.phi_rad, r.phi_dot_radps, r.v_mps, r.f_n, r.tau_nm, r.accel_mps2

        a_base, x_d, x_d_dot, x_d_ddot = input_series(
            axis(pitch), axis(roll), (linear_model(pitch_plant, pitch.axis),
                                      linear_model(roll_plant, roll.axis)),
            nominal.com_height_m, nominal.com_to_tool, nominal.tool_nominal_m)
        return ArmInputs(dt_s, a_base, x_d, x_d_dot, x_d_ddot, level_tool_ik(model, x_d[:1])[0])
    py, pyd, pydd, ax = pendulum_motion(pitch_plant, pitch)
    px, pxd, pxdd, ay = pendulum_motion(roll_plant, roll)
    x_d, x_d_dot, x_d_ddot = desired_trajectory(nominal, py, px, (pyd, pydd), (pxd, pxdd))
    a_base = np.stack([ax, ay, np.zeros_like(ax)], axis=1)
    theta0 = level_tool_ik(model, x_d[:1])[0]
    return ArmInputs(dt_s, a_base, x_d, x_d_dot, x_d_ddot, theta0)
