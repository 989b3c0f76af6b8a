"""Error answers the routes declare, so that /docs shows their real bodies."""

from __future__ import annotations

from typing import Any

from server.schemas import ErrorOut

#: Bad input: 422 with ``message`` and ``detail[*].field`` naming the field and the rule.
BAD_INPUT: dict[int | str, dict[str, Any]] = {
    422: {"model": ErrorOut, "description": "bad input: names the field and the rule"}}
#: An unknown run id: 404 naming the id.
NOT_FOUND: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorOut, "description": "no run with this id"}}
