"""LQR design of one axis."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import ServiceDep
from server.api.encoding import ModelResponse
from server.api.responses import BAD_INPUT, TOO_LARGE
from server.schemas import LqrRequest, LqrResponse

router = APIRouter(prefix="/api/v1", tags=["lqr"], responses={**BAD_INPUT, **TOO_LARGE})


@router.post("/lqr", response_model=LqrResponse)
def design_lqr(request: LqrRequest, service: ServiceDep) -> ModelResponse:
    """Solve the Riccati equation for ``axis`` and return K, S, the poles and the zeros."""
    return ModelResponse(service.design(request))
