"""The Design tab in a real browser: charts drawn, the table following the slider, and the
downloaded C header equal to the REST export and compiling."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import httpx
import pytest
from browser import browser_pages, ready_run, set_slider
from conftest import LiveServer

pytestmark = [pytest.mark.browser, pytest.mark.server]
SHOTS = Path(__file__).resolve().parents[1] / "build" / "screenshots"

_VISIBLE_CHARTS = """() => [...document.querySelectorAll('.uplot')]
    .filter((u) => u.offsetWidth > 0 && u.offsetHeight > 0)
    .map((u) => u.querySelector('.u-title') ? u.querySelector('.u-title').innerText : '')"""


def test_design_tab_follows_r_f_and_downloads_a_header_that_compiles(
        live_server: LiveServer, api: httpx.Client, tmp_path: Path) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    with browser_pages(1) as (page,):
        page.goto(live_server.url + "/")
        first = ready_run(page)
        page.get_by_role("button", name="Pause").click()
        page.get_by_role("tab", name="Design").click()
        page.wait_for_function("() => document.body.innerText.includes('RHP zero of v/f at "
                               "+4.994')")
        titles = page.evaluate(_VISIBLE_CHARTS)
        assert titles == ["s-plane", "|L(jω)| [dB]", "∠L(jω) [deg]"]  # only the Design tab's
        base = api.post("/api/v1/runs", json={"preset": "paper-fig5"},
                        params={"output_hz": 1}).json()
        assert base["id"] == first
        pm = f"PM {base['lqr']['pitch']['margins'][0]['phase_margin_deg']:.1f}°"
        page.wait_for_function("t => document.body.innerText.includes(t)", arg=pm)
        page.screenshot(path=str(SHOTS / "design_tab.png"))

        set_slider(page, "log10 R f", -3, nth=0)  # pitch force weight 3e-5 -> 1e-3
        second = ready_run(page, not_id=first)
        moved = api.post("/api/v1/runs", json={"preset": "paper-fig5", "pitch": {
            "R": [[1e-3, 0.0], [0.0, 100.0]]}}, params={"output_hz": 1}).json()
        assert moved["id"] == second
        slow = f"{moved['lqr']['pitch']['poles'][0]['re']:.4g}"
        page.wait_for_function("t => document.body.innerText.includes(t)", arg=slow)
        assert "RHP zero of v/f at +4.994" in page.inner_text("body")  # the zero stays
        page.screenshot(path=str(SHOTS / "design_tab_r_f.png"))

        with page.expect_download() as download:
            page.get_by_role("button", name="Download gains").click()
        assert download.value.suggested_filename == f"kdmr-gains-{second}.h"
        header = Path(download.value.path()).read_text()
    assert header == api.get(f"/api/v1/runs/{second}/gains.h").text
    gcc = shutil.which("gcc")
    assert gcc
    (tmp_path / "kdmr_gains.h").write_text(header)
    (tmp_path / "main.c").write_text('#include "kdmr_gains.h"\nint main(void) {\n'
                                     "    const double x[3] = {0.1, 0.01, 0.0};\n"
                                     "    double u[2];\n    kdmr_pitch_control(x, 1.0, u);\n"
                                     "    return u[0] != 0.0 ? 0 : 1;\n}\n")
    build = subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror",
                            "main.c", "-o", "prog"], cwd=tmp_path, capture_output=True,
                           text=True)
    assert build.returncode == 0, build.stderr
    assert subprocess.run([str(tmp_path / "prog")], check=False).returncode == 0
