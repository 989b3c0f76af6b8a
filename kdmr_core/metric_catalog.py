"""Every metric of a run by its dotted name: the registry's groups, looked up and flattened.

The response schema, the tables (CLI, dashboard, share page), the run listing and the studies
read metrics through here, so they all see the same names, units and verdicts.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Any

from kdmr_core.arm.metrics import ARM
from kdmr_core.errors import ParameterError
from kdmr_core.metrics import AXIS
from kdmr_core.registry import Metric, MetricGroup

#: The metric groups of a run, in the order results list them.
METRIC_GROUPS: tuple[MetricGroup[Any], ...] = (AXIS, ARM)


@cache
def all_metrics() -> tuple[Metric[Any], ...]:
    """Every metric of a run, dotted names ``pitch.*``, ``roll.*``, ``arm.*``, in order."""
    return tuple(m for g in METRIC_GROUPS for p in g.prefixes for m in g.metrics(p))


@cache
def _by_name() -> dict[str, Metric[Any]]:
    return {m.name: m for m in all_metrics()}


def metric(name: str, field: str = "metric") -> Metric[Any]:
    """The metric called ``name`` (e.g. ``pitch.settling_time_s``).

    Raises:
        ParameterError: no metric has that name (named ``field``; the message lists them).
    """
    found = _by_name().get(name)
    if found is None:
        raise ParameterError(field, f"unknown metric {name!r}; one of "
                                    f"{', '.join(m.name for m in scalar_metrics())}")
    return found


@cache
def scalar_metrics() -> tuple[Metric[Any], ...]:
    """The metrics that are one number, flag or text (study columns, checks)."""
    return tuple(m for m in all_metrics() if m.scalar)


def flat_metrics(metrics: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Scalar metrics of a run by dotted name, from its ``{group: {key: value}}`` form."""
    return {m.name: metrics[m.prefix][m.key] for m in scalar_metrics()
            if m.prefix in metrics and m.key in metrics[m.prefix]}
