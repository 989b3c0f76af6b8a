"""Runs: a scenario in, designs, metrics and time series out; stored, listed, exported."""

from __future__ import annotations

from collections.abc import Callable

from fastapi import APIRouter
from fastapi.responses import Response, StreamingResponse

from kdmr_core.scenario import ScenarioIn
from server.api.deps import ServiceDep
from server.api.encoding import ModelResponse
from server.api.params import BeforeQuery, LimitQuery, OutputHzQuery, RunIdPath
from server.api.responses import BAD_INPUT, NOT_FOUND, TOO_LARGE, UNAVAILABLE
from server.gains_export import EXPORT_FORMATS, GAINS_DESCRIPTIONS
from server.schemas import RunPage, RunResponse
from server.service import TunerService

router = APIRouter(prefix="/api/v1", tags=["runs"], responses={**BAD_INPUT, **UNAVAILABLE})


@router.post("/runs", response_model=RunResponse, responses=TOO_LARGE)
def create_run(service: ServiceDep, scenario: ScenarioIn | None = None,
               output_hz: OutputHzQuery = None) -> ModelResponse:
    """Run a scenario and store it; every field is optional and missing ones take the defaults.

    Posting the same scenario again returns the stored run (same id, same ``created_at``).
    """
    return ModelResponse(service.run_body(scenario or ScenarioIn(), output_hz))


@router.get("/runs", response_model=RunPage, responses=NOT_FOUND)
def list_runs(service: ServiceDep, limit: LimitQuery = 20,
              before: BeforeQuery = None) -> ModelResponse:
    """Stored runs, newest first; follow ``next_before`` for older pages."""
    return ModelResponse(service.recent_runs(limit, before))


@router.get("/runs/{run_id}", response_model=RunResponse, responses=NOT_FOUND)
def get_run(run_id: RunIdPath, service: ServiceDep,
            output_hz: OutputHzQuery = None) -> ModelResponse:
    """A stored run: the same body as the POST that stored it."""
    return ModelResponse(service.get_body(run_id, output_hz))


@router.get("/runs/{run_id}/series.csv", response_class=StreamingResponse,
            responses={200: {"content": {"text/csv": {}},
                             "description": "header row of series names, one row per sample"},
                       **NOT_FOUND})
def get_series_csv(run_id: RunIdPath, service: ServiceDep) -> StreamingResponse:
    """The run's series at full rate as CSV; numbers round-trip exactly (repr precision)."""
    chunks = service.series_csv(run_id)
    return StreamingResponse(chunks, media_type="text/csv; charset=utf-8", headers={
        "content-disposition": f'attachment; filename="kdmr-run-{run_id}.csv"'})


@router.get("/runs/{run_id}/metrics.csv", response_class=Response,
            responses={200: {"content": {"text/csv": {}},
                             "description": "a header row of metric names (pitch.peak_accel_g, "
                                            "arm.voltage_peak_v, ...) and one row of values"},
                       **NOT_FOUND})
def get_metrics_csv(run_id: RunIdPath, service: ServiceDep) -> Response:
    """The run's scalar metrics as CSV, by the names REST and study tables use."""
    return Response(service.metrics_csv(run_id), media_type="text/csv; charset=utf-8", headers={
        "content-disposition": f'attachment; filename="kdmr-run-{run_id}-metrics.csv"'})


@router.get("/runs/{run_id}/scenario.yaml", response_class=Response,
            responses={200: {"content": {"application/yaml": {}},
                             "description": "the run's full scenario, for `kdmr run`"},
                       **NOT_FOUND})
def get_scenario_yaml(run_id: RunIdPath, service: ServiceDep) -> Response:
    """The run's complete scenario (tuned gains included) as YAML that `kdmr run` reads back."""
    return Response(service.scenario_yaml(run_id), media_type="application/yaml", headers={
        "content-disposition": f'attachment; filename="kdmr-{run_id}.yaml"'})


def _gains_route(fmt: str) -> Callable[[str, TunerService], Response]:
    def get_gains(run_id: RunIdPath, service: ServiceDep) -> Response:
        exported = service.gains(run_id, fmt)
        return Response(exported.text, media_type=exported.media_type, headers={
            "content-disposition": f'attachment; filename="{exported.filename}"'})

    get_gains.__doc__ = (f"The run's controller as {GAINS_DESCRIPTIONS[fmt]}: K continuous "
                         "and discrete, u = K (x_d - x), state and input order with units, "
                         "control periods, Q, R, the plant, the arm's gains, the model version.")
    return get_gains


for _name, _fmt in EXPORT_FORMATS.items():  # one documented route a format: its own media type
    router.add_api_route(
        f"/runs/{{run_id}}/gains{_fmt.suffix}", _gains_route(_name), methods=["GET"],
        response_class=Response, name=f"get_gains_{_name}", summary=f"Get gains{_fmt.suffix}",
        responses={200: {"content": {_fmt.media_type: {}},
                         "description": f"the tuned controller ({GAINS_DESCRIPTIONS[_name]})"},
                   **NOT_FOUND})
