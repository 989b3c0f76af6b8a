"""The real machine's limits wired into run_scenario (docs/model.md 13-16), against references.

Floor ZMP, traction, clipped inputs, the nonlinear pendulum and the inertia-equivalent
pendulum, each through the one run function the API and the dashboard call.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bang_phase import bang_phase
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import solve_ivp

from kdmr_core.arm import kernel_math
from kdmr_core.arm.kernel_control import arm_wrench
from kdmr_core.arm.kernel_control import zmp_floor as kernel_zmp
from kdmr_core.arm.kernel_loop import model_arrays
from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.zmp import zmp_m
from kdmr_core.axis_loop import simulate_axis_loop
from kdmr_core.command import VelocityCommand
from kdmr_core.floor import FloorGeometry, floor_of, whole_system_zmp_m
from kdmr_core.lqr import design_axis
from kdmr_core.pendulum_equivalent import equivalent_plant, pivot_inertia
from kdmr_core.plant import Plant, linear_model, nonlinear_derivative
from kdmr_core.run import RunResult, arm_model, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.simulate import simulate_axis

#: Series and metrics that read the floor (the rest are the paper's, whatever the floor).
FLOOR_SERIES = ("pitch.zmp_floor_norm", "roll.zmp_floor_norm", "zmp.x_floor_norm",
                "zmp.y_floor_norm", "pitch.traction_ratio", "roll.traction_ratio")
FLOOR_METRICS = {"zmp_floor_peak_norm", "zmp_floor_margin_min_norm", "zmp_floor_margin_min_m",
                 "zmp_floor_peak_x_norm", "zmp_floor_peak_y_norm", "tipover",
                 "tipover_time_s", "traction_ratio_peak", "slip", "slip_time_s",
                 "slip_start_s"}
PAIRS = {"pitch.zmp_floor_norm": "pitch.zmp_norm", "roll.zmp_floor_norm": "roll.zmp_norm",
         "zmp.x_floor_norm": "zmp.x_norm", "zmp.y_floor_norm": "zmp.y_norm"}


def run(**fields: object) -> RunResult:
    return run_scenario(resolve(ScenarioIn.model_validate(fields)))


@pytest.fixture(scope="module")
def fig5() -> RunResult:
    """The default scenario (both panels of Fig. 5), the default floor (0.28 m, 0.13 m)."""
    return run()


@pytest.fixture(scope="module")
def fig5_pivot_plane() -> RunResult:
    """The same with ``pivot_height_m: 0`` alone: the paper's ZMP plane."""
    return run(plant={"pivot_height_m": 0.0})


def test_pivot_height_zero_alone_puts_the_floor_in_the_pivot_plane(fig5_pivot_plane) -> None:  # noqa: ANN001
    """The cart CoM height follows (null: min(0.13 m, h_p)), so every floor figure is the
    pivot plane's, bit for bit, and tip-over reads |ZMP eq. (3)| > 1 as before."""
    s = fig5_pivot_plane.series()
    for floor, pivot in PAIRS.items():
        assert np.array_equal(s[floor], s[pivot]), floor
    for axis in ("pitch", "roll"):
        m = fig5_pivot_plane.axis(axis).metrics
        assert m.zmp_floor_peak_norm == m.zmp_peak_norm
        assert m.zmp_floor_margin_min_m == m.zmp_margin_min_m
        assert m.tipover == bool((np.abs(s[f"{axis}.zmp_norm"]) > 1).any())
    a = fig5_pivot_plane.arm.metrics
    assert (a.zmp_floor_peak_x_norm, a.zmp_floor_peak_y_norm) == (a.zmp_peak_x_norm,
                                                                  a.zmp_peak_y_norm)


def test_the_floor_never_changes_the_papers_figures(fig5, fig5_pivot_plane) -> None:  # noqa: ANN001
    """Every series and metric that existed before the floor is the same at 0.28 m as at 0."""
    a, b = fig5.series(), fig5_pivot_plane.series()
    assert a.keys() == b.keys()
    for name in a.keys() - set(FLOOR_SERIES):
        assert np.array_equal(a[name], b[name]), name
    for group in ("pitch", "roll", "arm"):
        ma = fig5.arm.metrics if group == "arm" else fig5.axis(group).metrics
        mb = (fig5_pivot_plane.arm.metrics if group == "arm"
              else fig5_pivot_plane.axis(group).metrics)
        for key in set(ma) - FLOOR_METRICS:
            assert ma[key] == mb[key], (group, key)
    # and the floor does change the floor figures: Model 1's jolt tips the ZMP forward
    assert fig5.pitch.metrics.zmp_floor_peak_norm > 0.4 > 1e3 * fig5.pitch.metrics.zmp_peak_norm


