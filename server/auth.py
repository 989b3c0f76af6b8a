"""Access control for a server beyond localhost: bearer tokens, a login cookie, read-only keys.

With tokens configured (``--auth-token``, ``KDMR_AUTH_TOKEN``, ``--auth-token-file``) every
route and the dashboard's websocket want one: the API an ``Authorization: Bearer`` header,
a browser the HttpOnly, SameSite cookie the small login page sets. Tokens are compared in
constant time and never logged or echoed. ``/healthz`` stays open (health checks carry no
secrets), and so do the login page and the OpenAPI schema's own assets. A request without a
token is 401 (problem details, ``WWW-Authenticate: Bearer``); a browser asking for a page is
sent to the login page instead, and a websocket is refused with 401 before it opens.

Read-only share links (``--share-keys``): ``/r/{id}?key=K`` with K an HMAC-SHA256 of the run
id under a secret kept in the data folder opens that one run (its offline page: 3D playback,
charts, metrics) and its JSON and CSV, and nothing else, without a token.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from collections.abc import Awaitable, Callable, MutableMapping
from html import escape
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, quote

from server.errors import PROBLEM_JSON, problem_bytes

Scope = MutableMapping[str, Any]
ASGIApp = Callable[[Scope, Any, Any], Awaitable[None]]

COOKIE = "kdmr_session"
#: Paths anyone may open (relative to the root path).
OPEN_PATHS = ("/healthz", "/login")
#: What a read-only key opens: one run's page, its copies and its data.
_KEYED = re.compile(r"^/(r/([a-z2-7]{16})(/summary|/offline\.html)?|"
                    r"api/v1/runs/([a-z2-7]{16})(/series\.csv|/metrics\.csv|/scenario\.yaml)?)$")


def read_tokens(tokens: list[str], path: Path | None) -> list[str]:
    """The configured tokens: those given, and one a line of ``path`` (``#`` comments).

    Raises:
        ValueError: a token shorter than 16 characters (too easy to guess), or an unreadable
            file (named).
    """
    found = [t.strip() for t in tokens if t.strip()]
    if path is not None:
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except OSError as exc:
            raise ValueError(f"auth token file {path}: {exc.strerror}") from exc
        found += [line.strip() for line in lines if line.strip() and
                  not line.lstrip().startswith("#")]
    for token in found:
        if len(token) < 16:
            raise ValueError("an auth token must have at least 16 characters")
    return found


def share_secret(data_dir: Path) -> bytes:
    """The secret of read-only keys, made once (0600) in the data folder and kept there.

    Raises:
        OSError: it does not exist and cannot be written (a read-only data folder).
    """
    path = data_dir / "share-secret"
    if not path.exists():
        path.touch(mode=0o600)
        path.write_text(secrets.token_hex(32))
    return bytes.fromhex(path.read_text().strip())


def share_key(secret: bytes, run_id: str) -> str:
    """The read-only key of run ``run_id``: HMAC-SHA256 under ``secret``, URL-safe."""
    return hmac.new(secret, run_id.encode(), hashlib.sha256).hexdigest()[:32]


class Authenticator:
    """The valid tokens and the read-only keys' secret.

    Args:
        tokens: the valid tokens (empty: no access control).
        secret: the read-only keys' secret, or None when they are off.
    """

    def __init__(self, tokens: list[str], secret: bytes | None = None) -> None:
        self.tokens = [t.encode() for t in tokens]
        self.secret = secret

    @property
    def on(self) -> bool:
        """Whether the server wants a token."""
        return bool(self.tokens)

    @property
    def dashboard_gate(self) -> str | None:
        """The word the dashboard's pages hand their websocket session; None without tokens.

        viser listens on a loopback port of its own, which any user of this machine could
        open without a token. The pages (served behind the token) leave this word in the
        browser's localStorage and a session without it gets no dashboard. It follows from
        the tokens (a keyed hash: a page open across a restart still carries the right one)
        and tells nothing of them.
        """
        if not self.tokens:
            return None
        key = b"\0".join(sorted(self.tokens))
        return hmac.new(key, b"kdmr dashboard gate", hashlib.sha256).hexdigest()

    def valid(self, token: str | None) -> bool:
        """Whether ``token`` is one of the tokens (constant time: every one is compared)."""
        given = (token or "").encode()
        matched = False
        for t in self.tokens:
            matched |= hmac.compare_digest(given, t)
        return matched and bool(token)

    def keyed(self, path: str, query: dict[str, list[str]]) -> bool:
        """Whether ``query`` holds the read-only key of the run ``path`` names."""
        match = _KEYED.match(path)
        key = (query.get("key") or [""])[0]
        if self.secret is None or match is None or not key:
            return False
        run_id = match.group(2) or match.group(4)
        return hmac.compare_digest(key, share_key(self.secret, run_id))


class TokenAuth:
    """ASGI middleware: refuse requests without a valid token (see the module docstring).

    Args:
        app: the app.
        auth: the tokens and the keys' secret.
    """

    def __init__(self, app: ASGIApp, auth: Authenticator) -> None:
        self.app = app
        self.auth = auth

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        """Pass authorised requests on; answer the others 401 (or send browsers to log in)."""
        if scope["type"] not in ("http", "websocket") or not self.auth.on:
            await self.app(scope, receive, send)
            return
        root = scope.get("root_path", "")
        path = scope["path"][len(root):] if scope["path"].startswith(root) else scope["path"]
        headers = {k.lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        bearer = headers.get(b"authorization", "")
        token = bearer[7:].strip() if bearer.lower().startswith("bearer ") else _cookie(
            headers.get(b"cookie", ""))
        access = "token" if self.auth.valid(token) else "open" if path in OPEN_PATHS else None
        if access is None and scope["type"] == "http" and scope.get("method") in ("GET", "HEAD"):
            access = "key" if self.auth.keyed(path, query) else None
        if access is not None:
            scope.setdefault("state", {})["access"] = access  # request.state.access
            await self.app(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await _refuse_websocket(scope, send)
        elif "text/html" in headers.get(b"accept", "") and scope.get("method") == "GET":
            target = quote(root + path + ("?" + scope["query_string"].decode("latin-1")
                                          if scope.get("query_string") else ""), safe="/?=&")
            await _send(send, 303, b"", [(b"location", f"{root}/login?next={target}".encode())])
        else:
            body = problem_bytes(401, "unauthorized", [{
                "field": "authorization", "loc": ["header", "authorization"],
                "msg": "this server wants a token: Authorization: Bearer <token>",
                "type": "unauthorized"}], root + path)
            await _send(send, 401, body, [(b"content-type", PROBLEM_JSON.encode()),
                                          (b"www-authenticate", b'Bearer realm="kdmr"')])


def _cookie(header: str) -> str | None:
    for part in header.split(";"):
        name, _, value = part.strip().partition("=")
        if name == COOKIE:
            return value
    return None


async def _send(send: Any, status: int, body: bytes, headers: list[tuple[bytes, bytes]]) -> None:
    await send({"type": "http.response.start", "status": status,
                "headers": [*headers, (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


async def _refuse_websocket(scope: Scope, send: Any) -> None:
    """401 before the handshake where the server can say so, else a policy close."""
    if "websocket.http.response" in scope.get("extensions", {}):
        await send({"type": "websocket.http.response.start", "status": 401,
                    "headers": [(b"content-length", b"0")]})
        await send({"type": "websocket.http.response.body", "body": b""})
    else:
        await send({"type": "websocket.close", "code": 1008})


def login_page(root_path: str, next_path: str, failed: bool = False) -> str:
    """The login form: one token field; it posts to ``/login``."""
    note = "<p style='color:#c92a2a'>That token is not valid.</p>" if failed else ""
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>KDMR Tuner: log in</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>body {{ font-family: system-ui, sans-serif; max-width: 24rem; margin: 4rem auto; }}
input {{ width: 100%; padding: 0.4rem; margin: 0.4rem 0; }}</style></head>
<body><h1>KDMR Tuner</h1><p>This server wants an access token.</p>{note}
<form method="post" action="{escape(root_path)}/login">
<input type="hidden" name="next" value="{escape(next_path)}">
<label>token <input type="password" name="token" autocomplete="current-password" autofocus>
</label><input type="submit" value="Log in"></form></body></html>
"""


def safe_next(root_path: str, value: str | None) -> str:
    """A local path to return to after logging in (never another site)."""
    if value and value.startswith("/") and not value.startswith("//") and "\\" not in value:
        return value
    return (root_path or "") + "/"
