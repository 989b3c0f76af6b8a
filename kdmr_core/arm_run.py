"""The arm part of a run: scenario -> controller, inputs from the axes, loop, series, metrics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core import arm_sim
from kdmr_core.arm import ArmModel
from kdmr_core.cct import CctParams
from kdmr_core.errors import ParameterError
from kdmr_core.limits import CONTROL_STEPS_MAX
from kdmr_core.plant import PlantParams, linear_model
from kdmr_core.scenario import ArmScenario
from kdmr_core.simulate import AxisResponse

_REASONS = {1: "the state blew up (non-finite, |joint rate| > 1000 rad/s or |joint "
               "acceleration| > 10^6 rad/s^2)",
            2: "the CCT Jacobian J_c became singular"}


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def cct_params(arm: ArmScenario) -> CctParams:
    """The controller of a scenario's ``arm`` section."""
    return CctParams(
        kp=(arm.kp_x, arm.kp_y, arm.kp_z), kv=(arm.kv_x, arm.kv_y, arm.kv_z),
        kp_wrist=(arm.kp_wrist_pitch, arm.kp_wrist_roll),
        kv_wrist=(arm.kv_wrist_pitch, arm.kv_wrist_roll),
        mismatch=(arm.mismatch_m, arm.mismatch_v, arm.mismatch_g, arm.mismatch_drive),
        resistance_ohm=arm.motor_resistance_ohm,
        torque_constant_nmpa=arm.motor_torque_constant_nmpa, supply_v=arm.supply_v,
        saturate=arm.saturate, control_dt_s=1.0 / arm.control_rate_hz)


@dataclass(frozen=True)
class LoopSteps:
    """How the arm loop's grid relates to the output and the control rate.

    Attributes:
        dt_s: integration step, the shorter of the control period and the output step [s].
        stride: integration steps per output sample.
        hold: integration steps per control update (the command is held in between).
    """

    dt_s: float
    stride: int
    hold: int


def loop_steps(control_rate_hz: float, dt_s: float, duration_s: float) -> LoopSteps:
    """The loop's grid from the control rate and the output step.

    One of the two rates must be a whole multiple of the other, and the run's integration
    steps are capped like its samples (cost and memory).

    Raises:
        ParameterError: naming ``arm.control_rate_hz``.
    """
    ratio = control_rate_hz * dt_s  # control updates per output sample
    whole = round(ratio) if ratio >= 1 else round(1 / ratio)
    if whole < 1 or abs(whole - (ratio if ratio >= 1 else 1 / ratio)) > 1e-9 * whole:
        raise ParameterError(
            "arm.control_rate_hz",
            f"must be a whole multiple or a whole fraction of 1 / dt_s = {1 / dt_s:g} Hz")
    steps = LoopSteps(dt_s / whole, whole, 1) if ratio >= 1 else LoopSteps(dt_s, 1, whole)
    if duration_s / steps.dt_s > CONTROL_STEPS_MAX * (1 + 1e-12):
        raise ParameterError(
            "arm.control_rate_hz",
            f"duration_s x max(control_rate_hz, 1 / dt_s) must not exceed {CONTROL_STEPS_MAX} "
            "integration steps")
    return steps


def pendulum_motion(plant: PlantParams, response: AxisResponse) -> tuple[np.ndarray, ...]:
    """phi, phi_dot, phi_ddot (from eq. (2): (A x + B u)_3) and the cart acceleration."""
    A, B = linear_model(plant, response.axis)
    phi_ddot = (A[2, 0] * response.v_mps + A[2, 1] * response.phi_rad
                + A[2, 2] * response.phi_dot_radps + B[2, 0] * response.f_n
                + B[2, 1] * response.tau_nm)
    return response.phi_rad, response.phi_dot_radps, phi_ddot, response.accel_mps2


def arm_inputs(model: ArmModel, plant: PlantParams, pitch: AxisResponse, roll: AxisResponse,
               dt_s: float) -> arm_sim.ArmInputs:
    """Base acceleration and desired end-effector trajectory on the control grid."""
    py, pyd, pydd, ax = pendulum_motion(plant, pitch)
    px, pxd, pxdd, ay = pendulum_motion(plant, roll)
    x_d, x_d_dot, x_d_ddot = arm_sim.desired_trajectory(model, py, px, (pyd, pydd), (pxd, pxdd))
    a_base = np.stack([ax, ay, np.zeros_like(ax)], axis=1)
    theta0 = arm_sim.level_tool_ik(model, x_d[:1])[0]
    return arm_sim.ArmInputs(dt_s, a_base, x_d, x_d_dot, x_d_ddot, theta0)


@dataclass(frozen=True)
class ArmMetrics:
    """Figures of merit of the arm in the loop (over the valid part of the run).

    Attributes:
        status: "ok", or "diverged at t = ... s: <why>".
        diverged_at_s: time of the divergence, else None.
        ee_error_peak_x_m, ee_error_peak_y_m, ee_error_peak_z_m: max |X_d - X| per axis.
        zmp_peak_x_norm, zmp_peak_y_norm: max |whole-system ZMP| over the half spans.
        zmp_margin_min_norm: 1 - the larger of the two peaks; zmp_margin_min_m: the smaller
            distance to an edge in metres.
        tipover, tipover_time_s: the whole-system ZMP left the support polygon, and when.
        zmp_linear_diff_peak_x_norm, zmp_linear_diff_peak_y_norm: max |whole-system - linear
            model ZMP| (the arm spinning about its own CoM, the mapping's linearization).
        torque_peak_nm: max |tau_i| per joint (link side).
        voltage_peak_v, voltage_peak_joint: max |V_i| demanded, and its joint (1..5).
        supply_v, voltage_limit_exceeded, voltage_limit_time_s: the supply and whether (and
            first when) a demand exceeded it.
    """

    status: str
    diverged_at_s: float | None
    ee_error_peak_x_m: float
    ee_error_peak_y_m: float
    ee_error_peak_z_m: float
    zmp_peak_x_norm: float
    zmp_peak_y_norm: float
    zmp_margin_min_norm: float
    zmp_margin_min_m: float
    tipover: bool
    tipover_time_s: float | None
    zmp_linear_diff_peak_x_norm: float
    zmp_linear_diff_peak_y_norm: float
    torque_peak_nm: tuple[float, ...]
    voltage_peak_v: float
    voltage_peak_joint: int
    supply_v: float
    voltage_limit_exceeded: bool
    voltage_limit_time_s: float | None


