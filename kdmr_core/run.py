"""One run: a complete scenario in, LQR designs, responses and metrics out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.run import ArmRun, arm_of, loop_steps, run_arm
from kdmr_core.axis_run import AXIS_SERIES, AxisRun, check_finite, every, run_axis
from kdmr_core.errors import NumericalError
from kdmr_core.plant import AXES, Axis
from kdmr_core.scenario import Scenario
from kdmr_core.simulate import time_grid

#: Bumped whenever a change alters results, so that stored ids stay honest.
#: 2: the arm in the loop (CCT, whole-system ZMP, motor voltages).
#: (The payload fields, arm.payload_kg and arm.payload_offset_m, left results at their
#: defaults unchanged and are left out of the id at their defaults.)
#: 3: the real machine's limits (docs/model.md 13-16, 18): the floor 0.28 m below the pivot by
#: default, tip-over read on the floor, traction, clipped inputs, the nonlinear pendulum.
MODEL_VERSION = "3"

__all__ = ["AXIS_SERIES", "MODEL_VERSION", "AxisRun", "RunResult", "arm_model", "check_finite",
           "check_finite_arm", "every", "result_metrics", "run_scenario"]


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

        ``t_s``; ``<axis>.<name>`` for every name in AXIS_SERIES, ``<axis>.zmp_floor_norm``,
        ``<axis>.traction_ratio`` and, when the axis runs the nonlinear pendulum,
        ``<axis>.nonlinear.<name>`` (:data:`kdmr_core.axis_run.NONLINEAR_SERIES`); the arm's
        ``ee.x_m``, ``ee.y_m``, ``ee.z_m`` and ``ee.x_des_m`` ... (end-effector in the platform
        frame, from the shoulder); ``zmp.x_norm``, ``zmp.y_norm`` (whole system, pivot plane),
        ``zmp.x_floor_norm``, ``zmp.y_floor_norm`` (on the floor); ``q.1_rad`` .. ``q.5_rad``;
        ``tau.1_nm`` .. ``tau.5_nm``; ``motor.1_v`` .. ``motor.5_v``.
        """
        out = {"t_s": self.t_s}
        for axis in AXES:
            out.update(self.axis(axis).series(axis))
        arm = self.arm
        for i, c in enumerate("xyz"):
            out[f"ee.{c}_m"] = arm.x_m[i]
            out[f"ee.{c}_des_m"] = arm.x_des_m[i]
        out["zmp.x_norm"], out["zmp.y_norm"] = arm.zmp_norm[0], arm.zmp_norm[1]
        out["zmp.x_floor_norm"] = arm.zmp_floor_norm[0]
        out["zmp.y_floor_norm"] = arm.zmp_floor_norm[1]
        for j in range(5):
            out[f"q.{j + 1}_rad"] = arm.theta_rad[j]
            out[f"tau.{j + 1}_nm"] = arm.tau_nm[j]
            out[f"motor.{j + 1}_v"] = arm.voltage_v[j]
        return out


def arm_model() -> ArmModel:
    """The arm of Table 1 in the layout of docs/model.md (built once)."""
    return arm_of().model


def run_scenario(scenario: Scenario, compiled: bool = True) -> RunResult:
    """Design both axes' LQR gains, simulate their closed loops and the arm driven by them.

    Each axis is :func:`kdmr_core.axis_run.run_axis`: the exact linear loop when its inputs
    are unlimited (today's path, bit for bit), the compiled clipped loop when they are not,
    the floor ZMP and traction, and the nonlinear pendulum beside it when asked for. When the
    arm's loop runs faster than the output rate, each axis is simulated once on the loop's
    finer grid and the output takes every ``stride``-th sample of it.

    Args:
        scenario: a complete scenario.
        compiled: run the arm loop through the numba kernel (else the numpy reference).

    Raises:
        ParameterError: an invalid field, named by its path (e.g. ``pitch.Q``).
        NumericalError: valid fields the numerics cannot handle (a ParameterError too).
    """
    plant = scenario.plant
    t = time_grid(scenario.duration_s, scenario.dt_s)
    stride = loop_steps(scenario.arm.control_rate_hz, scenario.dt_s, scenario.duration_s).stride
    t_loop = t if stride == 1 else time_grid(scenario.duration_s, scenario.dt_s / stride)
    runs, on_loop_grid = {}, {}
    for axis in AXES:
        runs[axis], on_loop_grid[axis] = run_axis(plant, axis, getattr(scenario, axis), t,
                                                  t_loop, stride, scenario.arm.arm_params)
    models = (runs["pitch"].plant, runs["roll"].plant)
    arm = run_arm(arm_of(scenario.arm.arm_params), plant, scenario.arm, t,
                  runs["pitch"].response,
                  runs["roll"].response, (on_loop_grid["pitch"], on_loop_grid["roll"]),
                  compiled=compiled, axis_plants=None if plant.pendulum == "point_mass"
                  else models)
    check_finite_arm(arm)
    return RunResult(scenario, runs["pitch"], runs["roll"], arm)


def result_metrics(result: RunResult) -> dict[str, dict[str, Any]]:
    """A run's metrics in their JSON form by group (``pitch``, ``roll``, ``arm``).

    What a stored run and a study member carry, so the two are equal.
    """
    metrics: dict[str, dict[str, Any]] = {axis: result.axis(axis).metrics.as_json()
                                           for axis in AXES}
    metrics["arm"] = result.arm.metrics.as_json()
    return metrics


def check_finite_arm(arm: ArmRun) -> None:
    """Refuse arm series with a NaN or an infinity.

    The loop stops at the first non-finite or runaway state and holds the last good sample,
    so this only fires if a desired trajectory itself overflowed.

    Raises:
        NumericalError: naming ``arm`` and the series.
    """
    for name in ("x_m", "x_des_m", "zmp_norm", "zmp_floor_norm", "theta_rad", "tau_nm",
                 "voltage_v"):
        if not np.all(np.isfinite(getattr(arm, name))):
            raise NumericalError("arm", f"the arm's {name} is not finite: the pendulum motion "
                                        "is too extreme to map to the end-effector")
