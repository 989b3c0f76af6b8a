"""What the Study tab says drives a metric while no RBD-FAST answer exists (a robust tune).

A robust tune varies its design parameters and its uncertain ones together. The SRC is one
regression on all of them, so each coefficient holds the others: the uncertain payload is
not credited with what the design parameter does. And SRCs rank only a metric that is close
to linear in the parameters (R² >= 0.7); below that the text says so.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from kdmr_core.study.spec import StudySpec, plan
from web.study_data import MemberTable
from web.study_panels import SRC_R2_MIN, _ranking, influence_line

TUNE = plan(StudySpec.model_validate({
    "kind": "tune", "samples": 8, "seed": 1, "robust": {"samples": 4, "reduce": "worst"},
    "parameters": [{"path": "pitch.R[0][0]", "low": 1e-6, "high": 1e-3}],
    "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 10}],
    "objective": {"metric": "pitch.settling_time_s", "goal": "minimize"}}))
METRIC = "pitch.settling_time_s"


def _table(design: np.ndarray, payload: np.ndarray, y: np.ndarray) -> MemberTable:
    rows: list[dict[str, Any]] = [
        {"index": i, "trial": i // 4, "values": [float(d), float(p)], "status": "ok",
         "reason": None, "metrics": {METRIC: float(v)}}
        for i, (d, p, v) in enumerate(zip(design, payload, y, strict=True))]
    return MemberTable.of(TUNE.paths, rows, ())


def test_a_robust_tunes_design_parameter_is_ranked_beside_its_uncertain_one() -> None:
    rng = np.random.default_rng(3)
    design, payload = rng.uniform(1e-6, 1e-3, 200), rng.uniform(0, 10, 200)
    y = 4e3 * design + 0.01 * payload  # exactly linear: least squares recovers it
    assert TUNE.paths == ("pitch.R[0][0]", "arm.payload_kg")
    found, what, ranks = _ranking({"sensitivity": None}, _table(design, payload, y), TUNE,
                                  METRIC)
    assert ranks and "R² 1.00" in what
    # SRC_i = b_i s_i / s_y for a linear y (the sample's own standard deviations)
    assert found["pitch.R[0][0]"] == pytest.approx(4e3 * design.std() / y.std(), rel=1e-9)
    assert found["arm.payload_kg"] == pytest.approx(0.01 * payload.std() / y.std(),
                                                    rel=1e-6)
    assert "most influential on `pitch.settling_time_s`: **pitch.R[0][0]**" in (
        influence_line(METRIC, found, what, ranks))


def test_a_metric_far_from_linear_is_not_ranked() -> None:
    rng = np.random.default_rng(4)
    design, payload = rng.uniform(0, 1e-3, 400), rng.uniform(0, 10, 400)
    y = np.cos(2 * np.pi * design / 1e-3)  # one whole period: no linear trend to speak of
    found, what, ranks = _ranking({"sensitivity": None}, _table(design, payload, y), TUNE,
                                  METRIC)
    r2 = float(what.split("R² ")[1].rstrip(")"))
    assert r2 < SRC_R2_MIN and not ranks
    line = influence_line(METRIC, found, what, ranks)
    assert "most influential" not in line and "not close to linear" in line


def test_rbd_fasts_s1_ranks_whatever_its_values() -> None:
    """A finished robustness study's S1 comes from the server and always ranks."""
    found, what, ranks = _ranking(
        {"sensitivity": {METRIC: {"s1": {"arm.payload_kg": 0.2}, "src": {}, "r2": 0.1}}},
        _table(np.zeros(1), np.zeros(1), np.zeros(1)), TUNE, METRIC)
    assert ranks and found == {"arm.payload_kg": 0.2} and "S1" in what