def test_unlimited_axes_take_the_exact_path(fig5) -> None:  # noqa: ANN001
    """No limits, no nonlinear: the response is simulate_axis's, bit for bit."""
    sc = fig5.scenario
    for axis in ("pitch", "roll"):
        spec = getattr(sc, axis)
        design = design_axis(sc.plant, axis, spec.Q, spec.R)
        exact = simulate_axis(sc.plant, axis, design, VelocityCommand.from_breakpoints(
            spec.v_des), fig5.t_s)
        for name in ("v_mps", "phi_rad", "f_n", "tau_nm", "zmp_norm"):
            assert np.array_equal(getattr(exact, name), getattr(fig5.axis(axis).response,
                                                                name)), (axis, name)
        assert fig5.axis(axis).loop is None
        assert fig5.axis(axis).metrics.saturated_time_s == 0.0


def test_floor_zmp_and_traction_of_the_model1_jolt_by_hand(fig5, plant: Plant) -> None:  # noqa: ANN001
    """At the step (t = 1 s) the state is still 0, so u = K x_d exactly: f = K_fv 3.5,
    tau = K_tv 3.5, a = (B K)_11 3.5. Then p = (-tau - h_p f + (h_p - h_c) m_c a) / (M g)
    (docs 13), the rear axle at -0.15 m carries N_r = M g (0.15 - p) / 0.3 and the ratio is
    |f| / (0.8 N_r); sideways (roll, Model 2, 1 m/s) |f_y| / (0.8 M g)."""
    k = int(np.argmin(np.abs(fig5.t_s - 1.0)))
    M, g, h_p, h_c = plant.total_mass_kg, plant.g_mps2, 0.28, 0.13
    for axis, v in (("pitch", 3.5), ("roll", 1.0)):
        K = fig5.axis(axis).design.K
        A, B = linear_model(plant, axis)
        f, tau, a = K[0, 0] * v, K[1, 0] * v, (B @ K)[0, 0] * v
        s = -1.0 if axis == "pitch" else 1.0
        p = (s * tau - h_p * f + (h_p - h_c) * plant.m_c_kg * a) / (M * g)
        half = plant.half_span_m(axis)
        series = fig5.series()
        assert series[f"{axis}.zmp_floor_norm"][k] == pytest.approx(p / half, rel=1e-9)
        if axis == "pitch":
            ratio = abs(f) / (0.8 * M * g * (0.15 - p) / 0.3)
        else:
            ratio = abs(f) / (0.8 * M * g)
        assert series[f"{axis}.traction_ratio"][k] == pytest.approx(ratio, rel=1e-9)
        assert fig5.axis(axis).metrics.traction_ratio_peak == pytest.approx(ratio, rel=1e-9)
    m = fig5.pitch.metrics
    assert m.slip and m.slip_start_s == pytest.approx(1.0) and 0.02 < m.slip_time_s < 0.05
    assert not fig5.roll.metrics.slip and fig5.roll.metrics.slip_time_s == 0.0


def test_the_driven_axle_sits_on_the_polygons_rear_edge() -> None:
    """A 0.4 m wheel base (half span 0.2 m): N_r = N (0.2 - p) / 0.4 at the jolt."""
    r = run(preset="paper-fig5-left", plant={"half_span_pitch_m": 0.2, "wheel_friction": 0.5})
    k = int(np.argmin(np.abs(r.t_s - 1.0)))
    p = r.series()["pitch.zmp_floor_norm"][k] * 0.2
    N = r.scenario.plant.total_mass_kg * r.scenario.plant.g_mps2
    f = r.pitch.response.f_n[k]
    assert r.series()["pitch.traction_ratio"][k] == pytest.approx(
        abs(f) / (0.5 * N * (0.2 - p) / 0.4), rel=1e-12)


