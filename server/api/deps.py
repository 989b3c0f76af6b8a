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


def get_link_base(request: Request) -> str:
    """The address this request was made at: scheme, host and root path (no trailing /).

    Forwarded headers count only from trusted proxies (:mod:`server.forwarded`).
    """
    return str(request.base_url).rstrip("/")


#: The reader's address, the base of the links in an answer (a public URL wins).
LinkBaseDep = Annotated[str, Depends(get_link_base)]
