"""The arm loop: CCT on the moving base, integrated step by step (readable numpy reference).

The arm starts at rest at the level-tool posture of X_d(0) (with a matched model that is an
equilibrium: the computed torque carries the gravity load) and is integrated at the control
period with the controller's torque held over each period by semi-implicit (symplectic) Euler:
one dynamics evaluation per step, shared with the controller (docs/model.md, section 9). When
the control rate is below the output rate the command is held for ``hold`` integration steps.
Both paths, :func:`simulate_reference` here and :func:`kdmr_core.arm.kernel_loop.
simulate_compiled`, do this; the loop stops at the first blow-up or singular Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core.arm.cct import control, joint_acceleration
from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.arm.trajectory import ArmInputs
from kdmr_core.arm.zmp import zmp_m
from kdmr_core.floor import PIVOT_PLANE, FloorGeometry, whole_system_zmp_m

#: Blow-up bounds: any |theta_dot| or |theta_ddot| above these, or a non-finite number, ends
#: the run [rad/s], [rad/s^2].
QD_MAX = 1e3
QDD_MAX = 1e6
#: Why a run stopped early (status codes of both loops).
STATUS_OK, STATUS_BLOWUP, STATUS_SINGULAR = 0, 1, 2
#: The series of a trace, as (name, channels).
TRACE_CHANNELS = (("theta", 5), ("qd", 5), ("tau", 5), ("volt", 5), ("x", 3), ("zmp", 2),
                  ("zmp_floor", 2))


@dataclass(frozen=True)
class ArmTrace:
    """Raw loop output at the output samples, channel-major (channels x samples).

    Each series is contiguous; samples past ``valid`` hold the last valid one.

    Attributes:
        theta_rad, theta_dot_radps, tau_nm, voltage_v: (5, m) joint angles, rates, link-side
            joint torques (eq. (4)'s tau) and motor voltages (eq. (17), as applied).
        x_m: (3, m) end-effector position in B; zmp_m: (2, m) whole-system ZMP in the pivot
            plane (docs/model.md, 8); zmp_floor_m: (2, m) on the floor (section 13).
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
    zmp_floor_m: np.ndarray


def hold_tail(trace: dict[str, np.ndarray], valid: int) -> None:
    """Fill the samples after the last valid one with it (or zeros if none is valid)."""
    for a in trace.values():
        if 0 < valid < a.shape[1]:
            a[:, valid:] = a[:, valid - 1:valid]
        elif valid == 0:
            a[:] = 0.0


def simulate_reference(model: ArmModel, params: ArmScenario, g_mps2: float,
                       cart_mass_kg: float, inputs: ArmInputs, stride: int = 1,
                       hold: int = 1, floor: FloorGeometry = PIVOT_PLANE) -> ArmTrace:
    """The arm loop in plain numpy, step by step (slow; the readable reference).

    Args:
        model: the arm.
        params: its controller.
        g_mps2: gravitational acceleration [m/s^2].
        cart_mass_kg: m_c, for the whole-system ZMP [kg].
        inputs: base motion and desired trajectory on the integration grid (``dt_s``).
        stride: integration steps per output sample.
        hold: integration steps per control update (the command is held in between).
        floor: where the floor is, for the whole-system ZMP on it.
    """
    n = len(inputs.a_base_mps2) - 1
    m = n // stride + 1
    out = {k: np.zeros((s, m)) for k, s in TRACE_CHANNELS}
    theta, qd = np.array(inputs.theta0_rad, float), np.zeros(5)
    dt, a = inputs.dt_s, inputs.a_base_mps2
    status, fail, peak, over, valid = 0, n + 1, 0.0, -1, m
    for k in range(n + 1):
        if k % hold == 0:
            ctl = control(model, params, g_mps2, theta, qd, a[k], inputs.x_d_m[k],
                          inputs.x_d_dot_mps[k], inputs.x_d_ddot_mps2[k])
            if ctl.singular:
                status, fail = STATUS_SINGULAR, k
                break
        demand = ctl.peak_demand_v
        tau = ctl.tau_motor_nm
        qdd = joint_acceleration(model, g_mps2, theta, qd, tau, a[k])
        if not (np.all(np.isfinite(qdd)) and np.all(np.isfinite(theta))
                and np.all(np.abs(qd) <= QD_MAX)
                and np.all(np.abs(qdd) <= QDD_MAX) and np.isfinite(demand)):
            status, fail = STATUS_BLOWUP, k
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
            out["zmp_floor"][:, row] = whole_system_zmp_m(model, g_mps2, cart_mass_kg, theta, qd,
                                                          qdd, a[k], floor)
        qd = qd + dt * qdd  # semi-implicit Euler, torque held over the period
        theta = theta + dt * qd
    if status:
        valid = (fail - 1) // stride + 1 if fail > 0 else 0
    hold_tail(out, valid)
    return ArmTrace(out["theta"], out["qd"], out["tau"], out["volt"], out["x"], out["zmp"],
                    status, fail, peak, over, valid, out["zmp_floor"])


