"""One axis' design insight against python-control, the analytic zeros, the Design tab's data."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from kdmr_core.design_insight import axis_insight, design_step
from kdmr_core.lqr import design_axis
from kdmr_core.margins import balanced_disk_alpha, loop_transfer
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.run import run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from web.design_data import (
    JW_EXTENT,
    LOOPS,
    PZ_SERIES,
    bode_data,
    held_decades,
    held_range,
    pole_zero_data,
    run_insight,
)
from web.design_table import design_table

WEIGHTS = {"fixed-zmp": (MODEL1_Q, MODEL1_R), "relaxed-zmp": (MODEL2_Q, MODEL2_R)}


def _insight(plant: Plant, axis: str, preset: str, dt: float = 1e-3):  # type: ignore[no-untyped-def]
    Q, R = WEIGHTS[preset]
    return axis_insight(plant, axis, design_axis(plant, axis, Q, R), Q, R, dt)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
@pytest.mark.parametrize("dt", [1e-3, 0.02])
def test_discrete_poles_are_those_of_the_c2d_loop_and_damp_reads_them(
        plant: Plant, axis: str, preset: str, dt: float) -> None:
    """z = eig(Ad - Bd K_d) with (Ad, Bd) python-control's ZOH c2d at dt; each row's zeta and
    omega_n are python-control's damp of that discrete closed loop (log(z) / dt)."""
    ins = _insight(plant, axis, preset, dt)
    A, B = linear_model(plant, axis)
    d = ct.c2d(ct.ss(A, B, np.eye(3), 0), dt, method="zoh")
    closed = ct.ss(d.A - d.B @ ins.discrete.K, d.B, np.eye(3), 0, dt)
    z = np.sort_complex(np.linalg.eigvals(closed.A))
    ours = np.sort_complex(np.array([complex(p.re, p.im) for p in ins.discrete_poles]))
    np.testing.assert_allclose(ours, z, rtol=1e-10, atol=1e-12)
    wn, zeta, poles = ct.damp(closed, doprint=False)
    for p in ins.discrete_poles:
        k = int(np.argmin(np.abs(poles - complex(p.re, p.im))))
        assert p.natural_frequency_radps == pytest.approx(wn[k], rel=1e-9)
        assert p.damping == pytest.approx(zeta[k], rel=1e-9, abs=1e-12)
        assert p.magnitude == pytest.approx(abs(poles[k]), rel=1e-12)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_poles_near_exp_lambda_dt_at_1_khz(plant: Plant, axis: str) -> None:
    """At 1 kHz each discrete pole is e^{lambda dt} of a continuous one to O(dt^3)
    (docs/model.md 12): |z - e^{lambda dt}| < 1e-7, and its equivalent frequency is the
    continuous pole's within 1e-4 relative."""
    ins = _insight(plant, axis, "relaxed-zmp")
    cont = np.array([complex(p.re, p.im) for p in ins.poles])
    for p in ins.discrete_poles:
        z = complex(p.re, p.im)
        gap = np.abs(np.exp(cont * 1e-3) - z)
        k = int(np.argmin(gap))
        assert gap[k] < 1e-7
        assert p.natural_frequency_radps == pytest.approx(abs(cont[k]), rel=1e-4)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_the_rhp_zero_stays_while_r_f_moves_the_poles(plant: Plant, axis: str) -> None:
    """Dragging R f from 1e-6 to 1e-1: the closed-loop poles change, the open-loop zero of
    v/f stays at +sqrt(g/l) (a property of the plant, not of the weights)."""
    rhp = np.sqrt(plant.g_mps2 / plant.l_m)
    seen = []
    for r_f in (1e-6, 3e-5, 1e-3, 1e-1):
        Q, R = MODEL1_Q, [[r_f, 0.0], [0.0, 100.0]]
        ins = axis_insight(plant, axis, design_axis(plant, axis, Q, R), Q, R, 1e-3)
        assert ins.rhp_zeros.size == 1
        assert ins.rhp_zeros[0].real == pytest.approx(rhp, rel=1e-12)
        seen.append(min(p.natural_frequency_radps for p in ins.poles))
    assert np.all(np.diff(seen) < 0)  # a costlier force: a slower closed loop


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
def test_disk_alpha_equals_python_controls_disk_margins(plant: Plant, axis: str,
                                                         preset: str) -> None:
    """2 |den + num| / |den - num| = python-control's disk_margins (skew 0) at every
    frequency of a grid, for both broken loops."""
    Q, R = WEIGHTS[preset]
    A, B = linear_model(plant, axis)
    K = design_axis(plant, axis, Q, R).K
    omega = np.concatenate([[0.0], np.logspace(-3, 3, 300)])
    for i in range(2):
        L = loop_transfer(A, B, K, i)
        ref = ct.disk_margins(L, omega, skew=0.0, returnall=True)[0]
        ours = balanced_disk_alpha(L.num[0][0], L.den[0][0], omega)
        np.testing.assert_allclose(ours, ref, rtol=1e-9)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
