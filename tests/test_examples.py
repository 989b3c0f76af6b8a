"""The scripts in examples/ run against a live server (this is how CI runs them)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from tests.conftest import LiveServer

pytestmark = pytest.mark.server

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_curl_walkthrough(live_server: LiveServer) -> None:
    assert shutil.which("curl"), "the walk-through needs curl"
    done = subprocess.run(["bash", str(EXAMPLES / "curl_walkthrough.sh"), live_server.url],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    rid = re.search(r"^id +([a-z2-7]{16})$", done.stdout, re.M)
    assert rid, done.stdout
    assert httpx.get(f"{live_server.url}/api/v1/runs/{rid[1]}").json()["scenario"][
        "preset"] == "paper-fig5-left"
    assert "6001 rows" in done.stdout
    assert [int(code) for code in re.findall(r"\}  -> (\d{3})$", done.stdout, re.M)] == [
        404, 422, 422]


def test_compare_presets(live_server: LiveServer) -> None:
    done = subprocess.run([sys.executable, str(EXAMPLES / "compare_presets.py"),
                           "--url", live_server.url],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "FAIL" not in done.stdout and done.stdout.count("\nok ") == 5
    links = dict(re.findall(r"^(\S+) +id \S+ +share_url (\S+)$", done.stdout, re.M))
    assert set(links) == {"fixed-zmp", "relaxed-zmp"}
    for preset, url in links.items():
        rid = url.rsplit("/", 1)[1]
        page = httpx.get(url)  # the dashboard, told which run to open
        assert page.status_code == 200 and f'"viser-user:run", "{rid}"' in page.text
        summary = httpx.get(url + "/summary")
        assert summary.status_code == 200 and preset in summary.text


def test_payload_robustness(live_server: LiveServer) -> None:
    done = subprocess.run([sys.executable, str(EXAMPLES / "payload_robustness.py"),
                           "--url", live_server.url, "--samples", "64"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    sid = re.search(r"study ([a-z2-7]{16}): done, 64 members", done.stdout).group(1)
    summary = httpx.get(f"{live_server.url}/api/v1/studies/{sid}").json()["summary"]
    for line in re.findall(r"^(pitch\.\S+|arm\.\S+) +(.+)$", done.stdout, re.M):
        name, cells = line
        if name.startswith(("pitch.", "arm.")) and "SRC" not in cells:
            printed = [float(c) for c in cells.split()]
            stats = summary[name]
            assert printed == pytest.approx([stats[c] for c in ("mean", "p5", "p50", "p95",
                                                                "worst")], rel=1e-3)
            assert printed[1] <= printed[2] <= printed[3]  # p5 <= p50 <= p95
