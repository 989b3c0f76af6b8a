"""A member: one run of the base scenario with some fields set, reduced to its metrics.

:func:`evaluate_batch` is what a Dask task runs on a worker (it imports only ``kdmr_core``):
a batch of members, metrics only, no series. A member goes through the same request path
as ``POST /api/v1/runs`` (the request form, :func:`~kdmr_core.scenario.resolve`,
:func:`~kdmr_core.run.run_scenario`, the registry's JSON form of the metrics), so its
metrics equal that run's exactly. A member whose run fails physically (bad weights, an
unstabilizable plant, an overflow) is a row with ``status`` ``failed`` and its reason; a
member whose arm loop diverged is ``diverged`` with the arm's status as the reason.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

from kdmr_core.errors import KdmrError
from kdmr_core.metric_catalog import flat_metrics
from kdmr_core.run import result_metrics, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.study.paths import FieldPath, field_path, set_values

#: One member as a task carries it: (index, trial or None, values in path order).
MemberTask = tuple[int, int | None, tuple[float, ...]]


@lru_cache(maxsize=256)
def _path(path: str) -> FieldPath:
    return field_path(path)


def member_request(base_request: dict[str, Any], base: dict[str, Any],
                   paths: Sequence[str], values: Sequence[float]) -> dict[str, Any]:
    """The run request (``POST /api/v1/runs`` body) of one member."""
    return set_values(base_request, base, {_path(p): float(v)
                                           for p, v in zip(paths, values, strict=True)})


def evaluate_member(base_request: dict[str, Any], base: dict[str, Any],
                    paths: Sequence[str], task: MemberTask) -> dict[str, Any]:
    """Run one member; return its row (index, trial, values, status, reason, metrics)."""
    index, trial, values = task
    row: dict[str, Any] = {"index": index, "trial": trial, "values": [float(v) for v in values],
                           "status": "ok", "reason": None, "metrics": {}}
    try:
        request = member_request(base_request, base, paths, values)
        result = run_scenario(resolve(ScenarioIn.model_validate(request)))
    except (KdmrError, ValueError) as exc:  # ParameterError, NumericalError, validation
        row["status"], row["reason"] = "failed", _reason(exc)
        return row
    row["metrics"] = flat_metrics(result_metrics(result))
    status = row["metrics"].get("arm.status", "ok")
    if status != "ok":
        row["status"], row["reason"] = "diverged", status
    return row


def evaluate_batch(base_request: dict[str, Any], base: dict[str, Any],
                   paths: Sequence[str], tasks: Sequence[MemberTask]) -> list[dict[str, Any]]:
    """Run a batch of members in order (one Dask task; amortizes its overhead)."""
    return [evaluate_member(base_request, base, paths, t) for t in tasks]


def warm() -> None:
    """Load what a member needs into this process: the imports and the compiled kernels.

    A worker that has not run a member yet pays for them (numba's cache loads) in its
    first task; the cluster runs this on every worker when it connects, before the
    first study's members arrive.
    """
    run_scenario(resolve(ScenarioIn()))


def _reason(exc: Exception) -> str:
    errors = getattr(exc, "errors", None)
    if callable(errors):  # pydantic's ValidationError: the first problem, by field
        first = errors()[0]
        where = ".".join(str(p) for p in first.get("loc", ()))
        return f"{where}: {first.get('msg', exc)}"
    return str(exc)
