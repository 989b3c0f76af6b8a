"""Dependencies the routes share: the service built by the composition root."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.service import TunerService


def get_service(request: Request) -> TunerService:
    """The app's one ``TunerService``."""
    service: TunerService = request.app.state.service
    return service


#: The service, as a route parameter type.
ServiceDep = Annotated[TunerService, Depends(get_service)]
