"""Runs: a scenario in, designs, metrics and time series out."""

from __future__ import annotations

import json

from fastapi import APIRouter
from fastapi.responses import Response

from kdmr_core.scenario import ScenarioIn
from server.api.deps import ServiceDep
from server.schemas import RunResponse

router = APIRouter(prefix="/api/v1", tags=["runs"])


@router.post("/runs", response_model=RunResponse)
def create_run(service: ServiceDep, scenario: ScenarioIn | None = None) -> Response:
    """Run a scenario; every field is optional and missing ones take the defaults."""
    body = service.run_payload(scenario or ScenarioIn())
    # the series are large: serialize once, without re-validating what the core produced
    return Response(json.dumps(body, allow_nan=False), media_type="application/json")
