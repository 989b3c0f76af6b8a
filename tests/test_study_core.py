"""The study core: paths and their schema limits, payload, spec checks, designs, statistics."""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core import limits
from kdmr_core.arm.params import TABLE1
from kdmr_core.errors import ParameterError
from kdmr_core.metric_catalog import flat_metrics
from kdmr_core.run import result_metrics, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.study.designs import grid_points, member_values
from kdmr_core.study.goals import Constraint
from kdmr_core.study.members import evaluate_member, member_request
from kdmr_core.study.paths import field_path, set_values
from kdmr_core.study.spec import StudySpec, plan
from kdmr_core.study.stats import (
    member_columns,
    metric_table,
    regression_sensitivity,
    summarize,
    violations,
)

SHORT = {"preset": "paper-fig5-left", "duration_s": 0.5}


def spec(**fields: object) -> StudySpec:
    return StudySpec.model_validate({"kind": "sweep", "base": SHORT, **fields})


def test_path_limits_are_the_schemas() -> None:
    """Limits come from the published schema: the payload's are limits.PAYLOAD_*, Q's 1e12."""
    p = field_path("arm.payload_kg")
    assert (p.minimum, p.maximum) == (0.0, limits.PAYLOAD_MAX_KG)
    q = field_path("pitch.Q[0][2]")
    assert (q.minimum, q.maximum, q.symmetric, q.mirror) == (
        -limits.WEIGHT_ABS_MAX, limits.WEIGHT_ABS_MAX, True, (2, 0))
    assert field_path("duration_s").exclusive_minimum == 0.0
    for bad, rule in (("pitch.X[0]", "unknown field"), ("pitch.R[2][0]", "outside"),
                      ("arm.saturate", "not a number"), ("pitch.Q", "not a number")):
        with pytest.raises(ParameterError, match=rule):
            field_path(bad)


def test_off_diagonal_entry_keeps_the_matrix_symmetric() -> None:
    base = resolve(ScenarioIn.model_validate(SHORT)).model_dump(mode="json")
    out = set_values(SHORT, base, {field_path("pitch.Q[0][1]"): 0.25})
    assert out["pitch"]["Q"][0][1] == out["pitch"]["Q"][1][0] == 0.25
    assert out["pitch"]["Q"][0][0] == 1.0  # the rest copied from the base (Model 1)
    assert SHORT == {"preset": "paper-fig5-left", "duration_s": 0.5}  # not changed


def test_payload_sets_the_pendulum_unless_the_plant_does() -> None:
    """m_p = links 2..5 of Table 1 + payload; an explicit plant.m_p_kg wins; m_c stays."""
    links = sum(j.link_mass_kg for j in TABLE1[1:])
    default = resolve(ScenarioIn())
    heavy = resolve(ScenarioIn.model_validate({"arm": {"payload_kg": 10.0}}))
    assert heavy.plant.m_p_kg == pytest.approx(links + 10.0, abs=1e-12)
    assert heavy.plant.l_m > default.plant.l_m  # the heavier tool lifts the CoM
    assert heavy.plant.m_c_kg == default.plant.m_c_kg
    pinned = resolve(ScenarioIn.model_validate({"arm": {"payload_kg": 10.0},
                                                "plant": {"m_p_kg": 50.0}}))
    assert pinned.plant.m_p_kg == 50.0 and pinned.plant.l_m == heavy.plant.l_m
    # a scalar path leaves the other plant fields implicit: the payload still moves m_p
    base = default.model_dump(mode="json")
    request = set_values({"arm": {"payload_kg": 2.0}}, base, {field_path("plant.m_c_kg"): 90.0})
    assert resolve(ScenarioIn.model_validate(request)).plant.m_p_kg == pytest.approx(links + 2)