def test_whole_system_floor_zmp_of_a_frozen_arm_on_an_accelerating_base() -> None:
    """The kernel's ZMP twin with the arm frozen (no joint motion) on a base accelerating at
    a, from the arm's wrench: every body accelerates at a, so p = (sum m x g - sum m z a) /
    (M g) with heights from the floor: the arm's bodies h_p above their pivot-frame z, the
    cart (m_c, link 1's mass included) at h_c straight below S."""
    model = arm_model()
    q = np.asarray(model.theta_nominal_rad) + np.array([0.1, 0.2, -0.3, 0.1, -0.1])
    a = np.array([2.5, -1.5, 0.0])
    b = model.body_motion(q, np.zeros(5), np.zeros(5), a)
    g, m_c, h_p, h_c = 9.81, 93.05, 0.28, 0.13
    m = np.asarray(model.body_masses_kg)[1:]
    c = b["c"][1:]
    f = m[:, None] * (b["c_ddot"][1:] + [0.0, 0.0, g])  # links 2..5: no spin
    pivot, floor = np.zeros((2, 1)), np.zeros((2, 1))
    kernel_zmp(tuple(f.sum(0)), tuple(np.cross(c, f).sum(0)), g, m_c, a[0], a[1], h_p, h_c,
               pivot, floor, 0)
    M = m_c + m.sum()
    for i in range(2):
        hand = (m @ c[:, i] * g - (m @ (c[:, 2] + h_p) + m_c * h_c) * a[i]) / (M * g)
        assert floor[i, 0] == pytest.approx(hand, rel=1e-12, abs=1e-15)
        assert pivot[i, 0] == pytest.approx((m @ c[:, i] * g - m @ c[:, 2] * a[i]) / (M * g),
                                            rel=1e-12, abs=1e-15)


@settings(max_examples=25, deadline=None)
@given(theta=arrays(float, 5, elements=st.floats(-1.2, 1.2)),
       qd=arrays(float, 5, elements=st.floats(-3.0, 3.0)),
       qdd=arrays(float, 5, elements=st.floats(-3.0, 3.0)),
       a=arrays(float, 2, elements=st.floats(-5.0, 5.0)),
       heights=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)))
def test_the_kernels_floor_zmp_is_its_numpy_twin(theta, qd, qdd, a, heights) -> None:  # noqa: ANN001
    """kernel_control.zmp_floor on the bias pass's wrench plus S qdd = floor.whole_system_zmp_m,
    any posture, rates, base acceleration and heights (anisotropic inertias)."""
    model = ArmModel.from_params(inertia_diagonals_kgm2=np.array(
        [[0.02, 0.03, 0.04], [0.05, 0.02, 0.03], [0.024, 0.03, 0.01], [0.06, 0.02, 0.05],
         [0.06, 0.07, 0.02]]))
    axes, off, mass, com, inert, *_ = model_arrays(model)
    R, Iw = np.empty((5, 3, 3)), np.empty((5, 3, 3))
    o, z, u, c = (np.empty((5, 3)) for _ in range(4))
    kernel_math.frames(axes, off, com, inert, theta, R, o, z, u, c, Iw)
    M, S, tau = np.empty((5, 5)), np.empty((5, 6)), np.empty(5)
    kernel_math.mass_matrix(mass, o, z, u, c, Iw, M, S)
    w, wd, ao, cdd = (np.empty((5, 3)) for _ in range(4))
    a_base = np.array([a[0], a[1], 0.0])
    F, N = kernel_math.rnea(mass, o, z, u, c, Iw, qd, np.zeros(5), a_base + [0.0, 0.0, 9.81],
                            tau, w, wd, ao, cdd)
    force, moment = arm_wrench(mass, o, z, c, cdd, S, F, N, qdd)
    pivot, floor = np.empty((2, 1)), np.empty((2, 1))
    kernel_zmp(force, moment, 9.81, 93.05, a[0], a[1], *heights, pivot, floor, 0)
    ref = whole_system_zmp_m(model, 9.81, 93.05, theta, qd, qdd, a_base,
                             FloorGeometry(*heights))
    np.testing.assert_allclose(floor[:, 0], ref, atol=1e-12)
    np.testing.assert_allclose(pivot[:, 0], zmp_m(model, 9.81, 93.05, theta, qd, qdd, a_base),
                               atol=1e-12)


