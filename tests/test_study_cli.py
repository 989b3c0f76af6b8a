"""``kdmr study SPEC``: the answer printed, the member table written, the exit codes 0 / 1 / 2.

Each call runs the command in this process (tests/cli_runner.py) on its own data folder, with
the embedded LocalCluster of worker processes the command starts itself. The expected answer
is read from the member table the command wrote (the best member is the one with the smallest
objective there), not from what it printed.
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from cli_runner import kdmr

SWEEP = {"kind": "sweep", "base": {"duration_s": 1.0}, "grid": [3],
         "parameters": [{"path": "arm.kp_x", "low": 50, "high": 400, "scale": "log"}],
         "objective": {"metric": "arm.ee_error_peak_x_m", "goal": "minimize"}}


def study(tmp_path: Path, spec: dict, *more: str):  # noqa: ANN201
    path = tmp_path / "study.json"
    path.write_text(json.dumps(spec), encoding="utf-8")
    return kdmr("study", str(path), "--data-dir", str(tmp_path / "data"), "--workers", "1",
                *more, cwd=tmp_path)


def test_a_feasible_sweep_prints_its_best_member_writes_the_table_and_exits_0(
        tmp_path: Path) -> None:
    done = study(tmp_path, SWEEP, "-o", str(tmp_path / "members.csv"))
    assert done.returncode == 0, done.stdout + done.stderr
    assert re.search(r"study [a-z2-7]{16}: done, 3/3 members", done.stdout)
    rows = list(csv.DictReader((tmp_path / "members.csv").open(encoding="utf-8")))
    gains = sorted(float(r["arm.kp_x"]) for r in rows)
    assert gains == pytest.approx([50.0, math.sqrt(50.0 * 400.0), 400.0], rel=1e-12)  # log grid
    best = min(rows, key=lambda r: float(r["arm.ee_error_peak_x_m"]))
    printed = re.search(r"arm\.kp_x\s+│\s+(\S+)\s+│", done.stdout)
    assert printed is not None, done.stdout
    assert float(printed.group(1)) == pytest.approx(float(best["arm.kp_x"]), rel=1e-12)
    # no --public-url: the links are said to open where the store is served
    assert f"kdmr serve --data-dir {tmp_path / 'data'}" in done.stdout


def test_no_member_meeting_the_constraints_exits_1(tmp_path: Path) -> None:
    spec = {**SWEEP, "constraints": [{"metric": "arm.status", "op": "==",
                                      "value": "diverged"}]}
    done = study(tmp_path, spec)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "no member meets the constraints" in done.stderr


def test_a_bad_spec_exits_2_naming_the_field(tmp_path: Path) -> None:
    spec = {**SWEEP, "parameters": [{"path": "arm.no_such_gain", "low": 1, "high": 2}]}
    done = study(tmp_path, spec)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "arm.no_such_gain" in done.stderr and "Traceback" not in done.stderr


def test_with_a_public_url_the_links_name_it(tmp_path: Path) -> None:
    done = study(tmp_path, SWEEP, "--public-url", "https://tools.example.org/kdmr")
    assert done.returncode == 0, done.stdout + done.stderr
    assert re.search(r"https://tools\.example\.org/kdmr/s/[a-z2-7]{16}", done.stdout)
    assert re.search(r"https://tools\.example\.org/kdmr/r/[a-z2-7]{16}", done.stdout)
    assert "kdmr serve --data-dir" not in done.stdout


def test_a_robustness_study_prints_every_metric_by_its_whole_name(tmp_path: Path) -> None:
    """The statistics table names each metric whole (the registry's names, as the member
    table's columns) with the gains the members ran, and its p50 is numpy's of the table."""
    spec = {"kind": "robustness", "base": {"duration_s": 1.0}, "samples": 8, "seed": 3,
            "uncertain": [{"path": "plant.m_c_kg", "dist": "uniform", "low": 80, "high": 110}]}
    done = study(tmp_path, spec, "-o", str(tmp_path / "members.csv"))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "robustness · gains nominal" in done.stdout
    rows = list(csv.DictReader((tmp_path / "members.csv").open(encoding="utf-8")))
    name = "pitch.zmp_floor_margin_min_norm"
    line = re.search(rf"│ {re.escape(name)}\s+│(.+)│", done.stdout)
    assert line is not None, done.stdout
    p50 = float(line.group(1).split("│")[2])
    assert p50 == pytest.approx(float(np.percentile([float(r[name]) for r in rows], 50)),
                                rel=1e-3)
