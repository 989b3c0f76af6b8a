"""The offline copy of a run: one HTML file that plays from disk with no server and no network."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from browser import browser_pages

from tests.conftest import LiveServer

pytestmark = [pytest.mark.server, pytest.mark.browser]


def test_offline_copy_opens_from_disk_with_the_server_stopped(tmp_path: Path) -> None:
    server = LiveServer(tmp_path / "data")
    try:
        posted = httpx.post(f"{server.url}/api/v1/runs", timeout=60,
                            json={"preset": "paper-fig5-left", "duration_s": 3.0}).json()
        copy = httpx.get(f"{server.url}/r/{posted['id']}/offline.html", timeout=60)
    finally:
        server.stop()
    assert copy.status_code == 200 and copy.headers["content-type"].startswith("text/html")
    assert f'filename="kdmr-run-{posted["id"]}.html"' in copy.headers["content-disposition"]
    path = tmp_path / "run.html"
    path.write_bytes(copy.content)
    outside: list[str] = []
    with browser_pages() as (page,):
        page.on("request", lambda r: outside.append(r.url) if not r.url.startswith(
            ("file:", "data:", "blob:", "about:")) else None)
        page.goto(path.as_uri())
        text = page.inner_text("#panel")
        assert posted["id"] in text and "offline copy" in text
        peak = posted["metrics"]["pitch"]["peak_accel_g"]
        assert "peak_accel_g" in text and f"{peak:.6g}" in text
        assert page.locator("#panel svg polyline").count() >= 8  # the charts are drawn
        view = page.frame_locator("#view")
        view.locator("canvas").first.wait_for(timeout=60_000)  # viser's 3D view, from the file
        page.wait_for_timeout(3000)  # let the recording play a while
        page.screenshot(path=str(tmp_path / "offline.png"))
        Path("/tmp/kdmr-offline-copy.png").write_bytes((tmp_path / "offline.png").read_bytes())
    assert outside == [], outside  # no request left the file
