"""Exposure over real ``kdmr serve`` processes: loopback by default, CORS off unless
configured, request bodies over the limit refused (413) before they are parsed."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from server.cli import build_parser, settings_from_args
from server.config import Settings
from server.schemas import ErrorOut
from tests.conftest import LiveServer

pytestmark = pytest.mark.server

LIMIT = 1 << 20  # the default max_body_bytes


def listening_addresses(port: int) -> set[str]:
    """Local addresses with a socket in LISTEN state on ``port`` (from /proc/net/tcp*)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                found.add(address)
    return found


def test_serve_binds_loopback_unless_told(live_server: LiveServer,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("KDMR_HOST", raising=False)
    # no --host and no KDMR_HOST: the settings `kdmr serve` builds bind loopback
    assert settings_from_args(build_parser().parse_args(["serve"])).host == "127.0.0.1"
    assert Settings().host == "127.0.0.1"
    assert Settings().cors_origins == []
    assert listening_addresses(live_server.port) == {"0100007F"}  # 127.0.0.1, nothing else


def test_cors_is_off_by_default(live_api: httpx.Client) -> None:
    r = live_api.get("/api/v1/presets", headers={"origin": "https://elsewhere.example"})
    assert r.status_code == 200
    assert not any(h.startswith("access-control-") for h in r.headers)
    preflight = live_api.options("/api/v1/runs", headers={
        "origin": "https://elsewhere.example", "access-control-request-method": "POST"})
    assert "access-control-allow-origin" not in preflight.headers


def test_cors_allows_only_the_configured_origins(tmp_path: Path) -> None:
    server = LiveServer(tmp_path, "--cors-origin", "https://tools.example.org")
    try:
        with httpx.Client(base_url=server.url, timeout=60) as api:
            ok = api.options("/api/v1/runs", headers={
                "origin": "https://tools.example.org", "access-control-request-method": "POST",
                "access-control-request-headers": "content-type"})
            assert ok.status_code == 200
            assert ok.headers["access-control-allow-origin"] == "https://tools.example.org"
            r = api.get("/healthz", headers={"origin": "https://tools.example.org"})
            assert r.headers["access-control-allow-origin"] == "https://tools.example.org"
            other = api.get("/healthz", headers={"origin": "https://evil.example"})
            assert "access-control-allow-origin" not in other.headers
    finally:
        server.stop()


def _assert_413(r: httpx.Response) -> None:
    assert r.status_code == 413, r.text[:200]
    error = ErrorOut.model_validate(r.json())
    assert error.errors[0].field == "body" and str(LIMIT) in error.message


def test_declared_length_over_the_limit_is_413(live_api: httpx.Client) -> None:
    _assert_413(live_api.post("/api/v1/runs", content=b" " * (LIMIT + 1),
                         headers={"content-type": "application/json"}))
    _assert_413(live_api.post("/api/v1/lqr", content=b"[" * (4 * LIMIT),
                         headers={"content-type": "application/json"}))


def test_streamed_body_over_the_limit_is_413(live_api: httpx.Client) -> None:
    """No Content-Length (chunked): refused once the bytes pass the limit."""

    def chunks() -> Iterator[bytes]:
        for _ in range(64):
            yield b" " * 65536

    r = live_api.post("/api/v1/runs", content=chunks(),
                      headers={"content-type": "application/json"})
    assert r.request.headers.get("transfer-encoding") == "chunked"
    _assert_413(r)


def test_bodies_within_the_limit_pass_whole(live_api: httpx.Client) -> None:
    """A body just under the limit (padded JSON), streamed or not, reaches the app intact."""
    body = b'{"duration_s": 0.25}'
    padded = body[:-1] + b" " * (LIMIT - len(body)) + b"}"
    assert len(padded) == LIMIT
    for content in (padded, iter([padded[:1000], padded[1000:]])):
        r = live_api.post("/api/v1/runs", content=content,
                     headers={"content-type": "application/json"})
        assert r.status_code in (200, 201), r.text[:200]  # new, then stored already
        assert r.json()["scenario"]["duration_s"] == 0.25
    health = live_api.get("/healthz")  # a GET without a body is untouched
    assert health.status_code == 200
