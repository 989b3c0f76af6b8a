"""The address a reader used: forwarded headers from trusted proxies, and a root path.

Links the server hands out (share links, the dashboard's links) are built from the request
itself when no ``--public-url`` is set: its scheme, its ``Host`` and the path the app is
served under. Behind a reverse proxy those come from ``X-Forwarded-Proto``,
``X-Forwarded-Host`` and ``X-Forwarded-Prefix`` (and the client's address from
``X-Forwarded-For``), but only when the connection comes from a trusted proxy
(``--forwarded-allow-ips``); from anyone else the headers are ignored, so a client cannot make
the server hand out links to a host of its choosing. ``--root-path`` serves the whole app
under a fixed prefix (``https://tools.example.org/kdmr/``).
"""

from __future__ import annotations

import ipaddress
import re
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

Scope = MutableMapping[str, Any]
ASGIApp = Callable[[Scope, Any, Any], Awaitable[None]]

#: A host[:port] as a Host header may carry it (no scheme, path or user info).
_HOST = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+)(:[0-9]{1,5})?$")
#: A path prefix: slash-separated URL-safe segments.
_PREFIX = re.compile(r"^(/[A-Za-z0-9._~-]+)*/?$")


class TrustedProxies:
    """The peers whose forwarded headers count: addresses, networks (CIDR) or ``*``.

    Raises:
        ValueError: an entry that is neither.
    """

    def __init__(self, entries: list[str]) -> None:
        self.any = "*" in entries
        self.networks = [ipaddress.ip_network(e, strict=False) for e in entries if e != "*"]

    def __contains__(self, host: object) -> bool:
        if self.any:
            return True
        try:
            address = ipaddress.ip_address(str(host))
        except ValueError:
            return False
        return any(address in network for network in self.networks)


def clean_root_path(value: str) -> str:
    """``/kdmr`` from ``/kdmr/`` or ``kdmr``; ``""`` for none.

    Raises:
        ValueError: not a path of URL-safe segments.
    """
    text = "/" + value.strip("/") if value.strip("/") else ""
    if not _PREFIX.match(text or "/"):
        raise ValueError(f"{value!r}: a root path is /segment[/segment...]")
    return text


class ForwardedHeaders:
    """ASGI middleware: apply forwarded headers from trusted peers, and the root path.

    Args:
        app: the app.
        trusted: the proxies whose headers count.
        root_path: the fixed prefix the app is served under ("" for none); a trusted
            ``X-Forwarded-Prefix`` goes in front of it.
    """

    def __init__(self, app: ASGIApp, trusted: TrustedProxies, root_path: str = "") -> None:
        self.app = app
        self.trusted = trusted
        self.root_path = root_path

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        """Rewrite scheme, host, client and root path of HTTP and websocket requests."""
        if scope["type"] in ("http", "websocket"):
            prefix = self.root_path
            client = scope.get("client")
            if client and client[0] in self.trusted:
                headers = {k: v.decode("latin-1") for k, v in scope.get("headers", [])}
                prefix = self._apply(scope, headers, self.trusted) + prefix
            if prefix:
                scope["root_path"] = prefix
                if not scope["path"].startswith(prefix + "/") and scope["path"] != prefix:
                    scope["path"] = prefix + scope["path"]  # routes match below the prefix
        await self.app(scope, receive, send)

    @staticmethod
    def _apply(scope: Scope, headers: dict[Any, str], trusted: TrustedProxies) -> str:
        """Apply the trusted headers to ``scope``; return the forwarded prefix ("" if none)."""
        proto = headers.get(b"x-forwarded-proto", "").split(",")[0].strip().lower()
        if proto in ("http", "https"):
            scope["scheme"] = proto if scope["type"] == "http" else proto.replace("http", "ws")
        host = headers.get(b"x-forwarded-host", "").split(",")[0].strip()
        if host and _HOST.match(host):
            scope["headers"] = [(k, v) for k, v in scope["headers"] if k != b"host"] + [
                (b"host", host.encode("latin-1"))]
        # the client is the last hop no trusted proxy vouches for (earlier ones are its claim)
        hops = [h.strip() for h in headers.get(b"x-forwarded-for", "").split(",") if h.strip()]
        origin = next((h for h in reversed(hops) if h not in trusted), hops[0] if hops else "")
        if origin:
            scope["client"] = (origin, 0)
        prefix = headers.get(b"x-forwarded-prefix", "").strip()
        try:
            return clean_root_path(prefix) if prefix else ""
        except ValueError:
            return ""
