"""A given gain ``<axis>.K``: the controller runs it instead of the LQR design of Q, R.

Each value is checked against an independent computation: python-control's ``lqr`` (the
Riccati solution), ``feedback`` (the closed-loop poles) and ``forced_response`` (the closed
loop's step), and scipy's ``solve_ivp`` integrating the quadratic cost (19) of the gain.
"""

from __future__ import annotations

import control as ct
import httpx
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kdmr_core.errors import ParameterError
from kdmr_core.plant import AXES, linear_model
from kdmr_core.run import result_metrics, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve


def run_of(request: dict) -> object:
    return run_scenario(resolve(ScenarioIn.model_validate(request)))


@pytest.fixture(scope="module")
def nominal() -> dict[str, list[list[float]]]:
    """The default scenario's LQR gains, from python-control (not from our solver)."""
    scenario = resolve(ScenarioIn())
    out = {}
    for axis in AXES:
        A, B = linear_model(scenario.plant, axis)
        spec = getattr(scenario, axis)
        out[axis] = ct.lqr(A, B, np.array(spec.Q), np.array(spec.R))[0].tolist()
    return out


def test_the_lqr_gain_given_runs_the_lqr_run(nominal: dict) -> None:
    """Given its own LQR gain, a run is the LQR run: its series, metrics and cost matrix."""
    base = run_of({})
    given = run_of({axis: {"K": nominal[axis]} for axis in AXES})
    for name, values in base.series().items():
        np.testing.assert_allclose(given.series()[name], values, rtol=1e-7, atol=1e-9,
                                   err_msg=name)
    assert result_metrics(given)["pitch"]["settling_time_s"] == pytest.approx(
        result_metrics(base)["pitch"]["settling_time_s"], abs=1e-3)
    scenario = resolve(ScenarioIn())
    for axis in AXES:
        A, B = linear_model(scenario.plant, axis)
        spec = getattr(scenario, axis)
        S = ct.lqr(A, B, np.array(spec.Q), np.array(spec.R))[1]
        np.testing.assert_allclose(given.axis(axis).design.S, S, rtol=1e-6,
                                   atol=1e-9 * np.abs(S).max())


def test_a_given_gain_on_another_robot_runs_that_closed_loop(nominal: dict) -> None:
    """The nominal gain on a 130 kg cart: the poles and the step of A - B K on that cart."""
    run = run_of({"plant": {"m_c_kg": 130.0}, "pitch": {"K": nominal["pitch"]}})
    A, B = linear_model(run.scenario.plant, "pitch")
    K = np.array(nominal["pitch"])
    loop = ct.feedback(ct.ss(A, B, np.eye(3), np.zeros((3, 2))), K)
    np.testing.assert_allclose(np.sort_complex(run.pitch.design.closed_loop_poles),
                               np.sort_complex(loop.poles()), rtol=1e-9)
    # the step of v_des: u = K (x_d - x), x_d = [v_des, 0, 0]
    closed = ct.ss(A - B @ K, (B @ K[:, 0]).reshape(3, 1), np.eye(3)[:1], 0)
    t = run.t_s
    v_des = run.pitch.response.v_des_mps  # a step at 1 s, held over each sample (exact: ZOH)
    sampled = ct.c2d(closed, float(t[1] - t[0]), method="zoh")
    expected = ct.forced_response(sampled, t, v_des).outputs
    np.testing.assert_allclose(run.pitch.response.v_mps, expected, rtol=1e-9, atol=1e-10)
    # and not the redesigned loop: the LQR of the same weights on the heavy cart differs
    redesigned = run_of({"plant": {"m_c_kg": 130.0}})
    assert not np.allclose(redesigned.pitch.design.K, K)


def test_a_given_gains_cost_matrix_is_its_integrated_cost(nominal: dict) -> None:
    """x0^T S x0 is the integral of x^T Q x + u^T R u from x0 under u = -K x (eq. (19))."""
    run = run_of({"plant": {"m_c_kg": 130.0}, "pitch": {"K": nominal["pitch"]}})
    A, B = linear_model(run.scenario.plant, "pitch")
    K = np.array(nominal["pitch"])
    Q, R = np.array(run.scenario.pitch.Q), np.array(run.scenario.pitch.R)
    Acl = A - B @ K
    x0 = np.array([0.3, 0.02, -0.1])

    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        x = z[:3]
        u = -K @ x
        return np.concatenate([Acl @ x, [x @ Q @ x + u @ R @ u]])

    cost = solve_ivp(rhs, (0.0, 60.0), np.concatenate([x0, [0.0]]), rtol=1e-10,
                     atol=1e-12).y[3, -1]
    assert x0 @ run.pitch.design.S @ x0 == pytest.approx(cost, rel=1e-6)


