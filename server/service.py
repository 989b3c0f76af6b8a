"""The one service function behind the REST API and the dashboard.

``TunerService.run`` turns a scenario request into a result; the ``/api/v1/runs`` route and
the dashboard's slider callback both call it, so they cannot disagree.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

from kdmr_core.lqr import LqrDesign, design_axis
from kdmr_core.plant import Axis, linear_model
from kdmr_core.run import MODEL_VERSION, RunResult, arm_model, plant_params, run_scenario
from kdmr_core.scenario import PRESETS, AxisIn, ScenarioIn, default_scenario, resolve, run_id
from kdmr_core.urdf import robot_urdf
from server.schemas import LqrRequest


def _complex_pairs(values: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in np.sort_complex(np.asarray(values))]


def lqr_payload(axis: Axis, design: LqrDesign, A: np.ndarray, B: np.ndarray,
                Q: object, R: object, plant: dict[str, float]) -> dict[str, Any]:
    """The JSON body of one design (see ``LqrResponse``)."""
    return {
        "axis": axis,
        "K": design.K.tolist(),
        "S": design.S.tolist(),
        "Q": np.asarray(Q, dtype=float).tolist(),
        "R": np.asarray(R, dtype=float).tolist(),
        "closed_loop_poles": _complex_pairs(design.closed_loop_poles),
        "zeros": _complex_pairs(design.zeros),
        "A": A.tolist(),
        "B": B.tolist(),
        "plant": plant,
    }


class TunerService:
    """Runs scenarios and designs gains; holds no per-request state."""

    model_version = MODEL_VERSION

    def run(self, request: ScenarioIn) -> tuple[str, RunResult]:
        """Resolve ``request``, run it, and return its id with the result."""
        scenario = resolve(request)
        return run_id(scenario, MODEL_VERSION), run_scenario(scenario)

    def run_payload(self, request: ScenarioIn) -> dict[str, Any]:
        """``run`` as the JSON body of ``POST /api/v1/runs``."""
        rid, result = self.run(request)
        return self.result_payload(rid, result)

    def result_payload(self, rid: str, result: RunResult) -> dict[str, Any]:
        """The JSON body of a run (see ``RunResponse``)."""
        scenario = result.scenario
        plant = scenario.plant.model_dump()
        params = plant_params(scenario.plant)
        lqr, metrics = {}, {}
        for axis in ("pitch", "roll"):
            spec, run = getattr(scenario, axis), result.axis(axis)
            A, B = linear_model(params, axis)
            lqr[axis] = lqr_payload(axis, run.design, A, B, spec.Q, spec.R, plant)
            metrics[axis] = asdict(run.metrics)
        metrics["arm"] = asdict(result.arm.metrics)
        return {
            "id": rid,
            "model_version": MODEL_VERSION,
            "scenario": scenario.model_dump(mode="json"),
            "lqr": lqr,
            "metrics": metrics,
            "series": {name: values.tolist() for name, values in result.series().items()},
        }

    def design(self, request: LqrRequest) -> dict[str, Any]:
        """An LQR design of one axis; missing weights and plant fields take the defaults."""
        axis_in = AxisIn(Q=request.Q, R=request.R)
        scenario = resolve(ScenarioIn(preset=request.preset, plant=request.plant,
                                      **{request.axis: axis_in}))  # type: ignore[arg-type]
        spec = getattr(scenario, request.axis)
        params = plant_params(scenario.plant)
        design = design_axis(params, request.axis, spec.Q, spec.R, prefix="")
        A, B = linear_model(params, request.axis)
        return lqr_payload(request.axis, design, A, B, spec.Q, spec.R,
                           scenario.plant.model_dump())

    @staticmethod
    def robot_urdf() -> str:
        """The URDF of KDMR-1 from the model's own parameters (default plant's m_c)."""
        return robot_urdf(arm_model(), default_scenario().plant.m_c_kg)

    def warm_up(self) -> None:
        """Pay the one-off costs before the first request.

        That is the m_c calibration and loading (on a cold cache: compiling) the numba kernels
        with a short run.
        """
        self.defaults()
        self.run(ScenarioIn(duration_s=0.01))

    @staticmethod
    def presets() -> list[dict[str, Any]]:
        """Every preset with its description and the fields it sets."""
        return [{"name": n, "description": d, "fields": f} for n, (d, f) in PRESETS.items()]

    @staticmethod
    def defaults() -> dict[str, Any]:
        """The full default scenario."""
        return default_scenario().model_dump(mode="json")
