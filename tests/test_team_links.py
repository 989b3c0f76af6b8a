"""Links a teammate can open: built from the address the reader used, forwarded headers
honoured from trusted proxies only, and the whole product behind a real nginx under /kdmr/."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from browser import browser_pages, ready_run, share
from conftest import LiveServer, free_port
from fastapi.testclient import TestClient

from kdmr_client import ApiError, Client
from server.config import Settings
from server.main import create_app

NGINX = "/usr/sbin/nginx"
RUN = {"duration_s": 1.0}
pytestmark = pytest.mark.server


@pytest.fixture(scope="module")
def open_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """``kdmr serve --host 0.0.0.0`` with no token and no public URL, as a team starts it."""
    data = tmp_path_factory.mktemp("team")
    server = LiveServer(data, "--host", "0.0.0.0", stderr=data / "stderr.txt")
    yield server
    server.stop()


def test_a_server_on_every_address_links_with_the_address_it_was_reached_at(
        open_server: LiveServer) -> None:
    base = f"http://127.0.0.2:{open_server.port}"  # another address of this machine
    with httpx.Client(base_url=base, timeout=60) as other:
        body = other.post("/api/v1/runs", json=RUN).json()
        assert body["share_url"] == f"{base}/r/{body['id']}"
        assert other.get("/api/v1/runs").json()["items"][0]["share_url"].startswith(base + "/r/")
        assert other.get(body["share_url"]).status_code == 200  # it opens there
        summary = other.get(f"/r/{body['id']}/summary").text
        assert f"{base}/api/v1/runs/{body['id']}/scenario.yaml" in summary
    with httpx.Client(base_url=open_server.url, timeout=60) as local:
        again = local.get(f"/api/v1/runs/{body['id']}").json()
        assert again["share_url"] == f"{open_server.url}/r/{body['id']}"


def test_binding_every_address_without_a_token_warns_at_start(open_server: LiveServer) -> None:
    warning = (open_server.data_dir / "stderr.txt").read_text()
    assert "WARNING: 0.0.0.0 is reachable from other machines and no access token" in warning


def test_forwarded_headers_count_only_from_trusted_proxies(open_server: LiveServer) -> None:
    spoof = {"X-Forwarded-Host": "evil.example", "X-Forwarded-Proto": "https",
             "X-Forwarded-Prefix": "/phish"}
    rid = httpx.post(f"{open_server.url}/api/v1/runs", json=RUN, timeout=60).json()["id"]
    # from 127.0.0.3 (not a trusted proxy: the default trusts 127.0.0.1 only): ignored
    untrusted = httpx.HTTPTransport(local_address="127.0.0.3")
    with httpx.Client(transport=untrusted, timeout=60) as client:
        url = f"http://127.0.0.2:{open_server.port}/api/v1/runs/{rid}"
        assert client.get(url, headers=spoof).json()["share_url"] == (
            f"http://127.0.0.2:{open_server.port}/r/{rid}")
    # from 127.0.0.1, a trusted proxy: honoured
    trusted = httpx.get(f"{open_server.url}/api/v1/runs/{rid}", headers=spoof, timeout=60)
    assert trusted.json()["share_url"] == f"https://evil.example/phish/r/{rid}"


def test_a_public_url_wins_over_the_address_reached_at(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, public_url="https://tools.example.org/kdmr/")
    with TestClient(create_app(settings, dashboard=False),
                    base_url="http://10.1.2.3:8000") as client:
        body = client.post("/api/v1/runs", json=RUN).json()
        assert body["share_url"] == f"https://tools.example.org/kdmr/r/{body['id']}"


def test_a_root_path_serves_the_api_and_its_docs_under_it(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, root_path="/team/")
    with TestClient(create_app(settings, dashboard=False),
                    base_url="http://tools.example.org") as client:
        body = client.post("/team/api/v1/runs", json=RUN).json()
        assert body["share_url"] == f"http://tools.example.org/team/r/{body['id']}"
        assert client.get(f"/team/r/{body['id']}").status_code == 200
        docs = client.get("/team/docs").text
        assert "/team/openapi.json" in docs
        assert client.get("/team/openapi.json").json()["info"]["title"]


def _nginx_config(folder: Path, port: int, upstream: int) -> Path:
    """A reverse proxy that serves the app at /kdmr/ (prefix stripped, X-Forwarded-*)."""
    for name in ("body", "proxy", "fastcgi", "uwsgi", "scgi"):
        (folder / name).mkdir(exist_ok=True)
    config = folder / "nginx.conf"
    config.write_text(f"""
