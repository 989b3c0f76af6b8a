"""``kdmr gains`` and ``kdmr lqr --Q --R --bryson`` give what the REST API gives."""

from __future__ import annotations

import json
from pathlib import Path

import httpx
import pytest
import yaml
from cli_runner import kdmr

TUNED = {"duration_s": 3.0, "pitch": {"R": [[1e-4, 0.0], [0.0, 100.0]], "controller": "discrete",
                                      "control_rate_hz": 200.0},
         "roll": {"Q": [[1.0, 0.0, 0.1], [0.0, 0.0, 0.0], [0.1, 0.0, 0.5]]}}


def test_gains_of_a_stored_run_equal_the_rest_export(tmp_path: Path, api: httpx.Client) -> None:
    (tmp_path / "tuned.json").write_text(json.dumps(TUNED))
    done = kdmr("run", "tuned.json", "--data-dir", "d", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rid = api.post("/api/v1/runs", json=TUNED).json()["id"]
    assert f"run {rid}" in done.stdout  # the same content-addressed run
    for fmt, suffix in (("c", ".h"), ("yaml", ".yaml"), ("matlab", ".m"), ("json", ".json"),
                        ("ros2", ".ros2.yaml")):
        out = kdmr("gains", rid, "--format", fmt, "--data-dir", "d", cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        assert out.stdout == api.get(f"/api/v1/runs/{rid}/gains{suffix}").text, fmt
    written = kdmr("gains", rid, "--format", "c", "--data-dir", "d", "-o", ".", cwd=tmp_path)
    assert written.returncode == 0 and (tmp_path / f"kdmr-gains-{rid}.h").exists()


def test_the_yaml_export_runs_unchanged_through_kdmr_run(tmp_path: Path,
                                                         api: httpx.Client) -> None:
    """The downloaded gains.yaml is a scenario file too: `kdmr run` in a fresh store gives the
    same run (id, metrics, lqr block) as the one it was exported from."""
    run = api.post("/api/v1/runs", json=TUNED).json()
    (tmp_path / "gains.yaml").write_text(api.get(f"/api/v1/runs/{run['id']}/gains.yaml").text)
    done = kdmr("run", "gains.yaml", "-o", "out.json", "--data-dir", "fresh", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    ours = json.loads((tmp_path / "out.json").read_text())
    assert ours["id"] == run["id"]
    assert ours["metrics"] == run["metrics"] and ours["lqr"] == run["lqr"]
    doc = yaml.safe_load((tmp_path / "gains.yaml").read_text())
    del doc["scenario"]
    (tmp_path / "bare.yaml").write_text(yaml.safe_dump(doc))
    bare = kdmr("run", "bare.yaml", "--data-dir", "fresh", cwd=tmp_path)
    assert bare.returncode != 0 and "scenario" in bare.stderr and "Traceback" not in bare.stderr


def test_gains_of_a_scenario_file(tmp_path: Path, api: httpx.Client) -> None:
    (tmp_path / "tuned.yaml").write_text(yaml.safe_dump(TUNED))
    done = kdmr("gains", "tuned.yaml", "--format", "matlab", "-o", ".", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rid = api.post("/api/v1/runs", json=TUNED).json()["id"]
    assert (tmp_path / "kdmr-gains-tuned.m").read_text() == api.get(
        f"/api/v1/runs/{rid}/gains.m").text
    for bad in ("nosuchfile.yaml", "ABC"):
        out = kdmr("gains", bad, cwd=tmp_path)
        assert out.returncode != 0 and "neither a scenario file nor a run id" in out.stderr


def test_lqr_takes_q_and_r(tmp_path: Path, api: httpx.Client) -> None:
    done = kdmr("lqr", "--axis", "roll", "--Q", "1,0,0.1,0,0,0,0.1,0,0.5",
                "--R", "[[1e-4, 0], [0, 1]]", "--control-rate-hz", "250", "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rest = api.post("/api/v1/lqr", json={
        "axis": "roll", "Q": [[1, 0, 0.1], [0, 0, 0], [0.1, 0, 0.5]], "R": [[1e-4, 0], [0, 1]],
        "control_rate_hz": 250.0}).json()
    assert json.loads(done.stdout) == rest
    diag = kdmr("lqr", "--Q", "1 0 0", "--R", "3e-5 100", "--json", cwd=tmp_path)
    assert json.loads(diag.stdout) == api.post("/api/v1/lqr", json={
        "axis": "pitch", "preset": "fixed-zmp"}).json()
    text = kdmr("lqr", "--Q", "1,0,0", "--R", "3e-5,100", cwd=tmp_path).stdout
    assert "PM 60.8 deg" in text and "right half plane: 4.994" in text and "K_discrete" in text
    for args, rule in ((("--Q", "1,2"), "give 3 numbers"), (("--R", "a,b"), "not numbers"),
                       (("--Q", "[[1, 2, 0], [0, 0, 0], [0, 0, 0]]"), "Q: must be symmetric")):
        out = kdmr("lqr", *args, cwd=tmp_path)
        assert out.returncode != 0 and rule in out.stderr and "Traceback" not in out.stderr


def test_lqr_takes_brysons_rule(tmp_path: Path, api: httpx.Client) -> None:
    done = kdmr("lqr", "--axis", "roll", "--bryson", "v=0.5,phi=0.1,f=200,tau_max_nm=50",
                "--json", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rest = api.post("/api/v1/lqr/bryson", json={
        "axis": "roll", "v_error_max_mps": 0.5, "phi_max_rad": 0.1, "f_max_n": 200.0,
        "tau_max_nm": 50.0}).json()
    assert json.loads(done.stdout) == rest
    for args, rule in ((("--bryson", "phi=0.1,f=1,tau=1"), "v_error_max_mps: must be given"),
                       (("--bryson", "v=1,x=2"), "is not name=value"),
                       (("--bryson", "v=1,f=1,tau=1", "--preset", "fixed-zmp"),
                        "leave out --preset")):
        out = kdmr("lqr", *args, cwd=tmp_path)
        assert out.returncode != 0 and rule in out.stderr and "Traceback" not in out.stderr


@pytest.mark.parametrize("fmt", ["yaml", "json", "c", "matlab", "ros2"])
def test_help_lists_every_format(tmp_path: Path, fmt: str) -> None:
    assert fmt in kdmr("gains", "--help", cwd=tmp_path).stdout
