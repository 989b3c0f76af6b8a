"""A finished study's statistics: numpy's on its member table, however many passes they take."""

from __future__ import annotations

import numpy as np

from kdmr_core.study.designs import member_values
from kdmr_core.study.members import evaluate_batch
from kdmr_core.study.spec import StudySpec, plan
from server.studies.results import study_result

SPEC = {"kind": "robustness", "base": {"duration_s": 1.0}, "samples": 80, "seed": 2,
        "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 10},
                      {"path": "plant.m_c_kg", "dist": "normal", "mean": 93, "sd": 5}],
        "constraints": [{"metric": "pitch.peak_accel_g", "op": "<=", "value": 0.2}]}


def test_statistics_in_passes_over_the_metrics_equal_one_pass() -> None:
    """One metric a pass (a large study's table budget) gives the one-pass result: the
    same summary, violations and SRC, RBD-FAST to rounding (a matrix product over fewer
    metrics); both are numpy's percentiles of the members' own values."""
    checked = plan(StudySpec.model_validate(SPEC))
    tasks = [(i, None, tuple(float(x) for x in v))
             for i, v in enumerate(member_values(checked))]
    rows = evaluate_batch(checked.base_request, checked.base, checked.paths, tasks,
                          checked.nominal_from)
    reads: list[int] = []

    def members() -> list[dict]:
        reads.append(1)
        return rows

    def record(request: dict) -> tuple[str, str, dict]:
        return "run", "url", {}

    one = study_result(checked, members, record)
    assert len(reads) == 1
    many = study_result(checked, members, record, table_bytes_max=8 * checked.members)
    assert len(reads) > 10
    assert {k: v for k, v in many.items() if k != "sensitivity"} == \
        {k: v for k, v in one.items() if k != "sensitivity"}
    assert many["sensitivity"].keys() == one["sensitivity"].keys()
    for name, found in one["sensitivity"].items():
        other = many["sensitivity"][name]
        assert other["src"] == found["src"] and other["r2"] == found["r2"]
        for key in ("s1", "s1_conf"):
            assert (key in other) == (key in found)
            if key in found:
                assert np.allclose(list(other[key].values()), list(found[key].values()),
                                   rtol=1e-12, atol=1e-14)
    acc = np.array([r["metrics"]["pitch.peak_accel_g"] for r in rows
                    if r["status"] != "failed"])
    s = one["summary"]["pitch.peak_accel_g"]
    assert [s["p5"], s["p50"], s["p95"]] == list(np.percentile(acc, [5, 50, 95]))
    assert s["worst"] == acc.max() and s["count"] == acc.size
    assert one["feasible"] == int((acc <= 0.2).sum())
    assert set(one["sensitivity"]["pitch.peak_accel_g"]["s1"]) == {"arm.payload_kg",
                                                                    "plant.m_c_kg"}
