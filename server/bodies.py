"""Response bodies from results and stored runs, as the response models (server/schemas.py).

A run is stored as JSON parts (scenario, designs, metrics) and series; :func:`result_parts`
makes those parts from a fresh result, and :func:`run_body` turns a stored run back into the
body of ``POST /api/v1/runs`` and ``GET /api/v1/runs/{id}``. Both paths meet in the stored
parts, so a run's body is the same however it is read.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import pickle
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from kdmr_core import limits
from kdmr_core.design_insight import design_step, kept_axis_insight
from kdmr_core.errors import ParameterError
from kdmr_core.kept import KeptByValue
from kdmr_core.lqr import LqrDesign
from kdmr_core.metric_catalog import METRIC_GROUPS, flat_metrics
from kdmr_core.plant import AXES, Axis, Plant, linear_model
from kdmr_core.run import RunResult, result_metrics
from kdmr_core.scenario import AxisScenario
from server.insight_bodies import complex_pairs, insight_fields
from server.schemas import LqrResponse, RunResponse, RunSummary
from server.store import RunMeta, StoredRun
from server.store import RunSummary as StoredSummary

#: Bounds of ``output_hz`` [Hz]: below the minimum every run is one sample anyway; above the
#: maximum no run has samples (1 / the smallest dt_s).
OUTPUT_HZ_MIN = 1e-3
OUTPUT_HZ_MAX = 1.0 / limits.DT_MIN_S


def decimation_stride(dt_s: float, output_hz: float | None) -> int:
    """The smallest stride k whose rate 1 / (k dt_s) does not exceed ``output_hz``.

    Args:
        dt_s: sample time of the full-rate series [s].
        output_hz: the most samples per second wanted [Hz]; None for the full rate.

    Returns:
        k >= 1: keep every k-th sample (samples, not averages).

    Raises:
        ParameterError: ``output_hz`` outside [OUTPUT_HZ_MIN, OUTPUT_HZ_MAX].
    """
    if output_hz is None:
        return 1
    if not OUTPUT_HZ_MIN <= output_hz <= OUTPUT_HZ_MAX:
        raise ParameterError("output_hz", f"must be in [{OUTPUT_HZ_MIN:g}, "
                                          f"{OUTPUT_HZ_MAX:g}] Hz, got {output_hz!r}")
    return max(1, math.ceil((1.0 / dt_s) / output_hz - 1e-9))


def lqr_body(axis: Axis, design: LqrDesign, plant: Plant, spec: AxisScenario,
             prefix: str | None = None) -> LqrResponse:
    """The body of one axis' design (``POST /api/v1/lqr``, a run's ``lqr`` block).

    ``spec`` gives the weights, the controller's rate (for the discrete gain) and the
    settling band (for the design's step); errors name its fields under ``prefix`` (default
    the axis).

    Raises:
        ParameterError: no stabilizing discrete gain at the rate (also NumericalError).
    """
    A, B = linear_model(plant, axis)
    insight = kept_axis_insight(plant, axis, design, spec.Q, spec.R, spec.control_period_s,
                           prefix=prefix)
    step = design_step(plant, axis, design, spec.settling_band)
    return LqrResponse(
        axis=axis, K=design.K.tolist(), S=design.S.tolist(),
        Q=np.asarray(spec.Q, dtype=float).tolist(), R=np.asarray(spec.R, dtype=float).tolist(),
        closed_loop_poles=complex_pairs(design.closed_loop_poles),
        zeros=complex_pairs(design.zeros), A=A.tolist(), B=B.tolist(), plant=plant,
        **insight_fields(insight, step))


#: Most design bodies kept by value (:func:`lqr_json`), each a few kB.
LQR_BODIES_KEPT = 256
_lqr_kept: KeptByValue[bytes] = KeptByValue(LQR_BODIES_KEPT)


def lqr_json(axis: Axis, design: LqrDesign, plant: Plant, spec: AxisScenario) -> dict[str, Any]:
    """``lqr_body(axis, design, plant, spec).model_dump(mode="json")``, kept by value.

    The body (its insight: margins, Bode data, the discrete gain: most of its cost) is a
    function of the axis, its plant, Q, R, the control period, the settling band and the
    given gain if any (the design follows from them), so runs that change only the command,
    the arm or the duration build it once. A fresh copy each call (callers own it).
    """
    key = (axis, plant, np.asarray(spec.Q, dtype=float).tobytes(),
           np.asarray(spec.R, dtype=float).tobytes(), spec.control_period_s,
           spec.settling_band, None if spec.K is None else design.K.tobytes())
    kept = _lqr_kept.get(key, lambda: pickle.dumps(
        lqr_body(axis, design, plant, spec).model_dump(mode="json")))
    body: dict[str, Any] = pickle.loads(kept)  # noqa: S301 - our own bytes, never input
    return body


def result_parts(result: RunResult) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any],
                                             dict[str, np.ndarray]]:
    """A result as the parts a run is stored as: scenario, designs, metrics, series (JSON)."""
    scenario = result.scenario
    lqr = {axis: lqr_json(axis, result.axis(axis).design, result.axis(axis).plant,
                          getattr(scenario, axis)) for axis in AXES}
    return scenario.model_dump(mode="json"), {"lqr": lqr}, result_metrics(result), result.series()


def run_body(run: StoredRun, share_url: str, output_hz: float | None = None,
             read_only_url: str | None = None) -> RunResponse:
    """The body of a stored run, its series decimated to at most ``output_hz``."""
    dt_s = float(run.scenario["dt_s"])
    stride = decimation_stride(dt_s, output_hz)
    return RunResponse.model_validate({
        "id": run.id, **record_fields(run.meta), "share_url": share_url,
        "read_only_url": read_only_url,
        "created_at": run.created_at,
        "model_version": run.model_version, "scenario": run.scenario,
        "lqr": run.designs["lqr"], "metrics": run.metrics, "series_stride": stride,
        "series_hz": 1.0 / (dt_s * stride),
        "series": {name: values[::stride] for name, values in run.series.items()}})


def summary_body(run: StoredSummary, share_url: str) -> RunSummary:
    """A run in a listing: the registry's key metrics of every group it has."""
    metrics: dict[str, dict[str, Any]] = {}
    for group in METRIC_GROUPS:
        for prefix in group.prefixes:
            values = run.metrics.get(prefix)
            if isinstance(values, dict):
                keys = {m.key: values[m.key] for m in group.metrics(prefix)
                        if m.key_metric and m.key in values}
                if keys:
                    metrics[prefix] = keys
    return RunSummary(id=run.id, **record_fields(run.meta), share_url=share_url,
                      created_at=run.created_at, model_version=run.model_version,
                      preset=run.preset, metrics=metrics)


