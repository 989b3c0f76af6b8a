"""The arm part of a run: the arm of a payload, the loop's grid, the loop, series, metrics."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from kdmr_core.arm.kernel_loop import model_arrays, simulate_compiled
from kdmr_core.arm.loop import simulate_reference
from kdmr_core.arm.metrics import ARM, ArmContext
from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.params import ArmParams
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.arm.trajectory import NominalMap, arm_inputs
from kdmr_core.arrays import frozen
from kdmr_core.errors import ParameterError
from kdmr_core.floor import floor_of
from kdmr_core.limits import CONTROL_STEPS_MAX
from kdmr_core.plant import Plant
from kdmr_core.registry import MetricValues
from kdmr_core.simulate import AxisResponse


@dataclass(frozen=True)
class Arm:
    """An arm model with what every run of it needs, computed once.

    Attributes:
        model: kinematics and dynamics.
    """

    model: ArmModel

    @cached_property
    def nominal(self) -> NominalMap:
        """The pendulum-to-end-effector map at the nominal posture."""
        return NominalMap.of(self.model)

    @cached_property
    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """The model packed for the compiled loop."""
        return model_arrays(self.model)


@lru_cache(maxsize=16)
def arm_of(params: ArmParams = ArmParams()) -> Arm:  # noqa: B008 - immutable
    """The arm of ``params`` (Table 1, payload, nominal height), built once per value."""
    return Arm(ArmModel.from_params(params))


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


@dataclass(frozen=True)
class ArmRun:
    """The arm's series on the output grid (read-only, channel-major) and its metrics.

    Attributes:
        x_m, x_des_m: (3, m) end-effector position and its desired value in B [m].
        zmp_norm: (2, m) whole-system ZMP over the half spans, pivot plane (docs 8) [-].
        zmp_floor_norm: (2, m) the same on the floor (docs 13) [-].
        theta_rad, tau_nm, voltage_v: (5, m) joints, link-side torques, motor voltages.
        metrics: the ``arm.*`` metrics (:data:`kdmr_core.arm.metrics.ARM`).
    """

    x_m: np.ndarray
    x_des_m: np.ndarray
    zmp_norm: np.ndarray
    theta_rad: np.ndarray
    tau_nm: np.ndarray
    voltage_v: np.ndarray
    metrics: MetricValues
    zmp_floor_norm: np.ndarray


def run_arm(arm: Arm, plant: Plant, settings: ArmScenario, t_s: np.ndarray,
            pitch: AxisResponse, roll: AxisResponse, control: tuple[AxisResponse, AxisResponse],
            compiled: bool = True, axis_plants: tuple[Plant, Plant] | None = None) -> ArmRun:
    """Drive the arm by the axes' motion (``control``: the axes on the loop's grid).

    ``plant`` is the physical one (cart mass, floor, spans); ``axis_plants`` the axis models'
    (pitch, roll) when they are not ``plant`` itself (the inertia-equivalent pendulum).
    """
    dt_out = float(t_s[1] - t_s[0])
    steps = loop_steps(settings.control_rate_hz, dt_out, float(t_s[-1]))
    stride = steps.stride
    inputs = arm_inputs(arm.model, arm.nominal, axis_plants or plant, control[0], control[1],
                        steps.dt_s)
    floor = floor_of(plant)
    if compiled:
        trace = simulate_compiled(arm.model, settings, plant.g_mps2, plant.m_c_kg, inputs,
                                  stride, steps.hold, arm.kernel_arrays, floor)
    else:
        trace = simulate_reference(arm.model, settings, plant.g_mps2, plant.m_c_kg, inputs,
                                   stride, steps.hold, floor)
    half = np.array([plant.half_span_pitch_m, plant.half_span_roll_m])
    x_des = np.ascontiguousarray(inputs.x_d_m[::stride].T)
    zmp_norm = trace.zmp_m / half[:, None]
    zmp_floor_norm = trace.zmp_floor_m / half[:, None]
    linear = np.stack([pitch.zmp_norm, roll.zmp_norm])
    metrics = ARM.compute(ArmContext(t_s, trace, x_des, zmp_norm, linear, half, settings,
                                     steps.dt_s, zmp_floor_norm))
    return ArmRun(frozen(trace.x_m), frozen(x_des), frozen(zmp_norm), frozen(trace.theta_rad),
                  frozen(trace.tau_nm), frozen(trace.voltage_v), metrics, frozen(zmp_floor_norm))
