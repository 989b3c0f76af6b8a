"""A member: one run of the base scenario with some fields set, reduced to its metrics.

:func:`evaluate_packed` is what a Dask task runs on a worker (it imports only
``kdmr_core``): a batch of members, metrics only, no series, its rows pickled. A member
goes through the same request path as ``POST /api/v1/runs`` (the request form,
:func:`~kdmr_core.scenario.resolve`, :func:`~kdmr_core.run.run_scenario`, the registry's
JSON form of the metrics), so its metrics equal that run's exactly. A member with
uncertain values runs the nominal robot's gains by default (``gains: nominal``: each axis'
``K`` in its request, docs/model.md, 21). A member whose run fails physically (bad
weights, an unstabilizable plant, an overflow) is a row with ``status`` ``failed`` and its
reason; a member whose arm loop diverged, or whose axis loop stopped early (the pendulum
fell under clipped inputs), is ``diverged`` with each such loop's status as the reason.
"""

from __future__ import annotations

import json
import pickle
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

from kdmr_core.axis_run import axis_design
from kdmr_core.errors import KdmrError
from kdmr_core.metric_catalog import flat_metrics
from kdmr_core.pendulum_equivalent import axis_plant
from kdmr_core.plant import AXES
from kdmr_core.run import result_metrics, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.study.paths import FieldPath, field_path, set_values

#: One member as a task carries it: (index, trial or None, values in path order).
MemberTask = tuple[int, int | None, tuple[float, ...]]


@lru_cache(maxsize=256)
def _path(path: str) -> FieldPath:
    return field_path(path)


def member_request(base_request: dict[str, Any], base: dict[str, Any],
                   paths: Sequence[str], values: Sequence[float],
                   nominal_from: int | None = None) -> dict[str, Any]:
    """The run request (``POST /api/v1/runs`` body) of one member.

    With ``nominal_from`` (:attr:`~kdmr_core.study.spec.StudyPlan.nominal_from`), the values
    from there on are uncertain and the member runs the nominal gains: each axis' ``K`` is
    the design of the member's nominal robot, the base with the values before it
    (:func:`nominal_gains`).

    Raises:
        ParameterError: an index past the end of an array; the nominal design's refusal.
    """
    request = set_values(base_request, base, {_path(p): float(v)
                                              for p, v in zip(paths, values, strict=True)})
    if nominal_from is None or nominal_from >= len(paths):
        return request
    gains = nominal_gains(base_request, base, paths[:nominal_from], values[:nominal_from])
    for axis, K in gains.items():
        request.setdefault(axis, {})["K"] = [list(row) for row in K]
    return request


def nominal_gains(base_request: dict[str, Any], base: dict[str, Any],
                  paths: Sequence[str], values: Sequence[float]) -> dict[str, Any]:
    """Each axis' gain on the nominal robot: the base with these design values set.

    The gain the axis would run there (:func:`kdmr_core.axis_run.axis_design`: the LQR of
    its Q, R on its model's plant, or the base's own given ``K``), kept by value: a
    robustness study designs once, a robust tune once per candidate.
    """
    key = json.dumps([base_request, base, list(paths), [float(v) for v in values]],
                     sort_keys=True)
    return {axis: K for axis, K in _nominal_gains(key)}


@lru_cache(maxsize=256)
def _nominal_gains(key: str) -> tuple[tuple[str, tuple[tuple[float, ...], ...]], ...]:
    base_request, base, paths, values = json.loads(key)
    scenario = resolve(ScenarioIn.model_validate(member_request(base_request, base, paths,
                                                                values)))
    out = []
    for axis in AXES:
        model = axis_plant(scenario.plant, axis, scenario.arm.arm_params)
        K = axis_design(model, axis, getattr(scenario, axis)).K
        out.append((axis, tuple(tuple(float(k) for k in row) for row in K)))
    return tuple(out)


def evaluate_member(base_request: dict[str, Any], base: dict[str, Any],
                    paths: Sequence[str], task: MemberTask,
                    nominal_from: int | None = None) -> dict[str, Any]:
    """Run one member; return its row (index, trial, values, status, reason, metrics)."""
    index, trial, values = task
    row: dict[str, Any] = {"index": index, "trial": trial, "values": [float(v) for v in values],
                           "status": "ok", "reason": None, "metrics": {}}
    try:
        request = member_request(base_request, base, paths, values, nominal_from)
        result = run_scenario(resolve(ScenarioIn.model_validate(request)))
    except (KdmrError, ValueError) as exc:  # ParameterError, NumericalError, validation
        row["status"], row["reason"] = "failed", _reason(exc)
        return row
    row["metrics"] = flat_metrics(result_metrics(result))
    stopped = [f"{part}: {row['metrics'][f'{part}.status']}" for part in ("arm", *AXES)
               if row["metrics"].get(f"{part}.status", "ok") != "ok"]
    if stopped:  # a loop that stopped early holds its last sample: no full run
        row["status"], row["reason"] = "diverged", "; ".join(stopped)
    return row


def evaluate_batch(base_request: dict[str, Any], base: dict[str, Any],
                   paths: Sequence[str], tasks: Sequence[MemberTask],
                   nominal_from: int | None = None) -> list[dict[str, Any]]:
    """Run a batch of members in order (one Dask task; amortizes its overhead)."""
    return [evaluate_member(base_request, base, paths, t, nominal_from) for t in tasks]


def evaluate_packed(base_request: dict[str, Any], base: dict[str, Any],
                    paths: Sequence[str], tasks: Sequence[MemberTask],
                    nominal_from: int | None = None) -> bytes:
    """:func:`evaluate_batch`'s rows, pickled: what a study's Dask task returns.

    Dask serializes a task's result on the worker and relays it to the client through
    the scheduler; a list of row dicts (~1,600 Python objects for 36 members) cost the
    worker ~4 ms and the server ~1.5 ms of CPU more a task than the same rows as one
    ``bytes``: 1.2 points of a 1,000-member study's overhead (README, Performance).
    Pickling them here takes ~2 us a member. :func:`unpack_rows` is the inverse.
    """
    rows = evaluate_batch(base_request, base, paths, tasks, nominal_from)
    return pickle.dumps(rows, protocol=pickle.HIGHEST_PROTOCOL)


def unpack_rows(packed: bytes) -> list[dict[str, Any]]:
    """The rows of :func:`evaluate_packed` (data from the study's own workers)."""
    rows: list[dict[str, Any]] = pickle.loads(packed)  # as trusted as any Dask result
    return rows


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
