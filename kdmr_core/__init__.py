"""KDMR Tuner's numerical core: plant models, LQR, simulation, the arm, metrics. No I/O, no web.

The names below are its public API, used by the server, the dashboard and scripts; see
docs/architecture.md for where each concept lives.
"""

from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.command import VelocityCommand
from kdmr_core.defaults import default_plant
from kdmr_core.errors import KdmrError, NumericalError, ParameterError
from kdmr_core.lqr import LqrDesign, design_axis, design_lqr
from kdmr_core.metric_catalog import (
    METRIC_GROUPS,
    all_metrics,
    flat_metrics,
    metric,
    scalar_metrics,
)
from kdmr_core.plant import AXES, Axis, Plant, linear_model, nonlinear_derivative
from kdmr_core.presets import PRESETS
from kdmr_core.registry import Metric, MetricGroup, MetricValues, TableRow, Verdict, table_rows
from kdmr_core.run import MODEL_VERSION, RunResult, arm_model, run_scenario
from kdmr_core.scenario import (
    ArmIn,
    AxisIn,
    AxisScenario,
    PlantIn,
    Scenario,
    ScenarioIn,
    default_scenario,
    resolve,
    run_id,
)
from kdmr_core.simulate import AxisResponse, simulate_axis, time_grid
from kdmr_core.urdf import robot_urdf

__all__ = [
    "AXES", "METRIC_GROUPS", "MODEL_VERSION", "PRESETS", "ArmIn", "ArmModel", "ArmScenario",
    "Axis", "AxisIn", "AxisResponse", "AxisScenario", "KdmrError", "LqrDesign", "Metric",
    "MetricGroup", "MetricValues", "NumericalError", "ParameterError", "Plant", "PlantIn",
    "RunResult", "Scenario", "ScenarioIn", "TableRow", "VelocityCommand", "Verdict", "all_metrics",
    "arm_model", "default_plant", "default_scenario", "design_axis", "design_lqr", "flat_metrics",
    "linear_model", "metric", "nonlinear_derivative", "resolve", "robot_urdf", "run_id",
    "run_scenario", "scalar_metrics", "simulate_axis", "table_rows", "time_grid",
]