daemon off;
worker_processes 1;
pid {folder}/nginx.pid;
error_log {folder}/error.log warn;
events {{ worker_connections 256; }}
http {{
    access_log off;
    client_body_temp_path {folder}/body;
    proxy_temp_path {folder}/proxy;
    fastcgi_temp_path {folder}/fastcgi;
    uwsgi_temp_path {folder}/uwsgi;
    scgi_temp_path {folder}/scgi;
    map $http_upgrade $connection_upgrade {{ default upgrade; '' close; }}
    server {{
        listen 127.0.0.1:{port};
        location /kdmr/ {{
            proxy_pass http://127.0.0.1:{upstream}/;
            proxy_http_version 1.1;
            proxy_set_header Upgrade $http_upgrade;
            proxy_set_header Connection $connection_upgrade;
            proxy_set_header Host $http_host;
            proxy_set_header X-Forwarded-Proto $scheme;
            proxy_set_header X-Forwarded-For $proxy_add_x_forwarded_for;
            proxy_set_header X-Forwarded-Prefix /kdmr;
            proxy_buffering off;
            proxy_read_timeout 300s;
        }}
    }}
}}
""")
    return config


@pytest.fixture()
def proxy(tmp_path: Path, open_server: LiveServer) -> Iterator[str]:
    """Debian's nginx in front of the server; the address it serves the app at."""
    port = free_port()
    config = _nginx_config(tmp_path, port, open_server.port)
    nginx = subprocess.Popen([NGINX, "-p", str(tmp_path), "-c", str(config),
                              "-e", str(tmp_path / "error.log")])
    url = f"http://127.0.0.1:{port}/kdmr"
    try:
        deadline = time.monotonic() + 20
        while True:
            try:
                if httpx.get(f"{url}/healthz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert nginx.poll() is None and time.monotonic() < deadline, (
                (tmp_path / "error.log").read_text())
            time.sleep(0.1)
        yield url
    finally:
        nginx.terminate()
        nginx.wait(timeout=15)


@pytest.mark.browser
def test_behind_nginx_under_a_sub_path_the_dashboard_api_docs_and_links_work(
        proxy: str) -> None:
    body = httpx.post(f"{proxy}/api/v1/runs", json=RUN, timeout=60).json()
    assert body["share_url"] == f"{proxy}/r/{body['id']}"
    docs = httpx.get(f"{proxy}/docs", timeout=60).text
    assert "/kdmr/openapi.json" in docs
    assert httpx.get(f"{proxy}/openapi.json", timeout=60).json()["paths"]
    with browser_pages(2) as (page, teammate):
        page.goto(f"{proxy}/")
        shown = ready_run(page)  # its websocket came through the proxy: the run is drawn
        link = share(page)
        assert link.startswith(f"{proxy}/r/{shown}?view=") and "websocket" not in link
        teammate.goto(link)
        assert ready_run(teammate) == shown


TOKEN = "team-token-0123456789abcdef"


@pytest.fixture(scope="module")
def guarded_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A team's server: every address, a token, read-only links on."""
    data = tmp_path_factory.mktemp("guarded")
    server = LiveServer(data, "--host", "0.0.0.0", "--share-keys",
                        env={"KDMR_AUTH_TOKEN": TOKEN}, stderr=data / "stderr.txt")
    yield server
    server.stop()


def test_the_python_client_sends_the_token(guarded_server: LiveServer) -> None:
    with Client(guarded_server.url, token=TOKEN) as kdmr:
        run = kdmr.run({"duration_s": 1.0})
        assert kdmr.get(run.id).id == run.id
    with Client(guarded_server.url, token="") as anonymous, pytest.raises(ApiError) as refused:
        anonymous.get(run.id)
    assert refused.value.status == 401 and refused.value.fields == ["authorization"]
    warning = (guarded_server.data_dir / "stderr.txt").read_text()
    assert "WARNING" not in warning and TOKEN not in warning


@pytest.mark.browser
def test_a_teammate_logs_in_once_and_a_read_only_link_needs_no_login(
        guarded_server: LiveServer) -> None:
    base = f"http://127.0.0.2:{guarded_server.port}"
    with Client(base, token=TOKEN) as kdmr:
        stored = kdmr.run({"duration_s": 1.0})
    assert stored.read_only_url is not None
    with browser_pages(2) as (page, viewer):
        page.goto(f"{base}/")
        page.wait_for_url("**/login?next=/")
        page.fill("input[name=token]", TOKEN)
        page.click("input[type=submit]")
        shown = ready_run(page)  # the cookie opened the dashboard and its websocket
        link = share(page)
        assert link.startswith(f"{base}/r/{shown}?view=")
        viewer.goto(stored.read_only_url)  # no token, no login: the run's own page
        viewer.wait_for_function(f"document.body.innerText.includes('{stored.id}')")
        assert "peak_accel_g" in viewer.inner_text("#panel")
        assert "/login" not in viewer.url
        viewer.goto(f"{base}/api/v1/runs")
        assert "/login" in viewer.url  # and nothing else of the server's
