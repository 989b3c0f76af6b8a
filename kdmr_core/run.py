"""One run: a complete scenario in, LQR designs, responses and metrics out."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core.command import VelocityCommand
from kdmr_core.errors import NumericalError, ParameterError
from kdmr_core.lqr import LqrDesign, design_axis
from kdmr_core.metrics import AxisMetrics, axis_metrics
from kdmr_core.plant import AXES, Axis, PlantParams
from kdmr_core.scenario import Plant, Scenario
from kdmr_core.simulate import AxisResponse, simulate_axis, time_grid

#: Bumped whenever a change alters results, so that stored ids stay honest.
MODEL_VERSION = "1"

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

    def axis(self, axis: Axis) -> AxisRun:
        """The run of ``axis``."""
        return self.pitch if axis == "pitch" else self.roll

    @property
    def t_s(self) -> np.ndarray:
        """Sample times [s]."""
        return self.pitch.response.t_s

    def series(self) -> dict[str, np.ndarray]:
        """Named series: ``t_s`` and ``<axis>.<name>`` for every name in AXIS_SERIES."""
        out = {"t_s": self.t_s}
        for axis in AXES:
            response = self.axis(axis).response
            for name in AXIS_SERIES:
                out[f"{axis}.{name}"] = getattr(response, name)
        return out


def plant_params(plant: Plant) -> PlantParams:
    """The core's plant parameters from the schema's (errors named under ``plant``)."""
    try:
        return PlantParams(**plant.model_dump())
    except ParameterError as exc:
        raise exc.under("plant") from None


def run_scenario(scenario: Scenario) -> RunResult:
    """Design both axes' LQR gains and simulate their closed loops.

    Raises:
        ParameterError: an invalid field, named by its path (e.g. ``pitch.Q``).
        NumericalError: valid fields the numerics cannot handle (a ParameterError too).
    """
    plant = plant_params(scenario.plant)
    t = time_grid(scenario.duration_s, scenario.dt_s)
    runs = {}
    for axis in AXES:
        spec = getattr(scenario, axis)
        design = design_axis(plant, axis, spec.Q, spec.R)
        command = VelocityCommand.from_breakpoints(spec.v_des, field=f"{axis}.v_des")
        with np.errstate(over="ignore", invalid="ignore"):  # reported below, by name
            response = simulate_axis(plant, axis, design, command, t)
        check_finite(response)
        runs[axis] = AxisRun(design, response,
                             axis_metrics(response, command, plant.g_mps2,
                                          plant.half_span_m(axis)))
    return RunResult(scenario, runs["pitch"], runs["roll"])


def check_finite(response: AxisResponse) -> None:
    """Refuse a response with a NaN or an infinity (no JSON can carry it, no plot show it).

    Raises:
        NumericalError: naming the axis, the first series and the instant that overflowed.
    """
    for name in AXIS_SERIES:
        values = getattr(response, name)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise NumericalError(
                response.axis, f"the simulated {name} is not finite from t = "
                               f"{response.t_s[bad[0]]:g} s (overflow): the gains or the "
                               "command are too extreme for this plant")
