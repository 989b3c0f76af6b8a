"""Validators for run resources: ETag, Cache-Control, and 304 Not Modified.

A run is content-addressed: its id names its scenario and model version, so its series,
metrics and scenario never change. Those representations are sent ``immutable``; the run's
JSON body holds a share link built from the server's address and the run's metadata (name,
notes, tags, which PATCH changes), so it is revalidated (``no-cache``) instead, and its ETag
covers that address and that metadata. A client that sends the ETag back in
``If-None-Match`` gets 304 with no body.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable

from fastapi import Request
from fastapi.responses import Response

IMMUTABLE = "public, max-age=31536000, immutable"
REVALIDATE = "no-cache"
#: the media type of every CSV export
CSV = "text/csv; charset=utf-8"


def etag(*parts: str) -> str:
    """A strong ETag over ``parts`` (the run id, the representation, what else it holds)."""
    digest = hashlib.sha256("\x1f".join(parts).encode()).hexdigest()[:24]
    return f'"{digest}"'


def representation(request: Request) -> str:
    """The representation a request asks for: its path and sorted query."""
    return request.url.path + "?" + "&".join(sorted(f"{k}={v}" for k, v in
                                                    request.query_params.multi_items()))


def matches(request: Request, tag: str) -> bool:
    """True when ``If-None-Match`` names ``tag`` (or is ``*``); weak tags compare weakly."""
    header = request.headers.get("if-none-match")
    if not header:
        return False
    offered = [t.strip().removeprefix("W/") for t in header.split(",")]
    return "*" in offered or tag in offered


def conditional(request: Request, tag: str, cache_control: str,
                make: Callable[[], Response]) -> Response:
    """304 when the client holds ``tag``, else ``make()``; both carry the validators."""
    response = Response(status_code=304) if matches(request, tag) else make()
    response.headers["ETag"] = tag
    response.headers["Cache-Control"] = cache_control
    return response


def immutable(request: Request, run_id: str, make: Callable[[], Response]) -> Response:
    """:func:`conditional` for a representation of a run that never changes (``immutable``)."""
    return conditional(request, etag(run_id, representation(request)), IMMUTABLE, make)


def attachment(filename: str) -> dict[str, str]:
    """The header that makes a browser save the body as ``filename``."""
    return {"content-disposition": f'attachment; filename="{filename}"'}
