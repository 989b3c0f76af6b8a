"""LQR design of one axis."""

from __future__ import annotations

from fastapi import APIRouter

from server.api.deps import ServiceDep
from server.api.encoding import ModelResponse
from server.api.responses import BAD_INPUT, TOO_LARGE
from server.schemas import BrysonRequest, LqrRequest, LqrResponse

router = APIRouter(prefix="/api/v1", tags=["lqr"], responses={**BAD_INPUT, **TOO_LARGE})


@router.post("/lqr", response_model=LqrResponse)
def design_lqr(request: LqrRequest, service: ServiceDep) -> ModelResponse:
    """Solve the Riccati equation for ``axis`` and report the design's insight.

    K, S, poles, zeros, margins, Bode data, the discrete gain at ``control_rate_hz`` and the
    unit step's timing.
    """
    return ModelResponse(service.design(request))


@router.post("/lqr/bryson", response_model=LqrResponse)
def design_bryson(request: BrysonRequest, service: ServiceDep) -> ModelResponse:
    """Bryson's rule: Q, R from the largest acceptable excursions, and their design.

    The answer is the body of ``POST /api/v1/lqr`` for those weights.
    """
    return ModelResponse(service.design_bryson(request))
