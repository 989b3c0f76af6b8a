"""Liveness."""

from __future__ import annotations

from importlib.metadata import version

from fastapi import APIRouter

from kdmr_core.run import MODEL_VERSION
from server.schemas import Health

router = APIRouter()


@router.get("/healthz", response_model=Health, tags=["health"])
def healthz() -> Health:
    """Answer 200 while the server is up."""
    return Health(status="ok", version=version("kdmr-tuner"), model_version=MODEL_VERSION)
