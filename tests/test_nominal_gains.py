"""A study's members under uncertainty run the nominal gains (``gains: nominal``).

The nominal gain is python-control's LQR of the base's weights on the base's plant; each
member runs it on its own (changed) robot, and equals ``POST /api/v1/runs`` of its request.
``gains: redesigned`` designs again on each member's plant. (On a real Dask cluster, through
the dashboard: ``tests/test_study_tab.py``, a picked member against its REST run.)
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from kdmr_core.errors import ParameterError
from kdmr_core.metric_catalog import flat_metrics
from kdmr_core.plant import AXES, linear_model
from kdmr_core.run import result_metrics, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.study.members import evaluate_batch, member_request
from kdmr_core.study.spec import StudySpec, plan

UNCERTAIN = [{"path": "plant.m_c_kg", "dist": "uniform", "low": 70.0, "high": 130.0},
             {"path": "arm.payload_kg", "dist": "uniform", "low": 0.0, "high": 10.0}]


def lqr_gain(request: dict, axis: str) -> np.ndarray:
    """python-control's LQR gain of ``axis`` for the scenario ``request`` resolves to."""
    scenario = resolve(ScenarioIn.model_validate(request))
    A, B = linear_model(scenario.plant, axis)
    spec = getattr(scenario, axis)
    return ct.lqr(A, B, np.array(spec.Q), np.array(spec.R))[0]


def robustness(**extra: object) -> object:
    return plan(StudySpec.model_validate({"kind": "robustness", "base": {"preset": "paper-fig5"},
                                          "uncertain": UNCERTAIN, "samples": 8, **extra}))


def test_a_robustness_member_runs_the_base_design_on_its_robot() -> None:
    p = robustness()
    values = (130.0, 10.0)
    request = member_request(p.base_request, p.base, p.paths, values, p.nominal_from)
    for axis in AXES:
        np.testing.assert_allclose(request[axis]["K"], lqr_gain({"preset": "paper-fig5"}, axis),
                                   rtol=1e-8)
    row = evaluate_batch(p.base_request, p.base, p.paths, [(0, None, values)],
                         p.nominal_from)[0]
    run = run_scenario(resolve(ScenarioIn.model_validate(request)))
    assert row["status"] == "ok"
    assert row["metrics"] == flat_metrics(result_metrics(run))
    # redesigned: the LQR of the member's own robot, and another answer
    q = robustness(gains="redesigned")
    assert q.nominal_from is None
    redesigned = member_request(q.base_request, q.base, q.paths, values, q.nominal_from)
    assert "K" not in redesigned.get("pitch", {})
    other = evaluate_batch(q.base_request, q.base, q.paths, [(0, None, values)])[0]
    heavy = run_scenario(resolve(ScenarioIn.model_validate(redesigned)))
    np.testing.assert_allclose(heavy.pitch.design.K, lqr_gain(redesigned, "pitch"), rtol=1e-8)
    assert other["metrics"]["pitch.settling_time_s"] != pytest.approx(
        row["metrics"]["pitch.settling_time_s"], rel=0.05)


def test_a_robust_tune_runs_each_candidates_design_under_its_draws() -> None:
    """Every draw of a candidate runs the LQR of the candidate's weights on the base robot."""
    p = plan(StudySpec.model_validate({
        "kind": "tune", "base": {"preset": "paper-fig5"},
        "parameters": [{"path": "pitch.R[0][0]", "low": 1e-6, "high": 1e-3, "scale": "log"}],
        "uncertain": UNCERTAIN[:1], "robust": {"samples": 2}, "samples": 2,
        "objective": {"metric": "pitch.settling_time_s", "goal": "minimize"}}))
    assert p.nominal_from == 1
    for r00 in (1e-5, 2e-4):
        R = [[r00, 0.0], [0.0, 100.0]]
        nominal = lqr_gain({"preset": "paper-fig5", "pitch": {"R": R}}, "pitch")
        for m_c in (75.0, 125.0):
            request = member_request(p.base_request, p.base, p.paths, (r00, m_c),
                                     p.nominal_from)
            np.testing.assert_allclose(request["pitch"]["K"], nominal, rtol=1e-8)
            assert request["plant"]["m_c_kg"] == m_c


