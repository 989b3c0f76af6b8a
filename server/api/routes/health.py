"""Liveness, with the load and the store's mode."""

from __future__ import annotations

from fastapi import APIRouter

from kdmr_core.run import MODEL_VERSION
from server.api.deps import ServiceDep
from server.config import package_version
from server.schemas import Health

router = APIRouter()


@router.get("/healthz", response_model=Health, tags=["health"])
async def get_health(service: ServiceDep) -> Health:
    """Answer 200 while the server is up, at once even when every simulation slot is busy.

    It runs on the event loop (``async``), never in the thread pool the simulations use.
    """
    load = service.admission.load()
    return Health(status="ok", version=package_version(), model_version=MODEL_VERSION,
                  store="read-only" if service.runs.read_only else "read-write",
                  runs_running=load.running, runs_queued=load.queued,
                  max_running=load.max_running, max_queued=load.max_queued)
