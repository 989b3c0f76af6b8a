"""Presets and the default scenario."""

from __future__ import annotations

from fastapi import APIRouter

from kdmr_core.scenario import Scenario
from server.api.deps import ServiceDep
from server.api.encoding import ModelResponse
from server.schemas import Preset

router = APIRouter(prefix="/api/v1", tags=["scenarios"])


@router.get("/presets", response_model=list[Preset])
def list_presets(service: ServiceDep) -> ModelResponse:
    """Named presets: the paper's weights (fixed-zmp, relaxed-zmp) and its scenarios."""
    return ModelResponse(service.presets())


@router.get("/defaults", response_model=Scenario)
def get_defaults(service: ServiceDep) -> ModelResponse:
    """The full default scenario that fills every field a request leaves out."""
    return ModelResponse(service.defaults())
