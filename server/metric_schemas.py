"""Response models of the metrics, made from the metric registry (never written by hand).

Each registry group becomes one model whose fields are its metrics, in declaration order,
with the unit and the description the registry gives; so a new metric appears in the schema,
in /docs and in every response by being declared once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, ConfigDict, Field, create_model

from kdmr_core.arm.metrics import ARM
from kdmr_core.metrics import AXIS
from kdmr_core.registry import MetricGroup

#: Metrics declared after model version 2's first runs were stored: older stored runs lack
#: them, so the schema lets them be absent (null) there.
ADDED_SINCE_FIRST_RUNS = frozenset({"rise_time_s", "peak_time_s", "settling_band"})
#: Metrics of model version 3 (the real machine's limits, docs/model.md 13-16), by group: runs
#: stored by an older version lack them.
ADDED_IN_MODEL_3 = {
    "axis": frozenset({"zmp_floor_peak_norm", "zmp_floor_margin_min_norm",
                       "zmp_floor_margin_min_m", "traction_ratio_peak", "slip", "slip_time_s",
                       "slip_start_s", "saturated_time_s", "saturated_time_f_s",
                       "saturated_time_tau_s", "status", "nonlinear_zmp_deviation",
                       "nonlinear_status"}),
    "arm": frozenset({"zmp_floor_peak_x_norm", "zmp_floor_peak_y_norm",
                      "zmp_floor_margin_min_norm", "zmp_floor_margin_min_m"}),
}


def _describe(m: Any) -> str:
    better = f"; {m.better} is better" if m.better else ""
    return f"{m.description} [{m.unit}]{better}"


def group_model(group: MetricGroup[Any], name: str) -> type[BaseModel]:
    """The response model of one metric group."""
    fields: dict[str, Any] = {}
    added = ADDED_IN_MODEL_3.get(group.name, frozenset())
    for m in group.metrics():
        if m.key in ADDED_SINCE_FIRST_RUNS or m.key in added:
            fields[m.key] = (m.annotation | None, Field(default=None,
                                                        description=_describe(m)))
        else:
            fields[m.key] = (m.annotation, Field(description=_describe(m)))
    return create_model(name, __config__=ConfigDict(extra="allow"), __doc__=group.title,
                        __module__=__name__, **fields)


if TYPE_CHECKING:
    from pydantic import BaseModel as ArmMetricsOut
    from pydantic import BaseModel as AxisMetricsOut
else:
    AxisMetricsOut = group_model(AXIS, "AxisMetricsOut")
    ArmMetricsOut = group_model(ARM, "ArmMetricsOut")


class RunMetricsOut(BaseModel):
    """Metrics of both axes and of the arm, by the registry's dotted names."""

    pitch: AxisMetricsOut = Field(description="pitch (forward, x) axis")
    roll: AxisMetricsOut = Field(description="roll (sideways, y) axis")
    arm: ArmMetricsOut = Field(description="the arm in the loop (CCT, whole-system ZMP, "
                                           "motor voltages)")