@dataclass(frozen=True)
class ArmRun:
    """The arm's series on the output grid (read-only, channel-major) and its metrics.

    Attributes:
        x_m, x_des_m: (3, m) end-effector position and its desired value in B [m].
        zmp_norm: (2, m) whole-system ZMP over the half spans [-].
        theta_rad, tau_nm, voltage_v: (5, m) joints, link-side torques, motor voltages.
        metrics: :class:`ArmMetrics`.
    """

    x_m: np.ndarray
    x_des_m: np.ndarray
    zmp_norm: np.ndarray
    theta_rad: np.ndarray
    tau_nm: np.ndarray
    voltage_v: np.ndarray
    metrics: ArmMetrics


def arm_metrics(t_s: np.ndarray, run: arm_sim.ArmTrace, x_des: np.ndarray,
                zmp_norm: np.ndarray, zmp_linear_norm: np.ndarray, half_spans_m: np.ndarray,
                params: CctParams, step_s: float | None = None) -> ArmMetrics:
    """Compute :class:`ArmMetrics` from the valid output rows.

    ``step_s`` is the loop's integration step (default: the control period), which turns the
    loop's step counts into times.
    """
    step_s = params.control_dt_s if step_s is None else step_s
    v = max(run.valid, 1)
    err = np.abs(x_des[:, :v] - run.x_m[:, :v]).max(axis=1)
    zabs = np.abs(zmp_norm[:, :v])
    peaks = zabs.max(axis=1)
    outside = np.flatnonzero((zabs > 1.0).any(axis=0))
    volt = np.abs(run.voltage_v[:, :v]).max(axis=1)
    diverged = None
    status = "ok"
    if run.status:
        diverged = run.fail_step * step_s
        status = f"diverged at t = {diverged:.3f} s: {_REASONS[run.status]}"
    over = run.over_limit_step
    return ArmMetrics(
        status=status, diverged_at_s=diverged,
        ee_error_peak_x_m=float(err[0]), ee_error_peak_y_m=float(err[1]),
        ee_error_peak_z_m=float(err[2]),
        zmp_peak_x_norm=float(peaks[0]), zmp_peak_y_norm=float(peaks[1]),
        zmp_margin_min_norm=float(1.0 - peaks.max()),
        zmp_margin_min_m=float(((1.0 - peaks) * half_spans_m).min()),
        tipover=bool(outside.size), tipover_time_s=float(t_s[outside[0]]) if outside.size else None,
        zmp_linear_diff_peak_x_norm=float(np.abs(zmp_norm[0, :v] - zmp_linear_norm[0, :v]).max()),
        zmp_linear_diff_peak_y_norm=float(np.abs(zmp_norm[1, :v] - zmp_linear_norm[1, :v]).max()),
        torque_peak_nm=tuple(float(x) for x in np.abs(run.tau_nm[:, :v]).max(axis=1)),
        voltage_peak_v=float(max(run.peak_demand_v, volt.max())),
        voltage_peak_joint=int(np.argmax(volt)) + 1,
        supply_v=params.supply_v, voltage_limit_exceeded=over >= 0,
        voltage_limit_time_s=over * step_s if over >= 0 else None,
    )


def run_arm(model: ArmModel, plant: PlantParams, arm: ArmScenario, t_s: np.ndarray,
            pitch: AxisResponse, roll: AxisResponse, control: tuple[AxisResponse, AxisResponse],
            compiled: bool = True) -> ArmRun:
    """Drive the arm by the axes' motion (``control``: the axes on the control grid)."""
    params = cct_params(arm)
    dt_out = float(t_s[1] - t_s[0])
    steps = loop_steps(arm.control_rate_hz, dt_out, float(t_s[-1]))
    stride = steps.stride
    inputs = arm_inputs(model, plant, control[0], control[1], steps.dt_s)
    sim = arm_sim.simulate_compiled if compiled else arm_sim.simulate_reference
    trace = sim(model, params, plant.g_mps2, plant.m_c_kg, inputs, stride, steps.hold)
    half = np.array([plant.half_span_pitch_m, plant.half_span_roll_m])
    x_des = np.ascontiguousarray(inputs.x_d_m[::stride].T)
    zmp_norm = trace.zmp_m / half[:, None]
    linear = np.stack([pitch.zmp_norm, roll.zmp_norm])
    metrics = arm_metrics(t_s, trace, x_des, zmp_norm, linear, half, params, steps.dt_s)
    return ArmRun(_frozen(trace.x_m), _frozen(x_des), _frozen(zmp_norm),
                  _frozen(trace.theta_rad), _frozen(trace.tau_nm), _frozen(trace.voltage_v),
                  metrics)
