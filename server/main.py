"""Composition root: builds the service and the FastAPI app around it."""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.responses import RedirectResponse
from threadpoolctl import threadpool_limits

from server.api.routes import health, lqr, robot, runs, scenarios
from server.config import Settings
from server.errors import install_error_handlers
from server.service import TunerService


def create_app(settings: Settings | None = None) -> FastAPI:
    """The KDMR Tuner app: REST API over one ``TunerService``."""
    settings = settings or Settings()
    # 3x3 problems: a multithreaded BLAS only adds contention on two cores (~20x slower)
    threadpool_limits(limits=1)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    app = FastAPI(
        title="KDMR Tuner",
        summary="LQR / ZMP tuning of the KDMR-1 rapid mobile manipulator",
        version="0.1.0",
    )
    app.state.settings = settings
    app.state.service = TunerService()
    install_error_handlers(app)
    for module in (health, scenarios, lqr, runs, robot):
        app.include_router(module.router)

    @app.get("/", include_in_schema=False)
    def index() -> RedirectResponse:
        return RedirectResponse("/docs")

    return app
