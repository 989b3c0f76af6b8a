"""Access control: with a token configured every route and the dashboard's websocket refuse a
request without it (401) and serve one with it; the login page sets an HttpOnly, SameSite
cookie; a read-only key opens its one run and nothing else."""

from __future__ import annotations

import hashlib
import hmac
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import viser
from fastapi.routing import APIRoute, APIWebSocketRoute
from fastapi.testclient import TestClient
from starlette.routing import WebSocketRoute
from starlette.testclient import WebSocketDenialResponse

from server.auth import read_tokens
from server.config import Settings
from server.main import create_app

TOKEN = "team-token-0123456789abcdef"
OTHER = "another-token-9876543210fedcba"
BEARER = {"Authorization": f"Bearer {TOKEN}"}
OPEN = {"/healthz", "/login"}
VISER = [f"viser-v{viser.__version__}"]


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """The app with two tokens (one given, one from a file) and read-only keys on."""
    data = tmp_path_factory.mktemp("guarded")
    token_file = data / "tokens"
    token_file.write_text(f"# the team's tokens\n{OTHER}\n")
    settings = Settings(data_dir=data, auth_token=[TOKEN], auth_token_file=token_file,
                        share_keys=True)
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.fixture(scope="module")
def stored(guarded: TestClient) -> tuple[str, str]:
    """Two stored runs' ids."""
    ids = [guarded.post("/api/v1/runs", json={"duration_s": d}, headers=BEARER).json()["id"]
           for d in (1.0, 1.5)]
    return ids[0], ids[1]


def _concrete(path: str, run_id: str) -> str:
    return re.sub(r"\{study_id\}", "aaaaaaaaaaaaaaaa",
                  re.sub(r"\{(run_id|rid)\}", run_id, path))


def _routes(routes: list[Any]) -> Iterator[Any]:
    """Every route, those of included routers too (no prefixes are used)."""
    for route in routes:
        inner = getattr(route, "original_router", None)
        yield from _routes(inner.routes) if inner is not None else [route]


def _http_routes(client: TestClient) -> list[tuple[str, str]]:
    found = []
    for route in _routes(client.app.routes):  # type: ignore[attr-defined]
        if isinstance(route, APIRoute):
            found += [(method, route.path) for method in sorted(route.methods - {"HEAD"})]
    return found


def test_every_route_refuses_a_request_without_a_token_and_serves_one_with_it(
        guarded: TestClient, stored: tuple[str, str]) -> None:
    routes = _http_routes(guarded)
    assert len(routes) > 20  # the whole API, the pages, the dashboard
    spare = guarded.post("/api/v1/runs", json={"duration_s": 0.7}, headers=BEARER).json()["id"]
    for method, template in routes:
        # DELETE really deletes: it gets a run of its own, the others keep theirs
        path = _concrete(template, spare if method == "DELETE" else stored[0])
        bare = guarded.request(method, path, json={} if method != "GET" else None,
                               headers={"accept": "application/json"})
        if template in OPEN:
            assert bare.status_code in (200, 401), (method, path)  # 401: a wrong login
            continue
        assert bare.status_code == 401, (method, path, bare.status_code)
        assert bare.headers["www-authenticate"].startswith("Bearer")
        problem = bare.json()
        assert problem["status"] == 401 and problem["errors"][0]["field"] == "authorization"
        for token in (TOKEN, OTHER):
            good = guarded.request(method, path, json={} if method != "GET" else None,
                                   headers={"Authorization": f"Bearer {token}"})
            assert good.status_code not in (401, 403) and good.status_code < 500, (
                method, path, good.status_code)


def test_a_wrong_token_is_refused_and_never_echoed(guarded: TestClient) -> None:
    wrong = TOKEN[:-1] + "X"
    answer = guarded.get("/api/v1/runs", headers={"Authorization": f"Bearer {wrong}"})
    assert answer.status_code == 401
    assert wrong not in answer.text and TOKEN not in answer.text
    assert TOKEN not in repr(Settings(auth_token=[TOKEN]))


def test_the_websocket_is_refused_without_the_token_and_relayed_with_it(
        guarded: TestClient, stored: tuple[str, str]) -> None:
    websockets = [r.path for r in _routes(guarded.app.routes)  # type: ignore[attr-defined]
                  if isinstance(r, (WebSocketRoute, APIWebSocketRoute))]
    assert "/" in websockets and "/r/{rid}" in websockets
    for template in websockets:
        path = _concrete(template, stored[0])
        with pytest.raises(WebSocketDenialResponse) as refused:
            with guarded.websocket_connect(path, subprotocols=VISER):
                pass
        assert refused.value.status_code == 401
        with guarded.websocket_connect(path, subprotocols=VISER, headers=BEARER) as ws:
            assert ws.receive_bytes()  # viser's first message, through the relay


