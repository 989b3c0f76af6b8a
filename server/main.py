"""Composition root: builds the run store, the service and the FastAPI app around them."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.responses import RedirectResponse
from threadpoolctl import threadpool_limits

from server.api.routes import health, lqr, runs, scenarios, share
from server.config import Settings
from server.errors import install_error_handlers
from server.service import TunerService
from server.store import FILENAME, RunStore


def create_app(settings: Settings | None = None) -> FastAPI:
    """The KDMR Tuner app: REST API over one ``TunerService`` and its run store.

    Raises:
        server.store.StoreError: the store file in ``settings.data_dir`` is unusable
            (corrupt, another program's, a newer schema); it is left untouched.
    """
    settings = settings or Settings()
    # 3x3 problems: a multithreaded BLAS only adds contention on two cores (~20x slower)
    threadpool_limits(limits=1)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    store = RunStore(settings.data_dir / FILENAME)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        yield
        store.close()

    app = FastAPI(
        lifespan=lifespan,
        title="KDMR Tuner",
        summary="LQR / ZMP tuning of the KDMR-1 rapid mobile manipulator",
        version="0.1.0",
    )
    app.state.settings = settings
    app.state.store = store
    app.state.service = TunerService(store, settings.base_url)
    install_error_handlers(app)
    for module in (health, scenarios, lqr, runs, share):
        app.include_router(module.router)

    @app.get("/", include_in_schema=False)
    def index() -> RedirectResponse:
        return RedirectResponse("/docs")

    return app