def test_nominal_gains_refuse_what_they_cannot_mean() -> None:
    with pytest.raises(ParameterError) as caught:
        plan(StudySpec.model_validate({
            "kind": "robustness", "samples": 4,
            "uncertain": [{"path": "pitch.Q[0][0]", "dist": "uniform", "low": 0.5,
                           "high": 2.0}]}))
    assert caught.value.field == "uncertain[0].path"
    assert "gains: redesigned" in caught.value.rule
    with pytest.raises(ParameterError) as caught:
        plan(StudySpec.model_validate({
            "kind": "robustness", "samples": 4, "uncertain": UNCERTAIN,
            "base": {"roll": {"controller": "discrete"}}}))
    assert caught.value.field == "gains"
    # the same studies with gains: redesigned are accepted
    plan(StudySpec.model_validate({
        "kind": "robustness", "samples": 4, "gains": "redesigned",
        "uncertain": [{"path": "pitch.Q[0][0]", "dist": "uniform", "low": 0.5, "high": 2.0}]}))


def test_a_member_whose_robot_the_nominal_gain_cannot_hold_is_a_failed_row() -> None:
    """A pendulum far heavier than designed for: the nominal gain leaves a right-half-plane
    pole (checked with python-control), so the member fails with the reason, by name."""
    p = plan(StudySpec.model_validate({
        "kind": "robustness", "samples": 4,
        "uncertain": [{"path": "plant.l_m", "dist": "uniform", "low": 0.2, "high": 3.0}]}))
    l_m = 3.0
    request = member_request(p.base_request, p.base, p.paths, (l_m,), p.nominal_from)
    scenario = resolve(ScenarioIn.model_validate({"plant": {"l_m": l_m}}))
    A, B = linear_model(scenario.plant, "pitch")
    K = np.array(request["pitch"]["K"])
    assert max(ct.feedback(ct.ss(A, B, np.eye(3), np.zeros((3, 2))), K).poles().real) > 0
    row = evaluate_batch(p.base_request, p.base, p.paths, [(0, None, (l_m,))],
                         p.nominal_from)[0]
    assert row["status"] == "failed"
    assert row["reason"].startswith("pitch.K: the closed loop A - B K is unstable")
    # the same robot with its gain designed again stands
    q = plan(p.spec.model_copy(update={"gains": "redesigned"}))
    assert evaluate_batch(q.base_request, q.base, q.paths, [(0, None, (l_m,))])[0][
        "status"] != "failed"


def test_a_sweep_varies_a_given_gains_entries_and_names_a_null_one() -> None:
    """pitch.K[0][1] is a study parameter when the base gives K: a member runs that entry
    (its poles those of python-control's feedback with it); with K null the plan says so."""
    K = lqr_gain({}, "pitch")
    p = plan(StudySpec.model_validate({
        "kind": "sweep", "base": {"pitch": {"K": K.tolist()}}, "samples": 2,
        "parameters": [{"path": "pitch.K[0][1]", "low": -4000.0, "high": -2000.0}]}))
    request = member_request(p.base_request, p.base, p.paths, (-2500.0,))
    run = run_scenario(resolve(ScenarioIn.model_validate(request)))
    K[0][1] = -2500.0
    A, B = linear_model(run.scenario.plant, "pitch")
    np.testing.assert_allclose(
        np.sort_complex(run.pitch.design.closed_loop_poles),
        np.sort_complex(ct.feedback(ct.ss(A, B, np.eye(3), np.zeros((3, 2))), K).poles()),
        rtol=1e-9)
    with pytest.raises(ParameterError) as caught:
        plan(StudySpec.model_validate({
            "kind": "sweep", "samples": 2,
            "parameters": [{"path": "pitch.K[0][1]", "low": -4000.0, "high": -2000.0}]}))
    assert caught.value.field == "parameters[0].path"
    assert "pitch.K is null" in caught.value.rule