@pytest.mark.parametrize("band", [0.02, 0.05])
def test_design_step_equals_python_controls_step_info(plant: Plant, axis: str, preset: str,
                                                      band: float) -> None:
    """The unit step of v_des -> v, x' = (A - B K) x + B K e1 v_des, by python-control's
    step_response on the same instants, read by python-control's step_info with the loop's
    DC gain as final value; undershoot is -min v, overshoot max(v - 1, 0) in %."""
    Q, R = WEIGHTS[preset]
    A, B = linear_model(plant, axis)
    design = design_axis(plant, axis, Q, R)
    step = design_step(plant, axis, design, band)
    K = design.K
    sys = ct.ss(A - B @ K, B @ K[:, :1], np.eye(1, 3), 0)
    t = np.linspace(0.0, step.duration_s, 5001)
    y = ct.step_response(sys, t).outputs
    final = float(ct.dcgain(sys))  # 1: v follows a constant command (the cart's integrator)
    assert final == pytest.approx(1.0, rel=1e-9)
    info = ct.step_info(y, t, yfinal=final, SettlingTimeThreshold=band)
    dt = t[1]
    assert step.rise_time_s == pytest.approx(info["RiseTime"], abs=1.01 * dt)
    assert step.settling_time_s == pytest.approx(info["SettlingTime"], abs=1.01 * dt)
    assert step.undershoot_mps == pytest.approx(max(0.0, -y.min()), rel=1e-6, abs=1e-12)
    assert step.overshoot_pct == pytest.approx(100 * max(0.0, y.max() - 1.0), abs=1e-6)
    assert step.settling_band == band


def test_design_tab_data_place_every_pole_and_zero(plant: Plant) -> None:
    """The s-plane series hold exactly the insight's poles (pitch, roll, reference) and the
    zeros of v/f, the RHP one (+sqrt(g/l)) apart; x ascending (uPlot's aligned mode); the
    ranges contain every point. The Bode data are the loop's own response with its markers
    on the curve, and a reference equal to the run itself lies on it."""
    run = run_scenario(resolve(ScenarioIn(duration_s=1.0)))
    ins = run_insight(run)
    chart = pole_zero_data(ins, ins)
    x, ys = chart.data[0], chart.data[1:]
    assert np.all(np.diff(x) >= 0) and len(ys) == len(PZ_SERIES)

    def points(k: int) -> set[tuple[float, float]]:
        keep = np.isfinite(ys[k])
        return {(round(a, 9), round(b, 9)) for a, b in zip(x[keep], ys[k][keep], strict=True)}

    for k, axis in ((0, "pitch"), (1, "roll"), (4, "pitch"), (5, "roll")):
        assert points(k) == {(round(p.re, 9), round(p.im, 9)) for p in ins.axis(axis).poles}
    rhp = np.sqrt(plant.g_mps2 / plant.l_m)
    assert points(3) == {(round(rhp, 9), 0.0)} and points(2) == {(round(-rhp, 9), 0.0)}
    assert points(6) == {(0.0, -JW_EXTENT), (0.0, JW_EXTENT)}
    every = [p for k in range(6) for p in points(k)]
    assert all(chart.x_range[0] < a < chart.x_range[1] and chart.y_range[0] < b
               < chart.y_range[1] for a, b in every)
    for loop, (axis, i) in LOOPS.items():
        mag, phase = bode_data(ins, loop, ins)
        r, m = ins.axis(axis).loop_responses[i], ins.axis(axis).margins[i]
        marked = np.zeros(mag.data[0].size, bool)
        for series in (mag.data[4], mag.data[5], phase.data[4], phase.data[5]):
            marked |= np.isfinite(series)
        on_grid = ~marked  # the curve's own frequencies; the markers' are inserted entries
        assert marked.sum() == len(r.markers)
        np.testing.assert_array_equal(mag.data[0][on_grid], r.omega_radps)
        np.testing.assert_array_equal(mag.data[1][on_grid], r.magnitude_db)
        np.testing.assert_allclose(mag.data[2][on_grid], r.magnitude_db, rtol=1e-12)
        np.testing.assert_array_equal(phase.data[1][on_grid], r.phase_deg)
        if m.gain_crossover_radps is not None:
            assert np.nanmax(np.abs(mag.data[4])) == pytest.approx(0.0, abs=1e-8)
        if m.phase_crossover_radps is not None:
            assert np.nanmax(phase.data[4]) == pytest.approx(-180.0, abs=1e-9)


