"""Cartesian computed torque (CCT) control of the arm, eq. (9)-(12), and motor voltages (17).

Readable numpy reference; :mod:`kdmr_core.arm.kernel_control` is the compiled twin.

Joints 1..3 move the end-effector under CCT, joints 4, 5 hold the tool level under a PD
servo (docs/model.md, section 7). With the tool level (theta4 = -(theta2 + theta3),
theta5 = -theta1, i.e. theta = C theta_a) the tool translates with the wrist, so the CCT's
square Jacobian is the level-tool one, ``J_c = J C`` (3x3 in theta1..theta3):

* eq. (10): ``X_cp'' = X_d'' + Kv (X_d' - X') + Kp (X_d - X)``, diagonal per-axis gains;
* wrist PD on the tool-level error ``e_w = C_w theta_a - theta_w`` (tool pitch and roll),
  ``a_w = Kp_w e_w + Kv_w e_w'`` [1/s^2], [1/s];
* eq. (11): ``theta_cp'' = J_c^-1 (X_cp'' - J' theta' - J_w a_w)``; all five joints get
  ``theta_des'' = C theta_cp'' + (0, 0, 0, a_w)``;
* eq. (12) with the drive terms of eq. (17): ``tau_m = (M^ + Jm) theta_des'' + V^ + G^ +
  Bm theta'`` (drive output torque), ``V_i = Rm / (n_i K_T) tau_m,i``.

The plant includes Jm and Bm (Table 1's output-side values: a drive delivers n K_T V / Rm, of
which Jm theta'' + Bm theta' is spent on itself), so with a matched model theta'' equals
theta_des'', E obeys eq. (15) and the tool-level error obeys the same form with the PD gains.

Why not the literal reading (J of theta1..3 at a *fixed* wrist, and a torque PD on the wrist):
in this layout the shoulder, the elbow and the end-effector are nearly in line (the elbow-to-T
"forearm" with a fixed wrist leaves the arm 2 mm short of stretched), so that J is nearly
singular at the nominal posture and its determinant changes sign twice along the default
run; and a torque PD on the tool's pitch under CCT has a real closed-loop pole near +170 1/s.

Model mismatch scales the controller's link model: M^ = s_M M, V^ = s_V V, G^ = s_G G, and
the drive terms Jm, Bm by s_drive; 1 everywhere is the matched model of eq. (14).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.settings import ArmScenario

#: |det J_c| of eq. (11) below which the arm counts as singular [m^3].
SINGULAR_DET = 1e-9


def volts_per_nm(model: ArmModel, params: ArmScenario) -> np.ndarray:
    """Rm / (n K_T) of eq. (17) for each joint [V/(N m)]."""
    return params.motor_resistance_ohm / (model.gear_ratio * params.motor_torque_constant_nmpa)


@dataclass(frozen=True)
class ControlOutput:
    """One evaluation of the controller.

    Attributes:
        tau_motor_nm: drive output torque n K_T V / Rm per joint [N m].
        voltage_v: motor voltages, eq. (17) [V].
        theta_ddot_cp: the joint accelerations the controller asks for, theta_des''.
        singular: J_c of eq. (11) was singular (nothing else is valid then).
        peak_demand_v: largest |voltage| asked for, before any clipping at the supply [V].
    """

    tau_motor_nm: np.ndarray
    voltage_v: np.ndarray
    theta_ddot_cp: np.ndarray
    singular: bool
    peak_demand_v: float = 0.0


#: theta = C theta_a: the joints with the tool level (5 x 3); rows 4, 5 are C_w.
LEVEL_TOOL = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, -1, -1], [-1, 0, 0]], float)


def tool_level_error(theta: np.ndarray) -> np.ndarray:
    """e_w = C_w theta_a - theta_w: how far joints 4, 5 are from holding the tool level [rad]."""
    return LEVEL_TOOL[3:] @ np.asarray(theta)[:3] - np.asarray(theta)[3:]


def control(model: ArmModel, params: ArmScenario, g_mps2: float, theta: np.ndarray,
            theta_dot: np.ndarray, a_base_mps2: np.ndarray, x_d: np.ndarray,
            x_d_dot: np.ndarray, x_d_ddot: np.ndarray) -> ControlOutput:
    """CCT on joints 1..3 and the tool-level PD on 4, 5 at one instant (module docstring)."""
    theta, qd = np.asarray(theta, float), np.asarray(theta_dot, float)
    kp, kv = np.asarray(params.kp), np.asarray(params.kv)
    s_m, s_v, s_g, s_d = params.mismatch
    X = model.forward_kinematics(theta)
    J = model.jacobian(theta)
    Jd_qd = model.jacobian_dot(theta, qd) @ qd
    x_cp = x_d_ddot + kv * (x_d_dot - J @ qd) + kp * (x_d - X)  # eq. (10)
    a_w = (np.asarray(params.kp_wrist) * tool_level_error(theta)
           + np.asarray(params.kv_wrist) * tool_level_error(qd))
    J_c = J @ LEVEL_TOOL
    if abs(np.linalg.det(J_c)) < SINGULAR_DET:
        zero = np.zeros(5)
        return ControlOutput(zero, zero, zero, True)
    qdd_cp = np.linalg.solve(J_c, x_cp - Jd_qd - J[:, 3:] @ a_w)  # eq. (11)
    qdd = LEVEL_TOOL @ qdd_cp + np.concatenate([np.zeros(3), a_w])
    D = s_m * model.mass_matrix(theta) + s_d * model.drive_matrix()
    b = (s_v * model.coriolis(theta, qd) + s_g * model.gravity(theta, g_mps2, a_base_mps2)
         + s_d * model.drive_damping_nms * qd)
    tau = D @ qdd + b  # eq. (12) + the drive terms of eq. (17)
    volt = volts_per_nm(model, params) * tau  # eq. (17)
    peak = float(np.abs(volt).max())
    if params.saturate:
        volt = np.clip(volt, -params.supply_v, params.supply_v)
        tau = volt / volts_per_nm(model, params)
    return ControlOutput(tau, volt, qdd, False, peak)


def joint_acceleration(model: ArmModel, g_mps2: float, theta: np.ndarray,
                       theta_dot: np.ndarray, tau_motor_nm: np.ndarray,
                       a_base_mps2: np.ndarray) -> np.ndarray:
    """The plant: (M + Jm) theta'' = tau_m - Bm theta' - V - G, solved for theta''."""
    D = model.mass_matrix(theta) + model.drive_matrix()
    h = model.coriolis(theta, theta_dot) + model.gravity(theta, g_mps2, a_base_mps2)
    return np.linalg.solve(D, tau_motor_nm - model.drive_damping_nms * theta_dot - h)
