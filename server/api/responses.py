"""Error answers the routes declare, so that /docs shows their real bodies."""

from __future__ import annotations

from typing import Any

from server.schemas import ErrorOut, RunResponse

#: Bad input: 422 with ``message`` and ``detail[*].field`` naming the field and the rule.
BAD_INPUT: dict[int | str, dict[str, Any]] = {
    422: {"model": ErrorOut, "description": "bad input: names the field and the rule"}}
#: An unknown run id: 404 naming the id.
NOT_FOUND: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorOut, "description": "no run with this id"}}
#: A deleted run: 410 naming the id and when it was deleted.
GONE: dict[int | str, dict[str, Any]] = {
    410: {"model": ErrorOut, "description": "the run was deleted (the answer says when)"}}
#: A body over the server's size limit: 413, refused before it is parsed.
TOO_LARGE: dict[int | str, dict[str, Any]] = {
    413: {"model": ErrorOut, "description": "request body over the size limit"}}
#: Saturated (every simulation slot and queue place taken) or the run store failed (read-only,
#: disk full): 503 with ``Retry-After``.
UNAVAILABLE: dict[int | str, dict[str, Any]] = {
    503: {"model": ErrorOut, "description": "busy (every simulation slot taken) or the run "
                                            "store cannot be used (read-only, disk full); "
                                            "retry after Retry-After seconds",
          "headers": {"Retry-After": {"description": "seconds to wait before retrying",
                                      "schema": {"type": "integer"}}}}}


def run_bodies(**descriptions: str) -> dict[int | str, dict[str, Any]]:
    """Run bodies by status (``s200=...``): JSON, or with ``format=npz`` a NumPy archive."""
    return {int(code[1:]): {"model": RunResponse, "description": text,
                            "content": {"application/x-npz": {}}}
            for code, text in descriptions.items()}


def stored_export(media_type: str, description: str) -> dict[int | str, dict[str, Any]]:
    """A stored run's export: 200 in ``media_type``, or 404 / 410 like the run itself."""
    return {200: {"content": {media_type: {}}, "description": description}, **NOT_FOUND, **GONE}