def record_fields(meta: RunMeta) -> dict[str, Any]:
    """A run's metadata as the fields of its body and its listing item."""
    return {"name": meta.name, "notes": meta.notes, "tags": list(meta.tags),
            "updated_at": meta.updated_at}


def csv_cell(value: Any) -> str:
    """One CSV cell: floats at ``repr`` precision, flags as true/false, null as empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def metrics_csv(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """A run's scalar metrics as CSV: a header of registry names, one row of values."""
    values = flat_metrics(metrics)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\r\n")
    writer.writerow(values)
    writer.writerow(csv_cell(v) for v in values.values())
    return buffer.getvalue()


def csv_chunks(series: Mapping[str, np.ndarray], rows_per_chunk: int = 2000) -> Iterator[str]:
    """The series as CSV text, in chunks: a header row of names, one row per sample.

    Numbers are written with ``repr`` precision, so parsing them gives the floats back
    exactly; a series shorter than the others leaves its cells empty.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\r\n")
    writer.writerow(series)
    columns = [values.tolist() for values in series.values()]
    rows = itertools.zip_longest(*columns, fillvalue="")
    while True:
        writer.writerows(itertools.islice(rows, rows_per_chunk))
        text = buffer.getvalue()
        if not text:
            return
        yield text
        buffer.seek(0)
        buffer.truncate()