def test_a_browser_logs_in_once_and_the_cookie_opens_the_dashboard(
        guarded: TestClient, stored: tuple[str, str]) -> None:
    page = guarded.get(f"/r/{stored[0]}", headers={"accept": "text/html"},
                       follow_redirects=False)
    assert page.status_code == 303
    assert page.headers["location"] == f"/login?next=/r/{stored[0]}"
    form = guarded.get(page.headers["location"])
    assert form.status_code == 200 and 'type="password"' in form.text
    failed = guarded.post("/login", data={"token": "not-the-token-at-all", "next": "/"},
                          follow_redirects=False)
    assert failed.status_code == 401 and "set-cookie" not in failed.headers
    away = guarded.post("/login", data={"token": TOKEN, "next": "//evil.example/"},
                        follow_redirects=False)
    assert away.headers["location"] == "/"  # never sends the browser to another site
    logged = guarded.post("/login", data={"token": TOKEN, "next": f"/r/{stored[0]}"},
                          follow_redirects=False)
    assert logged.status_code == 303 and logged.headers["location"] == f"/r/{stored[0]}"
    cookie = logged.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=lax" in cookie
    session = logged.cookies["kdmr_session"]
    guarded.cookies.clear()
    guarded.cookies.set("kdmr_session", session)
    opened = guarded.get(f"/r/{stored[0]}")
    assert opened.status_code == 200 and "viser-user:run" in opened.text
    guarded.cookies.clear()


def _key(data_dir: Path, run_id: str) -> str:
    secret = bytes.fromhex((data_dir / "share-secret").read_text().strip())
    return hmac.new(secret, run_id.encode(), hashlib.sha256).hexdigest()[:32]


def test_a_read_only_link_opens_only_its_run(guarded: TestClient,
                                             stored: tuple[str, str]) -> None:
    one, other = stored
    body = guarded.get(f"/api/v1/runs/{one}", headers=BEARER).json()
    link = body["read_only_url"]
    data_dir = Path(guarded.app.state.settings.data_dir)  # type: ignore[attr-defined]
    key = _key(data_dir, one)  # the HMAC of the id under the data folder's secret
    assert link == f"{body['share_url']}?key={key}"
    assert (data_dir / "share-secret").stat().st_mode & 0o077 == 0
    page = guarded.get(f"/r/{one}?key={key}")
    assert page.status_code == 200 and "<iframe" in page.text  # the offline page, no token
    for path in (f"/api/v1/runs/{one}", f"/api/v1/runs/{one}/series.csv",
                 f"/api/v1/runs/{one}/metrics.csv", f"/r/{one}/summary"):
        assert guarded.get(f"{path}?key={key}").status_code == 200, path
    for path in (f"/r/{other}", f"/api/v1/runs/{other}", "/api/v1/runs", "/",
                 f"/api/v1/runs/{one}/gains.h", "/api/v1/defaults"):
        assert guarded.get(f"{path}?key={key}").status_code == 401, path
    assert guarded.post(f"/api/v1/runs?key={key}", json={}).status_code == 401
    assert guarded.get(f"/r/{one}?key={'0' * 32}").status_code == 401
    with pytest.raises(WebSocketDenialResponse):
        with guarded.websocket_connect(f"/r/{one}?key={key}"):
            pass


def test_short_tokens_and_unreadable_token_files_are_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="at least 16 characters"):
        read_tokens(["short"], None)
    with pytest.raises(ValueError, match=str(tmp_path / "missing")):
        read_tokens([], tmp_path / "missing")
    assert Settings(auth_token="single-token-0123456789").tokens == ["single-token-0123456789"]


def _gate_word(page: str) -> str | None:
    found = re.search(r'"viser-user:gate", "([0-9a-f]{64})"', page)
    return found.group(1) if found else None


def test_visers_own_port_gives_no_dashboard_without_the_pages_word(
        guarded: TestClient, stored: tuple[str, str]) -> None:
    """viser listens on a loopback port of its own that any local user can open: a client
    there without the word the token-guarded pages leave gets the refusal, no session; with
    the word from the page it gets the dashboard. The word is not a token."""
    from viser_protocol import ViserTestClient

    page = guarded.get("/", headers=BEARER).text
    word = _gate_word(page)
    assert word is not None and TOKEN not in page and OTHER not in page
    assert _gate_word(guarded.get(f"/r/{stored[0]}", headers=BEARER).text) == word
    direct = f"ws://127.0.0.1:{guarded.app.state.viser_port}/"  # type: ignore[attr-defined]
    stranger = ViserTestClient(direct)
    try:
        stranger.pump(1.0)
        assert stranger.markdown_with("opens at the server's address") is not None
        assert stranger.markdown_with("**ready**") is None
        assert not any(e.get("label") == "Preset" for e in stranger.gui.values())
    finally:
        stranger.close()
    wrong = ViserTestClient(direct, local_storage={"gate": "0" * 64})
    try:
        wrong.pump(1.0)
        assert wrong.markdown_with("opens at the server's address") is not None
    finally:
        wrong.close()
    member = ViserTestClient(direct, local_storage={"gate": word})
    try:
        member.wait_for(lambda: member.markdown_with("**ready**") is not None, timeout_s=60)
        assert member.markdown_with("opens at the server's address") is None
    finally:
        member.close()


def test_without_tokens_the_pages_carry_no_gate(api: TestClient) -> None:
    assert _gate_word(api.get("/").text) is None
