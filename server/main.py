"""Composition root: builds the service, the FastAPI app and the dashboard around it."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.responses import RedirectResponse
from threadpoolctl import threadpool_limits

from server.api.routes import health, lqr, runs, scenarios
from server.config import Settings
from server.dashboard import dashboard_router
from server.errors import install_error_handlers
from server.service import TunerService


def create_app(settings: Settings | None = None, dashboard: bool = True) -> FastAPI:
    """The KDMR Tuner app: REST API and (unless ``dashboard=False``) the viser dashboard."""
    settings = settings or Settings()
    # 3x3 problems: a multithreaded BLAS only adds contention on two cores (~20x slower)
    threadpool_limits(limits=1)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    service = TunerService()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if not dashboard:
            yield
            return
        import viser

        from web.app import Dashboard

        viser_server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        app.state.viser_port = viser_server.get_port()
        app.state.dashboard = Dashboard(viser_server, service)
        try:
            yield
        finally:
            viser_server.stop()

    app = FastAPI(
        title="KDMR Tuner",
        summary="LQR / ZMP tuning of the KDMR-1 rapid mobile manipulator",
        version="0.1.0",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.service = service
    install_error_handlers(app)
    for module in (health, scenarios, lqr, runs):
        app.include_router(module.router)
    if dashboard:
        app.include_router(dashboard_router())
    else:
        @app.get("/", include_in_schema=False)
        def index() -> RedirectResponse:
            return RedirectResponse("/docs")

    return app