def test_the_arm_kernels_floor_zmp_equals_the_numpy_reference() -> None:
    """The compiled loop and the numpy loop (floor.whole_system_zmp_m per sample) agree."""
    fields = {"duration_s": 1.3, "pitch": {"v_des": [[1.0, 3.5]]},
              "roll": {"v_des": [[1.0, 1.0]]}}
    scenario = resolve(ScenarioIn.model_validate(fields))
    fast, slow = run_scenario(scenario).series(), run_scenario(scenario, compiled=False).series()
    for name in ("zmp.x_floor_norm", "zmp.y_floor_norm"):
        assert np.abs(fast[name]).max() > 0.1
        np.testing.assert_allclose(fast[name], slow[name], rtol=0, atol=1e-9, err_msg=name)


def test_a_force_limit_clips_the_reverse_jolt_along_the_analytic_bang_phase(plant: Plant) -> None:
    """Model 2 on pitch, 3.5 m/s from t = 0, f within 600 N: while f is clipped the loop is
    x' = (A - b_tau K_tau) x + b_tau K_tau x_d + b_f f_sat, solved by the matrix exponential;
    the bang ends when |K_f (x_d - x)| falls back to 600 N (Brent)."""
    r = run(preset="relaxed-zmp", pitch={"v_des": [[0.0, 3.5]], "f_max_n": 600.0},
            duration_s=3.0)
    K, (A, B) = r.pitch.design.K, linear_model(plant, "pitch")
    bang = bang_phase(A, B, K, np.array([3.5, 0.0, 0.0]), 600.0)
    f_sat, x_bang, t_end = bang.f_sat, bang.x, bang.t_end_s
    t, resp = r.t_s, r.pitch.response
    inside = t < t_end - 1e-3
    assert inside.sum() > 50
    x = np.stack([resp.v_mps, resp.phi_rad, resp.phi_dot_radps], 1)[inside]
    expected = np.array([x_bang(s) for s in t[inside]])
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert np.all(resp.f_n[inside] == f_sat) and np.abs(resp.f_n).max() == 600.0
    m = r.pitch.metrics
    assert m.saturated_time_f_s == pytest.approx(t_end, abs=1e-3)
    assert m.saturated_time_s >= m.saturated_time_f_s and m.saturated_time_tau_s == 0.0
    assert m.status == "ok"


def test_limits_that_never_bind_reproduce_the_exact_path(fig5) -> None:  # noqa: ANN001
    """1 MN and 1 MN m never clip: the RK4 loop equals the exact recursion to 1e-9."""
    r = run(pitch={"f_max_n": 1e6, "tau_max_nm": 1e6}, roll={"tau_max_nm": 1e6})
    for axis in ("pitch", "roll"):
        assert r.axis(axis).loop is not None
        for name in ("v_mps", "phi_rad", "f_n", "tau_nm"):
            exact = getattr(fig5.axis(axis).response, name)
            np.testing.assert_allclose(getattr(r.axis(axis).response, name), exact, rtol=0,
                                       atol=1e-9 * np.abs(exact).max())
        assert r.axis(axis).metrics.saturated_time_s == 0.0


def test_a_limit_the_pendulum_cannot_live_with_is_reported() -> None:
    """Model 1 needs ~640 N at its jolt (>= 402 N to catch the pendulum): 300 N loses it."""
    r = run(preset="paper-fig5-left", pitch={"f_max_n": 300.0})
    assert r.pitch.metrics.status.startswith("stopped at t = ") and "fell" in r.pitch.metrics.status
    assert np.all(np.isfinite(r.series()["pitch.phi_rad"]))
    # the held samples after the stop are no steady state: no steady-state error, no settling
    assert r.pitch.metrics.steady_state_error_mps is None
    assert r.pitch.metrics.settling_time_s is None
    assert r.roll.metrics.steady_state_error_mps == pytest.approx(0.0, abs=1e-3)  # roll ran


def dop853(plant: Plant, axis: str, K: np.ndarray, v: float, t_step: float,
           t: np.ndarray, f_max: float) -> np.ndarray:
    """The nonlinear plant (plant.nonlinear_derivative) under the same clipped feedback, by
    scipy's DOP853 (rtol = atol = 1e-12), before and after the step."""
    def f(_t: float, x: np.ndarray, vd: float) -> np.ndarray:
        u = np.clip(K @ (np.array([vd, 0.0, 0.0]) - x), [-f_max, -np.inf], [f_max, np.inf])
        return nonlinear_derivative(plant, axis, x, u)

    out = np.zeros((len(t), 3))
    after = t > t_step
    sol = solve_ivp(f, (t_step, t[-1]), np.zeros(3), method="DOP853", rtol=1e-12, atol=1e-12,
                    args=(v,), dense_output=True)
    out[after] = sol.sol(t[after]).T
    return out


