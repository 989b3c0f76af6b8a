"""Composition root: builds the run store, the service, the FastAPI app and the dashboard."""

from __future__ import annotations

from collections.abc import AsyncIterator, Mapping
from contextlib import asynccontextmanager
from typing import Any

import numpy as np
from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import RedirectResponse
from threadpoolctl import threadpool_limits

from kdmr_core.plant import Plant
from server.admission import Admission, cores
from server.api.routes import health, login, lqr, robot, runs, scenarios, share
from server.api.routes import studies as study_routes
from server.auth import Authenticator, TokenAuth, share_secret
from server.body_limit import BodySizeLimit
from server.config import Settings, package_version
from server.dashboard import dashboard_router
from server.errors import document_problems, install_error_handlers
from server.forwarded import ForwardedHeaders, TrustedProxies
from server.service import TunerService
from server.store import FILENAME, RunStore, StoreError
from server.store.studies import StudyStore
from server.studies.cluster import Cluster
from server.studies.dashboard_port import DashboardStudies
from server.studies.runner import StudyRunner
from server.studies.service import StudyService


def offline_playback(series: Mapping[str, np.ndarray], plant: Plant) -> str:
    """A run's 3D playback as viser's standalone page (the dashboard layer renders it)."""
    from web.offline import playback_html  # viser loads only when a copy is made

    return playback_html(series, plant)


def _share_secret(settings: Settings) -> bytes | None:
    """The read-only keys' secret when they are on (kept in the data folder)."""
    if not settings.share_keys:
        return None
    try:
        return share_secret(settings.data_dir)
    except OSError as exc:
        raise ValueError(f"share keys need a secret in {settings.data_dir}, which cannot be "
                         f"written ({exc.strerror})") from exc


def create_app(settings: Settings | None = None, dashboard: bool = True) -> FastAPI:
    """The KDMR Tuner app: REST API, run store and (unless ``dashboard=False``) the dashboard.

    Raises:
        server.store.StoreError: the store file in ``settings.data_dir`` is unusable
            (corrupt, another program's, a newer schema) or cannot be created; it is left
            untouched. A read-only folder with a store in it opens the store read-only.
        ValueError: the access settings are unusable (a short token, an unreadable token
            file, share keys in a data folder that cannot keep their secret).
    """
    settings = settings or Settings()
    # 3x3 problems: a multithreaded BLAS only adds contention on two cores
    threadpool_limits(limits=1)
    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(settings.data_dir / FILENAME,
                         f"its folder cannot be created ({exc.strerror})") from exc
    store = RunStore(settings.data_dir / FILENAME)
    auth = Authenticator(settings.tokens, _share_secret(settings))
    admission = Admission(settings.max_running or cores(), settings.max_queued)
    service = TunerService(store, settings.public_url, admission, playback=offline_playback,
                           fallback_url=settings.base_url, share_secret=auth.secret)
    studies = study_service(store, service, settings)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        viser_server = None
        if dashboard:
            import viser

            from web.app import Dashboard

            viser_server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
            app.state.viser_port = viser_server.get_port()
            app.state.dashboard = Dashboard(viser_server, service, DashboardStudies(studies),
                                            gate=auth.dashboard_gate)
        try:
            yield
        finally:
            studies.runner.shutdown()
            studies.runner.cluster.close()
            if viser_server is not None:
                viser_server.stop()
            store.close()

    app = FastAPI(
        title="KDMR Tuner",
        summary="LQR / ZMP tuning of the KDMR-1 rapid mobile manipulator",
        version=package_version(),
        lifespan=lifespan,
        generate_unique_id_function=lambda route: route.name,  # operationIds: get_run, ...
    )
    app.state.settings = settings
    app.state.store = store
    app.state.service = service
    app.state.studies = studies
    app.state.dashboard_enabled = dashboard
    install_error_handlers(app)
    document_problems(app)
    app.state.auth = auth
    for module in (health, scenarios, lqr, runs, robot, share, study_routes, login):
        app.include_router(module.router)
    if dashboard:
        app.include_router(dashboard_router())
    else:
        @app.get("/", include_in_schema=False)
        def index() -> RedirectResponse:
            return RedirectResponse("/docs")

    # the last added is the outermost: CORS headers go on a 413 too, and the forwarded
    # headers are applied before anything reads the request's address
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(TokenAuth, auth=auth)
    if settings.cors_origins:  # off unless configured
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST", "PATCH", "DELETE"],
                           allow_headers=["content-type"])
    app.add_middleware(ForwardedHeaders, trusted=TrustedProxies(settings.forwarded_allow_ips),
                       root_path=settings.root_path)
    return app


def study_service(store: RunStore, service: TunerService, settings: Settings) -> StudyService:
    """The study service on the run store's database and the configured Dask cluster.

    Studies a previous server left queued or running are marked ``interrupted`` here.
    """
    from kdmr_core.metric_catalog import flat_metrics
    from kdmr_core.scenario import ScenarioIn

    def record_run(request: dict[str, Any]) -> tuple[str, str, dict[str, Any]]:
        stored = service.create_run(ScenarioIn.model_validate(request), bounded=False)
        return stored.id, service.share_url(stored.id), flat_metrics(stored.metrics)

    study_store = StudyStore(store.database)
    study_store.interrupt_all()
    cluster = Cluster(settings.scheduler, settings.workers)
    runner = StudyRunner(study_store, cluster, record_run, settings.study_members_max)
    return StudyService(runner, service.link_base)