def test_held_range_moves_only_when_it_must() -> None:
    assert held_range((-10.0, 10.0), (-5.0, 4.0)) == (-10.0, 10.0)  # inside, fills 45 %
    assert held_range((-10.0, 10.0), (-1.0, 1.0)) == pytest.approx((-1.3, 1.3))  # too small
    assert held_range((-10.0, 10.0), (-12.0, 1.0)) == pytest.approx((-13.95, 2.95))  # outside
    assert held_range(None, (0.0, 2.0)) == pytest.approx((-0.3, 2.3))


def test_design_table_shows_k_poles_margins_and_the_rhp_zero() -> None:
    run = run_scenario(resolve(ScenarioIn(duration_s=1.0)))
    ins = run_insight(run)
    text = design_table(run, ins)
    assert f"{run.pitch.design.K[0, 0]:.4g}" in text and f"{ins.pitch.discrete.K[0, 1]:.4g}" in text
    assert f"{ins.pitch.margins[0].phase_margin_deg:.1f}" in text
    assert f"{ins.roll.poles[0].damping:.3f}" in text
    assert "RHP 4.994: reverse action" in text


def test_held_decades_keeps_a_log_axis_that_still_fits() -> None:
    """A Bode axis of whole decades: kept while it holds the need and is not over twice it."""
    assert held_decades((1e-3, 1e3), (1e-2, 1e3)) == (1e-3, 1e3)  # 5 of 6 decades
    assert held_decades((1e-2, 1e3), (1e-3, 1e3)) == (1e-3, 1e3)  # wider: follows
    assert held_decades((1e-3, 1e3), (1.0, 10.0)) == (1.0, 10.0)  # 1 of 6 decades
    assert held_decades(None, (0.1, 100.0)) == (0.1, 100.0)


def test_the_design_tab_reads_the_plant_the_run_designed_on() -> None:
    """An inertia-equivalent pendulum: K is designed on the axis model's plant, so the loop
    broken at f, K_f (sI - (A - b_tau K_tau))^-1 b_f, is that plant's (python-control's phase
    margin of it), not the point-mass plant's of the scenario's fields."""
    run = run_scenario(resolve(ScenarioIn(plant={"pendulum": "inertia_equivalent"})))

    def phase_margin(plant: Plant, axis: str) -> float:
        A, B = linear_model(plant, axis)
        K = run.axis(axis).design.K
        loop = ct.ss(A - np.outer(B[:, 1], K[1]), B[:, [0]], K[[0]], 0)
        return float(ct.stability_margins(loop)[1])

    insight = run_insight(run)
    for axis in ("pitch", "roll"):
        got = insight.axis(axis).margins[0].phase_margin_deg
        assert got == pytest.approx(phase_margin(run.axis(axis).plant, axis), abs=1e-6)
        assert abs(got - phase_margin(run.scenario.plant, axis)) > 1e-3  # the plants differ
