"""Design studies: sweeps, robustness analyses and constrained tuning on the Dask cluster."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query, Request
from fastapi.responses import HTMLResponse, StreamingResponse

from kdmr_core.scenario import RUN_ID_LENGTH, RUN_ID_PATTERN
from kdmr_core.study.spec import StudySpec
from server.api.caching import CSV, attachment
from server.api.deps import LinkBaseDep
from server.api.encoding import ModelResponse
from server.api.params import LimitQuery
from server.api.responses import BAD_INPUT, NOT_FOUND, UNAVAILABLE
from server.dashboard import page_for_study, page_gate
from server.studies.page import render_study_page
from server.studies.schemas import STUDY_ID_DESCRIPTION, StudyPage, StudyResponse
from server.studies.service import StudyService

StudyIdPath = Annotated[str, Path(min_length=RUN_ID_LENGTH, max_length=RUN_ID_LENGTH,
                                  pattern=RUN_ID_PATTERN, description=STUDY_ID_DESCRIPTION)]


def get_studies(request: Request) -> StudyService:
    """The app's study service."""
    service: StudyService = request.app.state.studies
    return service


StudyIdQuery = Annotated[str | None, Query(
    min_length=RUN_ID_LENGTH, max_length=RUN_ID_LENGTH, pattern=RUN_ID_PATTERN,
    description="cursor: list the studies created before this study id (the previous "
                "page's next_before); leave out for the newest")]

StudiesDep = Annotated[StudyService, Depends(get_studies)]
router = APIRouter(tags=["studies"], responses={**BAD_INPUT, **UNAVAILABLE})


@router.post("/api/v1/studies", status_code=202, response_model=StudyResponse)
def create_study(spec: StudySpec, studies: StudiesDep, base: LinkBaseDep) -> ModelResponse:
    """Start a study; 202 with ``Location`` of the study to poll."""
    body = studies.create(spec, base)
    return ModelResponse(body, status_code=202,
                         headers={"Location": f"/api/v1/studies/{body.id}"})


@router.get("/api/v1/studies", response_model=StudyPage, responses=NOT_FOUND)
def list_studies(studies: StudiesDep, base: LinkBaseDep, limit: LimitQuery = 20,
                 before: StudyIdQuery = None) -> ModelResponse:
    """Studies, newest first; follow ``next_before`` for older pages."""
    return ModelResponse(studies.recent(limit, before, base))


@router.get("/api/v1/studies/{study_id}", response_model=StudyResponse, responses=NOT_FOUND)
def get_study(study_id: StudyIdPath, studies: StudiesDep, base: LinkBaseDep) -> ModelResponse:
    """A study's status, progress and answer."""
    return ModelResponse(studies.get(study_id, base))


@router.get("/api/v1/studies/{study_id}/members.csv", response_class=StreamingResponse,
            responses={200: {"content": {"text/csv": {}}}, **NOT_FOUND})
def members_csv(study_id: StudyIdPath, studies: StudiesDep) -> StreamingResponse:
    """One row per member: its parameter values by path, status, reason, metrics by name."""
    return StreamingResponse(studies.members_csv(study_id), media_type=CSV,
                             headers=attachment(f"kdmr-study-{study_id}.csv"))


@router.get("/api/v1/studies/{study_id}/events", response_class=StreamingResponse,
            responses={200: {"content": {"text/event-stream": {}}}, **NOT_FOUND})
async def study_events(study_id: StudyIdPath, studies: StudiesDep) -> StreamingResponse:
    """Server-sent events: ``progress`` on every change, ``end`` when the study stops."""
    return StreamingResponse(studies.events(study_id), media_type="text/event-stream",
                             headers={"cache-control": "no-cache"})


@router.post("/api/v1/studies/{study_id}/cancel", response_model=StudyResponse,
             responses=NOT_FOUND)
def cancel_study(study_id: StudyIdPath, studies: StudiesDep,
                 base: LinkBaseDep) -> ModelResponse:
    """Stop a study; its finished members are kept."""
    return ModelResponse(studies.cancel(study_id, base))


@router.post("/api/v1/studies/{study_id}/resume", response_model=StudyResponse,
             responses=NOT_FOUND)
def resume_study(study_id: StudyIdPath, studies: StudiesDep,
                 base: LinkBaseDep) -> ModelResponse:
    """Continue an interrupted, cancelled or failed study from its stored members."""
    return ModelResponse(studies.resume(study_id, base))


@router.get("/s/{study_id}", responses={200: {"content": {"text/html": {}}}, **NOT_FOUND})
def study_page(study_id: StudyIdPath, studies: StudiesDep, base: LinkBaseDep,
               request: Request) -> HTMLResponse:
    """The study's share link: the dashboard on its Study tab, plots and best member.

    Without the dashboard (``dashboard=False``) it is the summary page.
    """
    body = studies.get(study_id, base)  # 404 before any page is served
    if getattr(request.app.state, "dashboard_enabled", False):
        return HTMLResponse(page_for_study(body.id, page_gate(request.app.state)))
    return HTMLResponse(render_study_page(body))


@router.get("/s/{study_id}/summary",
            responses={200: {"content": {"text/html": {}}}, **NOT_FOUND})
def study_summary(study_id: StudyIdPath, studies: StudiesDep,
                  base: LinkBaseDep) -> HTMLResponse:
    """The study as a plain page: status, best design, violations, statistics (no WebGL)."""
    return HTMLResponse(render_study_page(studies.get(study_id, base)))
