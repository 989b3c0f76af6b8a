"""The one service behind the REST API and the dashboard.

``TunerService.run`` turns a scenario request into a result; ``create_run`` also stores it in
the run store (or returns the stored run with the same id). The ``/api/v1/runs`` routes and
the dashboard both call them, so they cannot disagree.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import re
from collections.abc import Iterator, Mapping
from dataclasses import asdict
from datetime import UTC, datetime
from typing import Any

import numpy as np

from kdmr_core import limits
from kdmr_core.errors import KdmrError, ParameterError
from kdmr_core.lqr import LqrDesign, design_axis
from kdmr_core.plant import Axis, linear_model
from kdmr_core.run import MODEL_VERSION, RunResult, arm_model, plant_params, run_scenario
from kdmr_core.scenario import (
    PRESETS,
    RUN_ID_PATTERN,
    AxisIn,
    Scenario,
    ScenarioIn,
    default_scenario,
    resolve,
    run_id,
)
from kdmr_core.urdf import robot_urdf
from server.admission import Admission, cores
from server.scenario_files import scenario_yaml
from server.schemas import LqrRequest
from server.store import RunNotFoundError, RunStore, RunSummary, StoredRun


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


#: Metrics a run listing shows of each group (those a group has; the rest are left out):
#: the axes' step response and ZMP, the arm's X tracking, whole-system ZMP and peak voltage.
KEY_METRICS = ("peak_accel_g", "undershoot_mps", "overshoot_pct", "settling_time_s",
               "zmp_peak_norm", "ee_error_peak_x_m", "zmp_peak_x_norm", "zmp_peak_y_norm",
               "voltage_peak_v", "tipover")


def _iso(moment: datetime) -> str:
    """ISO 8601 in UTC with a Z, as pydantic writes it (so POST, GET and listings agree)."""
    return moment.astimezone(UTC).isoformat(timespec="microseconds").replace("+00:00", "Z")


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


def result_parts(result: RunResult) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any],
                                             dict[str, np.ndarray]]:
    """A result as JSON-ready parts: scenario, designs, metrics (axes and arm), series."""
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
    return scenario.model_dump(mode="json"), {"lqr": lqr}, metrics, result.series()


class TunerService:
    """Runs scenarios, stores them and designs gains; holds no per-request state.

    Args:
        store: where runs are kept (built by the composition root); None for a service
            that only runs and designs (``kdmr lqr``).
        public_url: base of share links, e.g. ``http://127.0.0.1:8000`` (no trailing /).
        admission: the gate every simulation passes; default one slot a core, 4 waiting.
    """

    model_version = MODEL_VERSION

    def __init__(self, store: RunStore | None, public_url: str,
                 admission: Admission | None = None) -> None:
        self.store = store
        self.public_url = public_url.rstrip("/")
        self.admission = admission or Admission(cores(), 4)

    @property
    def runs(self) -> RunStore:
        """The run store (a service built without one can run and design, not store)."""
        if self.store is None:
            raise KdmrError("this service has no run store")
        return self.store

    def run(self, request: ScenarioIn) -> tuple[str, RunResult]:
        """Resolve ``request``, run it, and return its id with the result (stores nothing).

        Waits for a simulation slot however long it takes (the dashboard calls this with at
        most one request of a client in flight).
        """
        scenario = resolve(request)
        with self.admission.slot(bounded=False):
            return run_id(scenario, MODEL_VERSION), run_scenario(scenario)

    def create_run(self, request: ScenarioIn, bounded: bool = True) -> StoredRun:
        """Resolve ``request`` and return its stored run, running and storing it if new.

        The id is content-addressed, so a stored run with the same id is the same run; it is
        returned as stored (first ``created_at`` and preset label) without running again.
        A new run waits for a simulation slot (see :class:`~server.admission.Admission`).

        Raises:
            ParameterError: a field broke a rule (also NumericalError).
            ServerBusyError: ``bounded`` and every slot and queue place is taken.
            StoreError: the store cannot be written (read-only, disk full) or read.
        """
        scenario = resolve(request)
        rid = run_id(scenario, MODEL_VERSION)
        stored = self.runs.get(rid)
        if stored is None:
            self.runs.check_writable()  # before spending a slot on a run it cannot keep
            with self.admission.slot(bounded):
                parts = result_parts(run_scenario(scenario))
            stored = self.runs.save(rid, MODEL_VERSION, *parts)
        return stored

    def run_payload(self, request: ScenarioIn, output_hz: float | None = None) -> dict[str, Any]:
        """``create_run`` as the JSON body of ``POST /api/v1/runs`` (see ``RunResponse``)."""
        return self.stored_payload(self.create_run(request), output_hz)

    def get_run(self, rid: str) -> StoredRun:
        """The stored run ``rid``.

        Raises:
            RunNotFoundError: no run has this id.
        """
        stored = self.runs.get(rid)
        if stored is None:
            raise RunNotFoundError(rid)
        return stored

    def get_payload(self, rid: str, output_hz: float | None = None) -> dict[str, Any]:
        """The JSON body of ``GET /api/v1/runs/{id}``: the same as the POST that stored it."""
        return self.stored_payload(self.get_run(rid), output_hz)

    def share_url(self, rid: str) -> str:
        """Absolute link to the page of run ``rid``."""
        return f"{self.public_url}/r/{rid}"

    def share(self, request: ScenarioIn) -> str:
        """Store the run of ``request`` (if new) and return its share link.

        Waits for a simulation slot: the dashboard's Share button calls it.
        """
        return self.share_url(self.create_run(request, bounded=False).id)

    def stored_scenario(self, rid: str) -> tuple[Scenario, str] | None:
        """The full scenario of stored run ``rid`` and the model version that made it.

        None for an unknown or malformed id (a browser's localStorage can hold anything).
        """
        if not re.fullmatch(RUN_ID_PATTERN, rid):
            return None
        stored = self.runs.get(rid)
        if stored is None:
            return None
        return Scenario.model_validate(stored.scenario), stored.model_version

    def stored_payload(self, run: StoredRun, output_hz: float | None = None) -> dict[str, Any]:
        """The JSON body of a stored run, series decimated to at most ``output_hz``."""
        dt_s = float(run.scenario["dt_s"])
        stride = decimation_stride(dt_s, output_hz)
        return {
            "id": run.id,
            "share_url": self.share_url(run.id),
            "created_at": _iso(run.created_at),
            "model_version": run.model_version,
            "scenario": run.scenario,
            **run.designs,
            "metrics": run.metrics,
            "series_stride": stride,
            "series_hz": 1.0 / (dt_s * stride),
            "series": {name: values[::stride].tolist() for name, values in run.series.items()},
        }

    def result_payload(self, rid: str, result: RunResult) -> dict[str, Any]:
        """The JSON body of a result that is not stored (no link, full-rate series)."""
        scenario, designs, metrics, series = result_parts(result)
        return {"id": rid, "model_version": MODEL_VERSION, "scenario": scenario, **designs,
                "metrics": metrics,
                "series": {name: values.tolist() for name, values in series.items()}}

    def recent_runs(self, limit: int, before: str | None = None) -> dict[str, Any]:
        """A page of the run listing, newest first (see ``RunPage``).

        Raises:
            RunNotFoundError: ``before`` is not a stored run.
        """
        runs = self.runs.recent(limit + 1, before)
        items = [self.summary_payload(r) for r in runs[:limit]]
        return {"items": items, "next_before": items[-1]["id"] if len(runs) > limit else None}

    def summary_payload(self, run: RunSummary) -> dict[str, Any]:
        """A run in a listing (see ``RunSummary``): key metrics of every metrics group."""
        metrics = {group: {k: values[k] for k in KEY_METRICS if k in values}
                   for group, values in run.metrics.items() if isinstance(values, dict)}
        return {"id": run.id, "share_url": self.share_url(run.id),
                "created_at": _iso(run.created_at), "model_version": run.model_version,
                "preset": run.preset, "metrics": {g: m for g, m in metrics.items() if m}}

    def series_csv(self, rid: str) -> Iterator[str]:
        """The full-rate series of run ``rid`` as CSV text, in chunks.

        A header row of series names, then one row per sample; numbers are written with
        ``repr`` precision, so parsing them gives the stored floats back exactly. A series
        shorter than the others leaves its cells empty.

        Raises:
            RunNotFoundError: no run has this id (raised here, before any text is made).
        """
        return _csv_chunks(self.get_run(rid).series)

    def scenario_yaml(self, rid: str) -> str:
        """The full scenario of run ``rid`` as YAML that ``kdmr run`` reads back.

        Raises:
            RunNotFoundError: no run has this id.
        """
        stored = self.get_run(rid)
        return scenario_yaml(
            Scenario.model_validate(stored.scenario),
            f"KDMR Tuner run {rid} (model version {stored.model_version})\n"
            f"re-run with: kdmr run kdmr-{rid}.yaml",
        )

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


def _csv_chunks(series: Mapping[str, np.ndarray], rows_per_chunk: int = 2000) -> Iterator[str]:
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
