"""The robot's URDF, generated from the same parameters as the dynamics."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response

from server.api.deps import ServiceDep

router = APIRouter(prefix="/api/v1", tags=["robot"])


@router.get("/robot.urdf", response_class=Response,
            responses={200: {"content": {"application/xml": {}}}})
def get_robot_urdf(service: ServiceDep) -> Response:
    """KDMR-1 as URDF (primitive shapes; the default plant's m_c for the platform)."""
    return Response(service.robot_urdf(), media_type="application/xml")
