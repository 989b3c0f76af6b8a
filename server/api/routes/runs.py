"""Runs: a scenario in, designs, metrics and time series out; stored, listed, exported.

A stored run is also a team record: PATCH names, annotates and tags it (its content and id
never change), DELETE deletes it (its id answers 410 from then on), and the listing filters
and sorts by them.
"""

from __future__ import annotations

from collections.abc import Callable

from fastapi import APIRouter, Request
from fastapi.responses import Response, StreamingResponse

from kdmr_core.run import MODEL_VERSION
from kdmr_core.scenario import ScenarioIn
from server.api.caching import (
    CSV,
    REVALIDATE,
    attachment,
    conditional,
    etag,
    immutable,
    representation,
)
from server.api.deps import LinkBaseDep, ServiceDep
from server.api.encoding import ModelResponse
from server.api.npz import MEDIA_TYPE as NPZ
from server.api.npz import run_npz
from server.api.params import (
    BeforeQuery,
    FormatQuery,
    LimitQuery,
    OutputHzQuery,
    PresetQuery,
    RunIdPath,
    SortQuery,
    TagQuery,
    TextQuery,
)
from server.api.responses import (
    BAD_INPUT,
    GONE,
    NOT_FOUND,
    TOO_LARGE,
    UNAVAILABLE,
    run_bodies,
    stored_export,
)
from server.api.run_json import run_json
from server.gains_export import EXPORT_FORMATS, FORMAT_VERSION, GAINS_DESCRIPTIONS
from server.schemas import RunPage, RunPatch, RunResponse, RunSummary
from server.service import TunerService
from server.store import SORT_DEFAULT

#: A stored run's routes: unknown id 404, deleted run 410.
STORED = {**NOT_FOUND, **GONE}

router = APIRouter(prefix="/api/v1", tags=["runs"], responses={**BAD_INPUT, **UNAVAILABLE})


def _body(body: RunResponse, form: str, keep: bool = True, **kwargs: object) -> Response:
    if form == "npz":
        return Response(run_npz(body), media_type=NPZ, **kwargs)  # type: ignore[arg-type]
    return Response(run_json(body, keep), media_type="application/json",
                    **kwargs)  # type: ignore[arg-type]


@router.post("/runs", response_model=RunResponse, status_code=201,
             responses={**TOO_LARGE, **run_bodies(
                 s201="the new run, stored (Location: its URL)",
                 s200="the identical run was already stored: that run, as stored")})
def create_run(service: ServiceDep, base: LinkBaseDep, scenario: ScenarioIn | None = None,
               output_hz: OutputHzQuery = None, format: FormatQuery = "json") -> Response:
    """Run a scenario and store it; every field is optional and missing ones take the defaults.

    A new run is 201 Created with its ``Location``; posting the same scenario again returns
    the stored run (200, same id, same ``created_at``).
    """
    body, created = service.post_body(scenario or ScenarioIn(), output_hz, base)
    return _body(body, format, keep=not created, status_code=201 if created else 200,
                 headers={"Location": f"/api/v1/runs/{body.id}"})


@router.get("/runs", response_model=RunPage, responses=NOT_FOUND)
def list_runs(service: ServiceDep, base: LinkBaseDep, limit: LimitQuery = 20,
              before: BeforeQuery = None, tag: TagQuery = None, preset: PresetQuery = None,
              q: TextQuery = None, sort: SortQuery = SORT_DEFAULT) -> ModelResponse:
    """Stored runs, newest first unless ``sort`` says otherwise, filtered by tag, preset, text.

    Follow ``next_before`` (with the same filters and sort) for the next page: every
    matching run is listed exactly once.
    """
    return ModelResponse(service.recent_runs(limit, before, base, tags=tag or (),
                                             preset=preset, q=q, sort=sort))


@router.get("/runs/{run_id}", response_model=RunResponse,
            responses={**STORED, **run_bodies(s200="the stored run")})
def get_run(run_id: RunIdPath, service: ServiceDep, request: Request, base: LinkBaseDep,
            output_hz: OutputHzQuery = None, format: FormatQuery = "json") -> Response:
    """A stored run: the same body as the POST that stored it (with its metadata as now).

    Its ETag covers the run, its name, notes and tags, and the server address its share link
    is built from; send it back as ``If-None-Match`` to get 304 when nothing changed.
    """
    tag = etag(run_id, representation(request), service.share_url(run_id, base),
               service.run_revision(run_id))
    return conditional(request, tag, REVALIDATE,
                       lambda: _body(service.get_body(run_id, output_hz, base), format))