@pytest.mark.parametrize("axis,preset,v,f_max", [("pitch", "paper-fig5-left", 3.5, 500.0),
                                                 ("roll", "paper-fig5-right", 1.0, math.inf)])
def test_the_nonlinear_pendulum_runs_beside_the_linear_one(plant: Plant, axis: str,
                                                           preset: str, v: float,
                                                           f_max: float) -> None:
    """Same gains, limits and command: DOP853 on the nonlinear equations agrees (2e-5 of the
    peak, phase 1's RK4 bound at 1 ms with a clip), the linear series are those of the run
    without the nonlinear pendulum, and the deviation metric is its floor ZMP's peak
    difference."""
    limit = None if math.isinf(f_max) else f_max
    base = run(preset=preset, **{axis: {"f_max_n": limit}})
    r = run(preset=preset, **{axis: {"f_max_n": limit, "nonlinear": True}})
    s = r.series()
    ref = dop853(plant, axis, r.axis(axis).design.K, v, 1.0, r.t_s, f_max)
    for i, name in enumerate(("v_mps", "phi_rad")):
        got = s[f"{axis}.nonlinear.{name}"]
        np.testing.assert_allclose(got, ref[:, i], rtol=0, atol=2e-5 * np.abs(ref[:, i]).max())
    for name in ("v_mps", "phi_rad", "f_n", "zmp_floor_norm"):
        assert np.array_equal(s[f"{axis}.{name}"], base.series()[f"{axis}.{name}"]), name
    deviation = np.abs(s[f"{axis}.nonlinear.zmp_floor_norm"] - s[f"{axis}.zmp_floor_norm"]).max()
    assert r.axis(axis).metrics.nonlinear_zmp_deviation == pytest.approx(deviation, rel=1e-12)
    assert r.axis(axis).metrics.nonlinear_status == "ok"
    assert base.axis(axis).metrics.nonlinear_zmp_deviation is None
    assert f"{axis}.nonlinear.v_mps" not in base.series()


def test_a_small_step_is_linear_within_one_percent() -> None:
    """0.1 m/s (phi ~ 0.5 deg): nonlinear = linear within 1 % of each series' peak."""
    r = run(preset="paper-fig5-left", pitch={"v_des": [[1.0, 0.1]], "nonlinear": True})
    s = r.series()
    for name in ("v_mps", "accel_mps2", "phi_rad", "f_n", "tau_nm", "zmp_floor_norm"):
        lin, nl = s[f"pitch.{name}"], s[f"pitch.nonlinear.{name}"]
        assert np.abs(nl - lin).max() <= 0.01 * np.abs(lin).max(), name


@pytest.mark.parametrize("preset,axis,key", [("paper-fig5-left", "pitch", "x"),
                                             ("paper-fig5-right", "roll", "y")])
def test_the_inertia_equivalent_pendulum_is_closer_to_the_whole_system(
        plant: Plant, preset: str, axis: str, key: str) -> None:
    """On the Fig. 5 scenarios its linear ZMP is closer to the whole system's (pivot plane,
    where the paper's model lives) than the point mass's; its design is the one on
    pendulum_equivalent.equivalent_plant (m l and J about the pivot kept)."""
    point = run(preset=preset)
    eq = run(preset=preset, plant={"pendulum": "inertia_equivalent"})
    name = f"zmp_linear_diff_peak_{key}_norm"
    assert eq.arm.metrics[name] < 0.8 * point.arm.metrics[name]
    expected = equivalent_plant(plant, pivot_inertia(arm_model(), axis))
    model = eq.axis(axis).plant
    for field in ("m_c_kg", "m_p_kg", "l_m"):
        assert getattr(model, field) == pytest.approx(getattr(expected, field), rel=1e-12)
    np.testing.assert_allclose(eq.axis(axis).design.K,
                               design_axis(expected, axis, getattr(eq.scenario, axis).Q,
                                           getattr(eq.scenario, axis).R).K, rtol=1e-9)
    # the physical cart stays the scenario's: the whole-system ZMP's cart is unchanged
    assert eq.scenario.plant.m_c_kg == plant.m_c_kg


