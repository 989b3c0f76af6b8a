"""Share links: ``/r/{id}`` opens a stored run in the dashboard (or as a summary page).

Once the run is deleted, each of its pages answers 410 with a page saying so (and when).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi.responses import HTMLResponse, Response

from server.api.caching import attachment, immutable
from server.api.deps import LinkBaseDep, ServiceDep
from server.api.params import RunIdPath
from server.api.responses import BAD_INPUT, NOT_FOUND, UNAVAILABLE
from server.dashboard import VIEW_PATTERN, page_for_run, page_gate
from server.gone_page import render_gone_page
from server.service import TunerService
from server.share_page import render_share_page
from server.store import RunGoneError

router = APIRouter(tags=["share"], responses={**BAD_INPUT, **UNAVAILABLE})

ViewQuery = Annotated[str | None, Query(
    pattern=VIEW_PATTERN, max_length=200,
    description="camera and playback instant to open the dashboard with: "
                "`px,py,pz,lx,ly,lz,t_s` (camera position and look-at point [m], time [s]); "
                "the dashboard's Share button writes it",
    examples=["-1.5,-1.8,1.1,0.15,0,0.3,1.25"])]


#: The pages are HTML; their errors stay JSON like every other error (so documented apart).
HTML_PAGE: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/html": {}}, "description": "the page"}, **NOT_FOUND,
    410: {"content": {"text/html": {}},
          "description": "the run was deleted: a page saying when, linking to the dashboard"}}


@router.get("/r/{run_id}", responses=HTML_PAGE)
def open_run_page(run_id: RunIdPath, service: ServiceDep, request: Request, base: LinkBaseDep,
                  view: ViewQuery = None) -> Response:
    """What ``share_url`` opens: the dashboard showing the stored run with its sliders set.

    Opened with a read-only key instead of a token (``read_only_url``) it is the run's
    offline page: its 3D playback, charts and metrics, and nothing else of the server's.
    Without the dashboard (``dashboard=False``) it is the summary page.
    """
    def page() -> Response:
        run = service.get_run(run_id)  # 404 / 410 before any page is served
        if _keyed(request):
            return HTMLResponse(service.offline_copy(run.id))
        if getattr(request.app.state, "dashboard_enabled", False):
            return HTMLResponse(page_for_run(run.id, view, page_gate(request.app.state)))
        return HTMLResponse(render_share_page(run, service.link_base(base)))

    return _unless_gone(service, base, page)


@router.get("/r/{run_id}/offline.html", responses=HTML_PAGE)
def get_offline_copy(run_id: RunIdPath, service: ServiceDep, request: Request,
                     base: LinkBaseDep) -> Response:
    """The run as one self-contained HTML file: 3D playback, charts and metrics.

    It opens from disk or any static host, with no KDMR server and no request leaving it.
    """
    def page() -> Response:
        service.check_run(run_id)
        return immutable(request, run_id, lambda: HTMLResponse(
            service.offline_copy(run_id), headers=attachment(f"kdmr-run-{run_id}.html")))

    return _unless_gone(service, base, page)


@router.get("/r/{run_id}/summary", responses=HTML_PAGE)
def get_run_summary(run_id: RunIdPath, service: ServiceDep, request: Request,
                    base: LinkBaseDep) -> Response:
    """A stored run's scenario, metrics and main curves as a plain page (no WebGL needed)."""
    key = request.query_params.get("key") if _keyed(request) else None
    return _unless_gone(service, base, lambda: HTMLResponse(
        render_share_page(service.get_run(run_id), service.link_base(base), key)))


def _unless_gone(service: TunerService, base: str, page: Callable[[], Response]) -> Response:
    """``page()``, or 410 with the page saying the run was deleted (and when)."""
    try:
        return page()
    except RunGoneError as gone:
        return HTMLResponse(render_gone_page(gone.run_id, gone.deleted_at,
                                             service.link_base(base)), status_code=410)


def _keyed(request: Request) -> bool:
    """Whether the request came in on a read-only key rather than a token."""
    return getattr(request.state, "access", None) == "key"