@pytest.mark.parametrize(("fields", "field"), [
    ({"parameters": [{"path": "arm.payload_kg", "low": 0, "high": 25}], "samples": 2},
     "parameters[0].high"),
    ({"parameters": [{"path": "arm.nope", "low": 0, "high": 1}], "samples": 2},
     "parameters[0].path"),
    ({"parameters": [{"path": "pitch.R[0][0]", "low": 0, "high": 1, "scale": "log"}],
      "samples": 2}, "parameters[0].low"),
    ({"parameters": [{"path": "pitch.Q[0][1]", "low": 0, "high": 1},
                     {"path": "pitch.Q[1][0]", "low": 0, "high": 1}], "samples": 2},
     "parameters[1].path"),
    ({"parameters": [{"path": "arm.kp_x", "low": 1, "high": 9}], "samples": 2,
      "constraints": [{"metric": "pitch.nope", "op": "<=", "value": 1}]},
     "constraints[0].metric"),
    ({"parameters": [{"path": "arm.kp_x", "low": 1, "high": 9}], "samples": 2,
      "constraints": [{"metric": "arm.status", "op": "<=", "value": "ok"}]},
     "constraints[0].op"),
    ({"parameters": [{"path": "arm.kp_x", "low": 1, "high": 9}], "samples": 200_000},
     "samples"),
    ({"kind": "robustness", "samples": 4,
      "uncertain": [{"path": "plant.m_c_kg", "dist": "normal", "mean": 93}]},
     "uncertain[0].sd"),
    ({"kind": "robustness", "samples": 4,
      "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0}]},
     "uncertain[0].high"),
    ({"kind": "tune", "samples": 4, "parameters": [{"path": "arm.kp_x", "low": 1, "high": 9}]},
     "objective"),
])
def test_bad_specs_name_the_field(fields: dict, field: str) -> None:
    with pytest.raises(ParameterError) as err:
        plan(spec(**fields))
    assert err.value.field == field


def test_grid_and_space_filling_designs() -> None:
    s = spec(parameters=[{"path": "pitch.R[0][0]", "low": 1e-6, "high": 1e-3, "scale": "log"},
                         {"path": "arm.kp_x", "low": 100, "high": 300}], grid=[4, 3])
    g = member_values(plan(s))
    assert g.shape == (12, 2)
    np.testing.assert_allclose(np.unique(g[:, 0]), [1e-6, 1e-5, 1e-4, 1e-3], rtol=1e-12)
    np.testing.assert_allclose(np.unique(g[:, 1]), [100, 200, 300])
    np.testing.assert_array_equal(grid_points([p for p, _ in plan(s).parameters], [4, 3]), g)
    sobol = spec(parameters=s.parameters, samples=16, seed=3)
    a, b = member_values(plan(sobol)), member_values(plan(sobol))
    np.testing.assert_array_equal(a, b)  # seeded: the same design twice
    assert (a[:, 1] >= 100).all() and (a[:, 1] <= 300).all()
    # a scrambled Sobol design of 16 points puts one point in each 1/16 slab of each axis
    assert sorted(np.floor((a[:, 1] - 100) / 200 * 16).astype(int)) == list(range(16))


def test_member_metrics_equal_the_run_of_its_request() -> None:
    s = spec(parameters=[{"path": "pitch.R[1][1]", "low": 1e-3, "high": 1e2, "scale": "log"},
                         {"path": "arm.payload_kg", "low": 0, "high": 10}], samples=2)
    p = plan(s)
    row = evaluate_member(p.base_request, p.base, p.paths, (0, 0, (0.5, 3.0)))
    request = member_request(p.base_request, p.base, p.paths, (0.5, 3.0))
    assert request["pitch"]["R"][1][1] == 0.5 and request["arm"]["payload_kg"] == 3.0
    expected = flat_metrics(result_metrics(run_scenario(resolve(ScenarioIn.model_validate(
        request)))))
    assert row["status"] == "ok" and row["metrics"] == expected


def test_a_refused_run_is_a_row_with_its_reason() -> None:
    """Q = 0 leaves the pendulum's unstable mode unweighted: not detectable (a reason)."""
    s = spec(parameters=[{"path": "pitch.Q[0][0]", "low": 0, "high": 1}], samples=2)
    p = plan(s)
    row = evaluate_member(p.base_request, p.base, p.paths, (0, 0, (0.0,)))
    assert row["status"] == "failed" and "pitch.Q" in row["reason"] and row["metrics"] == {}


def _rows(rng: np.random.Generator, n: int) -> list[dict]:
    x = rng.uniform(0, 1, (n, 2))
    out = []
    for i, (a, b) in enumerate(x):
        out.append({"index": i, "trial": None, "values": [a, b],
                    "status": "failed" if i % 10 == 0 else "ok", "reason": None,
                    "metrics": {} if i % 10 == 0 else {
                        "pitch.peak_accel_g": 3 * a + 0.5 * b, "pitch.tipover": b > 0.9,
                        "pitch.zmp_margin_min_norm": 1 - a}})
    return out


def test_summary_percentiles_are_numpys_and_worst_follows_better() -> None:
    rows = _rows(np.random.default_rng(0), 200)
    ran = [r for r in rows if r["status"] == "ok"]
    acc = np.array([r["metrics"]["pitch.peak_accel_g"] for r in ran])
    margin = np.array([r["metrics"]["pitch.zmp_margin_min_norm"] for r in ran])
    s = summarize(rows)["pitch.peak_accel_g"]
    assert [s["p5"], s["p50"], s["p95"]] == list(np.percentile(acc, [5, 50, 95]))
    assert s["mean"] == acc.mean() and s["worst"] == acc.max() and s["count"] == 180
    assert summarize(rows)["pitch.zmp_margin_min_norm"]["worst"] == margin.min()  # higher
    c = Constraint(metric="pitch.peak_accel_g", op="<=", value=2.0)
    v = violations(rows, [c])
    assert v["failed"] == 20 / 200
    assert v["tipover"] == sum(r["metrics"].get("pitch.tipover") is True for r in rows) / 200
    assert v[c.label] == (20 + int((acc > 2.0).sum())) / 200


def test_member_columns_stream_the_rows_in_chunks() -> None:
    """A study's statistics read the members once, a few at a time (any study size): the
    columns are the members that ran, in order; the counts are each member's own."""
    rows = _rows(np.random.default_rng(3), 95)
    c = Constraint(metric="pitch.zmp_margin_min_norm", op=">=", value=0.5)
    columns = member_columns(iter(rows), 2, [c], chunk=7)
    ran = [r for r in rows if r["status"] != "failed"]
    for capacity in (95, 40, 0):  # filled in place, partly, or not at all: the same columns
        other = member_columns(iter(rows), 2, [c], capacity=capacity, chunk=7)
        assert np.array_equal(other.table, columns.table, equal_nan=True)
        assert np.array_equal(other.values, columns.values)
    acc = [r["metrics"]["pitch.peak_accel_g"] for r in ran]
    assert columns.table.shape == (len(ran), len(columns.names))
    assert list(columns.table[:, columns.names.index("pitch.peak_accel_g")]) == acc
    assert columns.values.tolist() == [r["values"] for r in ran]
    met = sum(r["metrics"]["pitch.zmp_margin_min_norm"] >= 0.5 for r in ran)
    assert columns.violations is not None and columns.violations.feasible == met
    fractions = columns.violations.fractions()
    assert fractions[c.label] == fractions["any_constraint"] == (95 - met) / 95
    assert fractions == violations(rows, [c])
    assert fractions["failed"] == 10 / 95
    assert fractions["tipover"] == sum(r["metrics"].get("pitch.tipover") is True
                                       for r in rows) / 95


def test_metric_table_is_nan_where_a_member_has_no_number() -> None:
    """Numbers as they are; None, a missing metric, a flag or a text is NaN, on either path
    (every name numeric: numpy's conversion; a flag among the names: each value checked)."""
    rows = [{"metrics": {"pitch.peak_accel_g": 0.25, "pitch.settling_time_s": None,
                         "pitch.tipover": True, "arm.status": "ok"}},
            {"metrics": {"pitch.settling_time_s": 2}}]
    numeric = ["pitch.peak_accel_g", "pitch.settling_time_s"]
    expected = np.array([[0.25, np.nan], [np.nan, 2.0]])
    np.testing.assert_array_equal(metric_table(rows, numeric), expected)
    mixed = metric_table(rows, [*numeric, "pitch.tipover", "arm.status"])
    np.testing.assert_array_equal(mixed, np.column_stack([expected, np.full((2, 2), np.nan)]))
    assert metric_table([], numeric).shape == (0, 2)


def test_regression_sensitivity_of_a_linear_response() -> None:
    """y = 3 x1 + 0.5 x2, x uniform on [0, 1]: SRC_i = a_i sd(x_i) / sd(y), R^2 = 1."""
    x = np.random.default_rng(1).uniform(0, 1, (400, 2))
    y = 3 * x[:, 0] + 0.5 * x[:, 1]
    s = regression_sensitivity(x, y, ["a", "b"])
    assert s is not None and s["r2"] == pytest.approx(1.0)
    assert s["src"]["a"] == pytest.approx(3 * x[:, 0].std() / y.std(), rel=1e-9)
    assert s["src"]["b"] == pytest.approx(0.5 * x[:, 1].std() / y.std(), rel=1e-9)
    assert s["ranking"] == ["a", "b"]


def test_a_member_whose_pendulum_fell_under_clipped_inputs_is_diverged() -> None:
    """Model 1 needs ~640 N at its jolt (>= 402 N to catch the pendulum): at 300 N the pitch
    loop stops (its held samples are no run), so the member is diverged and says why."""
    p = plan(StudySpec.model_validate({
        "kind": "sweep", "base": {"preset": "paper-fig5-left"}, "samples": 2,
        "parameters": [{"path": "pitch.f_max_n", "low": 100.0, "high": 2000.0}]}))
    fell = evaluate_member(p.base_request, p.base, p.paths, (0, None, (300.0,)))
    assert fell["status"] == "diverged"
    assert "pitch: stopped at t = " in fell["reason"] and "fell" in fell["reason"]
    assert fell["metrics"]["pitch.steady_state_error_mps"] is None
    held = evaluate_member(p.base_request, p.base, p.paths, (1, None, (1500.0,)))
    assert held["status"] == "ok" and held["reason"] is None
