"""The ``kdmr`` command line gives the same runs and gains as the REST API."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import httpx
import pytest
from cli_runner import KDMR, kdmr
from conftest import LiveServer

pytestmark = pytest.mark.server


def kdmr_process(*args: str, cwd: Path,
                 env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """The installed ``kdmr`` script in a new process (for what only a fresh process shows)."""
    return subprocess.run([KDMR, *args], cwd=cwd, capture_output=True, text=True, timeout=120,
                          env={**os.environ, **(env or {})})


def test_run_file_equals_post(tmp_path: Path, api: httpx.Client) -> None:
    scenario = {"preset": "paper-fig6", "pitch": {"R": [[1e-4, 0], [0, 100]]},
                "duration_s": 3.0}
    (tmp_path / "s.yaml").write_text(
        "preset: paper-fig6\npitch:\n  R: [[1e-4, 0], [0, 100]]\nduration_s: 3\n")
    done = kdmr("run", "s.yaml", "-o", "out.json", "--data-dir", "data", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "peak |a| [g]" in done.stdout
    ours = json.loads((tmp_path / "out.json").read_text())
    theirs = api.post("/api/v1/runs", json=scenario).json()
    for key in ("id", "model_version", "scenario", "metrics", "series", "lqr"):
        assert ours[key] == theirs[key], key
    assert f"run {theirs['id']}" in done.stdout


def test_exported_yaml_runs_back_to_the_same_run(tmp_path: Path, api: httpx.Client) -> None:
    posted = api.post("/api/v1/runs", json={"roll": {"R": [[2e-5, 0], [0, 4e-5]]},
                                            "duration_s": 2.0}).json()
    text = api.get(f"/api/v1/runs/{posted['id']}/scenario.yaml").text
    (tmp_path / "tuned.yaml").write_text(text)
    done = kdmr("run", "tuned.yaml", "-o", "series.csv", "--data-dir", "d", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"run {posted['id']}" in done.stdout
    assert (tmp_path / "series.csv").read_bytes() == api.get(
        f"/api/v1/runs/{posted['id']}/series.csv").content


def test_lqr_json_equals_the_rest_design(tmp_path: Path, api: httpx.Client) -> None:
    done = kdmr("lqr", "--preset", "relaxed-zmp", "--axis", "roll", "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rest = api.post("/api/v1/lqr", json={"axis": "roll", "preset": "relaxed-zmp"}).json()
    assert json.loads(done.stdout) == rest
    text = kdmr("lqr", "--preset", "fixed-zmp", cwd=tmp_path).stdout
    assert "K =" in text and "zeros of v/f" in text and "4.994" in text  # +-sqrt(g/l)


@pytest.mark.parametrize("content,field", [
    ("pitch:\n  Q: [[1, 2, 0], [0, 0, 0], [0, 0, 0]]\n", "pitch.Q"),
    ("duration_s: -1\n", "duration_s"),
    ("bogus: 1\n", "bogus"),
    ("- 1\n- 2\n", "file"),
    ("pitch: {R: [[1, 0]\n", "file"),
])
def test_bad_scenario_file_names_the_field(tmp_path: Path, content: str, field: str) -> None:
    (tmp_path / "bad.yaml").write_text(content)
    done = kdmr("run", "bad.yaml", "--data-dir", "d", cwd=tmp_path)
    assert done.returncode != 0
    assert field in done.stderr and "Traceback" not in done.stderr


def test_data_dir_from_the_environment(tmp_path: Path, live_server: LiveServer) -> None:
    (tmp_path / "s.json").write_text('{"duration_s": 1.0}')
    done = kdmr("run", "s.json", cwd=tmp_path, env={"KDMR_DATA_DIR": str(tmp_path / "envdir"),
                                                    "KDMR_PUBLIC_URL": "https://k.example"})
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "envdir" / "runs.sqlite3").exists()
    assert "https://k.example/r/" in done.stdout


def test_urdf_command_prints_what_the_api_serves(tmp_path: Path, api: httpx.Client) -> None:
    done = kdmr("urdf", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stdout == api.get("/api/v1/robot.urdf").text
    assert done.stdout.startswith("<?xml") and "<robot" in done.stdout


def test_run_prints_the_arm_too(tmp_path: Path) -> None:
    (tmp_path / "s.yaml").write_text("duration_s: 2\n")
    done = kdmr("run", "s.yaml", "--data-dir", "d", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "EE error x / y / z [mm]" in done.stdout and "arm status" in done.stdout


def test_warm_up_fills_the_numba_cache_it_is_given(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    done = kdmr_process("warm-up", cwd=tmp_path, env={"NUMBA_CACHE_DIR": str(cache)})
    assert done.returncode == 0, done.stderr
    assert any(p.suffix == ".nbi" for p in cache.rglob("*"))  # numba's cache index files
