"""One run: a complete scenario in, LQR designs, responses and metrics out."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kdmr_core.arm import ArmModel
from kdmr_core.arm_run import ArmRun, control_stride, run_arm
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import LqrDesign, design_axis
from kdmr_core.metrics import AxisMetrics, axis_metrics
from kdmr_core.plant import AXES, Axis, PlantParams
from kdmr_core.scenario import Plant, Scenario
from kdmr_core.simulate import AxisResponse, simulate_axis, time_grid

#: Bumped whenever a change alters results, so that stored ids stay honest.
#: 2: the arm in the loop (CCT, whole-system ZMP, motor voltages).
MODEL_VERSION = "2"

#: Series of each axis in a run's output, name suffix -> AxisResponse attribute.
AXIS_SERIES = (
    "v_mps", "v_des_mps", "accel_mps2", "phi_rad", "phi_dot_radps", "f_n", "tau_nm",
    "zmp_m", "zmp_norm",
)


@dataclass(frozen=True)
class AxisRun:
    """Design, response and metrics of one axis."""

    design: LqrDesign
    response: AxisResponse
    metrics: AxisMetrics


@dataclass(frozen=True)
class RunResult:
    """Everything a run produced from its scenario."""

    scenario: Scenario
    pitch: AxisRun
    roll: AxisRun
    arm: ArmRun

    def axis(self, axis: Axis) -> AxisRun:
        """The run of ``axis``."""
        return self.pitch if axis == "pitch" else self.roll

    @property
    def t_s(self) -> np.ndarray:
        """Sample times [s]."""
        return self.pitch.response.t_s

    def series(self) -> dict[str, np.ndarray]:
        """Named series (the contract scripts rely on).

        ``t_s``; ``<axis>.<name>`` for every name in AXIS_SERIES; the arm's ``ee.x_m``,
        ``ee.y_m``, ``ee.z_m`` and ``ee.x_des_m`` ... (end-effector in the platform frame,
        from the shoulder); ``zmp.x_norm``, ``zmp.y_norm`` (whole system); ``q.1_rad`` ..
        ``q.5_rad``; ``tau.1_nm`` .. ``tau.5_nm``; ``motor.1_v`` .. ``motor.5_v``.
        """
        out = {"t_s": self.t_s}
        for axis in AXES:
            response = self.axis(axis).response
            for name in AXIS_SERIES:
                out[f"{axis}.{name}"] = getattr(response, name)
        arm = self.arm
        for i, c in enumerate("xyz"):
            out[f"ee.{c}_m"] = arm.x_m[i]
            out[f"ee.{c}_des_m"] = arm.x_des_m[i]
        out["zmp.x_norm"], out["zmp.y_norm"] = arm.zmp_norm[0], arm.zmp_norm[1]
        for j in range(5):
            out[f"q.{j + 1}_rad"] = arm.theta_rad[j]
            out[f"tau.{j + 1}_nm"] = arm.tau_nm[j]
            out[f"motor.{j + 1}_v"] = arm.voltage_v[j]
        return out


def plant_params(plant: Plant) -> PlantParams:
    """The core's plant parameters from the schema's (errors named under ``plant``)."""
    try:
        return PlantParams(**plant.model_dump())
    except ParameterError as exc:
        raise exc.under("plant") from None


@lru_cache(maxsize=1)
def arm_model() -> ArmModel:
    """The arm of Table 1 in the layout of docs/model.md (built once)."""
    return ArmModel.from_params()


def run_scenario(scenario: Scenario, compiled: bool = True) -> RunResult:
    """Design both axes' LQR gains, simulate their closed loops and the arm driven by them.

    Args:
        scenario: a complete scenario.
        compiled: run the arm loop through the numba kernel (else the numpy reference).

    Raises:
        ParameterError: an invalid field, named by its path (e.g. ``pitch.Q``).
    """
    plant = plant_params(scenario.plant)
    t = time_grid(scenario.duration_s, scenario.dt_s)
    stride = control_stride(scenario.arm.control_rate_hz, scenario.dt_s)
    t_control = t if stride == 1 else time_grid(scenario.duration_s, scenario.dt_s / stride)
    runs, on_control_grid = {}, {}
    for axis in AXES:
        spec = getattr(scenario, axis)
        design = design_axis(plant, axis, spec.Q, spec.R)
        command = VelocityCommand.from_breakpoints(spec.v_des, field=f"{axis}.v_des")
        response = simulate_axis(plant, axis, design, command, t)
        runs[axis] = AxisRun(design, response,
                             axis_metrics(response, command, plant.g_mps2,
                                          plant.half_span_m(axis)))
        on_control_grid[axis] = (response if stride == 1 else
                                 simulate_axis(plant, axis, design, command, t_control))
    arm = run_arm(arm_model(), plant, scenario.arm, t, runs["pitch"].response,
                  runs["roll"].response, (on_control_grid["pitch"], on_control_grid["roll"]),
                  compiled=compiled)
    return RunResult(scenario, runs["pitch"], runs["roll"], arm)