@router.patch("/runs/{run_id}", response_model=RunSummary, responses=STORED)
def update_run(run_id: RunIdPath, patch: RunPatch, service: ServiceDep,
               base: LinkBaseDep) -> ModelResponse:
    """Name, annotate or tag a stored run: only the fields sent change, null clears one.

    The content (scenario, designs, metrics, series) and so the id never change. Answers
    the run as the listing shows it, with its metadata as stored now.
    """
    return ModelResponse(service.update_run_meta(run_id, patch, base))


@router.delete("/runs/{run_id}", status_code=204, response_class=Response,
               responses={204: {"description": "deleted"}, **STORED})
def delete_run(run_id: RunIdPath, service: ServiceDep) -> Response:
    """Delete a stored run: its id, share link and exports answer 410 Gone from then on.

    Posting the same scenario again stores the run again (201, the same id).
    """
    service.delete_run(run_id)
    return Response(status_code=204)


@router.get("/runs/{run_id}/series.csv", response_class=StreamingResponse,
            responses=stored_export("text/csv", "header row of series names, one row per sample"))
def get_series_csv(run_id: RunIdPath, service: ServiceDep, request: Request) -> Response:
    """The run's series at full rate as CSV; numbers round-trip exactly (repr precision)."""
    service.check_run(run_id)
    return immutable(request, run_id, lambda: StreamingResponse(
        service.series_csv(run_id), media_type=CSV, headers=attachment(f"kdmr-run-{run_id}.csv")))


@router.get("/runs/{run_id}/metrics.csv", response_class=Response,
            responses=stored_export("text/csv", "a header row of metric names (pitch.peak_accel_g, "
                                    "arm.voltage_peak_v, ...) and one row of values"))
def get_metrics_csv(run_id: RunIdPath, service: ServiceDep, request: Request) -> Response:
    """The run's scalar metrics as CSV, by the names REST and study tables use."""
    service.check_run(run_id)
    return immutable(request, run_id, lambda: Response(
        service.metrics_csv(run_id), media_type=CSV,
        headers=attachment(f"kdmr-run-{run_id}-metrics.csv")))


@router.get("/runs/{run_id}/scenario.yaml", response_class=Response,
            responses=stored_export("application/yaml", "the run's full scenario, for `kdmr run`"))
def get_scenario_yaml(run_id: RunIdPath, service: ServiceDep, request: Request) -> Response:
    """The run's complete scenario (tuned gains included) as YAML that `kdmr run` reads back."""
    service.check_run(run_id)
    return immutable(request, run_id, lambda: Response(
        service.scenario_yaml(run_id), media_type="application/yaml",
        headers=attachment(f"kdmr-{run_id}.yaml")))


def _gains_route(fmt: str) -> Callable[[str, TunerService, Request], Response]:
    def get_gains(run_id: RunIdPath, service: ServiceDep, request: Request) -> Response:
        service.check_run(run_id)
        # the export is made by this server's code from the run's scenario: revalidated, its
        # ETag over the run, the format and the model version
        tag = etag(run_id, representation(request), f"{FORMAT_VERSION}", MODEL_VERSION)

        def make() -> Response:
            exported = service.gains(run_id, fmt)
            return Response(exported.text, media_type=exported.media_type,
                            headers=attachment(exported.filename))

        return conditional(request, tag, REVALIDATE, make)

    get_gains.__doc__ = (f"The run's controller as {GAINS_DESCRIPTIONS[fmt]}: K continuous "
                         "and discrete, u = K (x_d - x), state and input order with units, "
                         "control periods, Q, R, the plant, the arm's gains, the model version.")
    return get_gains


for _name, _fmt in EXPORT_FORMATS.items():  # one documented route a format: its own media type
    router.add_api_route(
        f"/runs/{{run_id}}/gains{_fmt.suffix}", _gains_route(_name), methods=["GET"],
        response_class=Response, name=f"get_gains_{_name}", summary=f"Get gains{_fmt.suffix}",
        responses=stored_export(_fmt.media_type,
                                f"the tuned controller ({GAINS_DESCRIPTIONS[_name]})"))