def test_a_gain_that_does_not_stabilize_the_robot_is_refused_by_name() -> None:
    with pytest.raises(ParameterError) as caught:
        run_of({"pitch": {"K": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}})
    assert caught.value.field == "pitch.K"
    assert "unstable" in caught.value.rule


def test_rest_refusals_name_the_field(api: httpx.Client, nominal: dict) -> None:
    cases = [
        ({"pitch": {"K": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}}, "unstable"),
        ({"roll": {"K": [[1.0, 2.0], [3.0, 4.0]]}}, ""),
        ({"pitch": {"K": [[1e10, 0, 0], [0, 0, 0]]}}, ""),
        ({"pitch": {"K": nominal["pitch"], "controller": "discrete"}}, "continuous"),
    ]
    for body, words in cases:
        r = api.post("/api/v1/runs", json=body)
        assert r.status_code == 422, body
        assert r.headers["content-type"].startswith("application/problem+json")
        problem = r.json()
        fields = [e["field"] for e in problem["errors"]]
        axis = next(iter(body))
        assert any(f.startswith(f"{axis}.K") for f in fields), problem
        assert words in problem["detail"]


def test_a_given_gain_over_rest_reports_it(api: httpx.Client, nominal: dict) -> None:
    """The lqr block is the gain run: K as given, its poles on the run's plant; the id
    of K null is that of no K, a given K another; the exported gains are the given one."""
    q = {"output_hz": 10}
    plain = api.post("/api/v1/runs", params=q, json={}).json()
    null = api.post("/api/v1/runs", params=q, json={"pitch": {"K": None}}).json()
    assert null["id"] == plain["id"]
    K = (np.array(nominal["pitch"]) * 1.5).tolist()
    body = api.post("/api/v1/runs", params=q, json={"pitch": {"K": K}}).json()
    assert body["id"] != plain["id"]
    lqr = body["lqr"]["pitch"]
    np.testing.assert_array_equal(lqr["K"], K)
    A, B = np.array(lqr["A"]), np.array(lqr["B"])
    poles = [complex(re, im) for re, im in lqr["closed_loop_poles"]]  # [re, im] pairs
    expected = ct.feedback(ct.ss(A, B, np.eye(3), np.zeros((3, 2))), np.array(K)).poles()
    np.testing.assert_allclose(np.sort_complex(np.array(poles)), np.sort_complex(expected),
                               rtol=1e-9)
    assert body["scenario"]["pitch"]["K"] == K
    gains = api.get(f"/api/v1/runs/{body['id']}/gains.json").json()
    assert gains["axes"]["pitch"]["gain"] == "given"
    assert gains["axes"]["roll"]["gain"] == "lqr"
    np.testing.assert_array_equal(gains["axes"]["pitch"]["K_continuous"], K)
    np.testing.assert_array_equal(gains["axes"]["pitch"]["K_discrete"], K)
    header = api.get(f"/api/v1/runs/{body['id']}/gains.h").text
    assert "pitch: a given gain K" in header


def test_the_design_tab_shows_the_given_gains_loop(nominal: dict) -> None:
    """The Design tab's insight of a given gain on the default plant is that gain's (its poles:
    python-control's feedback), not the LQR design's it would share a plant and weights with."""
    from web.design_data import run_insight

    lqr = run_insight(run_of({}))
    K = np.array(nominal["pitch"]) * 1.5
    given = run_of({"pitch": {"K": K.tolist()}})
    shown = run_insight(given).pitch
    A, B = linear_model(given.scenario.plant, "pitch")
    expected = np.sort_complex(ct.feedback(ct.ss(A, B, np.eye(3), np.zeros((3, 2))),
                                           K).poles())
    got = np.sort_complex(np.array([complex(p.re, p.im) for p in shown.poles]))
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    assert [m.phase_margin_deg for m in shown.margins] != [
        m.phase_margin_deg for m in lqr.pitch.margins]


def test_the_lqr_gain_given_with_limits_and_the_nonlinear_pendulum(nominal: dict) -> None:
    """The time-stepped loops (clipped force, the nonlinear pendulum beside) run the given
    gain: given its own LQR gain, a limited nonlinear run is the LQR run's, series by series."""
    limits = {"f_max_n": 500.0, "nonlinear": True}
    base = run_of({"pitch": limits})
    given = run_of({"pitch": {**limits, "K": nominal["pitch"]}})
    assert base.pitch.loop is not None and given.pitch.loop is not None
    for name in ("pitch.v_mps", "pitch.f_n", "pitch.nonlinear.phi_rad"):
        np.testing.assert_allclose(given.series()[name], base.series()[name], rtol=1e-7,
                                   atol=1e-9, err_msg=name)
    assert given.pitch.metrics.saturated_time_s == base.pitch.metrics.saturated_time_s > 0
