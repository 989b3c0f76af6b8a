"""An ASGI middleware that refuses request bodies over a size limit before they are parsed.

A declared ``Content-Length`` over the limit is answered 413 without reading a byte of the
body; a body without one (chunked) is read up to the limit and refused as soon as it passes
it. Bodies within the limit are buffered and handed to the app unchanged, so no JSON parser
ever sees more than ``max_bytes``.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

from server.errors import PROBLEM_JSON, problem_bytes

Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[MutableMapping[str, Any], Receive, Send], Awaitable[None]]


def too_large_body(max_bytes: int, instance: str) -> bytes:
    """The problem details of a 413 answer, in the shape of every error (server/errors.py)."""
    msg = f"request body is larger than {max_bytes} bytes"
    return problem_bytes(413, "too_large", [{"field": "body", "loc": ["body"], "msg": msg,
                                             "type": "too_large"}], instance)


class BodySizeLimit:
    """Refuse HTTP request bodies over ``max_bytes`` with 413 (websockets pass through).

    Args:
        app: the ASGI app to protect.
        max_bytes: largest body accepted [bytes].
    """

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: MutableMapping[str, Any], receive: Receive,
                       send: Send) -> None:
        """Check the declared length, buffer the body within the limit, then call the app."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = _content_length(scope)
        if declared is not None and declared > self.max_bytes:
            await self._refuse(scope, send)
            return
        buffered: list[Message] = []
        size = 0
        while True:
            message = await receive()
            buffered.append(message)
            if message["type"] != "http.request":
                break  # http.disconnect: let the app see it
            size += len(message.get("body", b""))
            if size > self.max_bytes:
                await self._refuse(scope, send)
                return
            if not message.get("more_body", False):
                break

        async def replay() -> Message:
            return buffered.pop(0) if buffered else await receive()

        await self.app(scope, replay, send)

    async def _refuse(self, scope: MutableMapping[str, Any], send: Send) -> None:
        query = scope.get("query_string", b"").decode("latin-1")
        body = too_large_body(self.max_bytes, scope.get("path", "") + (f"?{query}" if query
                                                                      else ""))
        await send({"type": "http.response.start", "status": 413, "headers": [
            (b"content-type", PROBLEM_JSON.encode()),
            (b"content-length", str(len(body)).encode()), (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


def _content_length(scope: MutableMapping[str, Any]) -> int | None:
    for name, value in scope.get("headers", []):
        if name == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None  # the HTTP server refuses a malformed length before we see it
    return None