def test_the_inertia_equivalent_pendulum_and_the_07_g_calibration(plant: Plant) -> None:
    """Model 1's jolt is (B K)_11 v with the equivalent's heavier cart (m_c + m_p - m_eq):
    it falls below the paper's 0.7 g the default m_c is calibrated to (docs 16)."""
    eq = run(preset="paper-fig5-left", plant={"pendulum": "inertia_equivalent"})
    A, B = linear_model(eq.pitch.plant, "pitch")
    jolt_g = abs((B @ eq.pitch.design.K)[0, 0]) * 3.5 / plant.g_mps2
    assert eq.pitch.metrics.peak_accel_g == pytest.approx(jolt_g, rel=1e-9)
    assert 0.6 < jolt_g < 0.69


def test_same_scenario_same_series_bit_for_bit() -> None:
    fields = {"duration_s": 2.0, "pitch": {"f_max_n": 500.0, "nonlinear": True},
              "roll": {"tau_max_nm": 30.0, "nonlinear": True},
              "plant": {"pendulum": "inertia_equivalent", "pivot_height_m": 0.35}}
    a, b = run(**fields).series(), run(**fields).series()
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), name


def test_the_loop_on_a_finer_arm_grid_is_sampled_like_the_exact_path() -> None:
    """A 4 kHz arm: the clipped axis runs on the 0.25 ms grid, the output keeps every 4th."""
    r = run(duration_s=1.5, arm={"control_rate_hz": 4000.0},
            pitch={"v_des": [[1.0, 3.5]], "f_max_n": 500.0})
    loop = r.pitch.loop
    assert loop is not None and len(loop.t_s) == 4 * (len(r.t_s) - 1) + 1
    assert np.array_equal(r.pitch.response.f_n, loop.f_n[::4])
    direct = simulate_axis_loop(r.pitch.plant, "pitch", r.pitch.design.K,
                                VelocityCommand.from_breakpoints([[1.0, 3.5]]), loop.t_s,
                                f_max_n=500.0, floor=floor_of(r.scenario.plant))
    assert np.array_equal(direct.v_mps, loop.v_mps)


limits_strategy = st.fixed_dictionaries({
    "plant": st.fixed_dictionaries({
        "pivot_height_m": st.floats(0.0, 2.0), "wheel_friction": st.floats(0.01, 5.0),
        "pendulum": st.sampled_from(["point_mass", "inertia_equivalent"])},
        optional={"cart_com_height_m": st.floats(0.0, 2.0)}),
    "pitch": st.fixed_dictionaries({}, optional={
        "f_max_n": st.floats(0.0, 2000.0), "tau_max_nm": st.floats(0.0, 300.0),
        "nonlinear": st.booleans()}),
    "roll": st.fixed_dictionaries({}, optional={
        "f_max_n": st.floats(0.0, 2000.0), "tau_max_nm": st.floats(0.0, 300.0),
        "nonlinear": st.booleans()}),
    "preset": st.sampled_from(["paper-fig5", "relaxed-zmp", "paper-fig6"]),
})


@settings(max_examples=20, deadline=None)
@given(limits_strategy)
def test_any_valid_limits_run_finite_or_are_refused_by_name(fields: dict) -> None:
    """Falling pendulums, zero limits, unloaded axles: the run returns finite series and
    JSON-able metrics, or a ParameterError naming a field (never a crash or a NaN)."""
    from kdmr_core.errors import ParameterError
    try:
        result = run(duration_s=2.0, **fields)
    except ParameterError as exc:
        assert exc.field.split(".")[0] in {"pitch", "roll", "plant", "arm"}, exc
        return
    for name, values in result.series().items():
        assert np.all(np.isfinite(values)), name
    for axis in ("pitch", "roll"):
        json.dumps(result.axis(axis).metrics.as_json(), allow_nan=False)
        m = result.axis(axis).metrics
        assert 0.0 <= m.saturated_time_s <= 2.0 and m.traction_ratio_peak <= 1e3
    json.dumps(result.arm.metrics.as_json(), allow_nan=False)
