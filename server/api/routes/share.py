"""Share links: ``/r/{id}`` opens a stored run in the browser."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import HTMLResponse

from server.api.deps import ServiceDep
from server.api.params import RunIdPath
from server.api.responses import BAD_INPUT, NOT_FOUND
from server.share_page import render_share_page

router = APIRouter(tags=["share"], responses=BAD_INPUT)


@router.get("/r/{run_id}", response_class=HTMLResponse, responses=NOT_FOUND)
def share_page(run_id: RunIdPath, service: ServiceDep) -> HTMLResponse:
    """The page of a stored run: scenario, metrics and curves (what ``share_url`` opens)."""
    return HTMLResponse(render_share_page(service.get_run(run_id)))
