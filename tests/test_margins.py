"""Loop margins against textbook loops, python-control, eigenvalues and the LQR's guarantees."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize_scalar

from kdmr_core.lqr import design_axis
from kdmr_core.margins import (
    disk_gain_phase,
    input_loops,
    input_margins,
    loop_transfer,
    margins,
)
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R

WEIGHTS = {"fixed-zmp": (MODEL1_Q, MODEL1_R), "relaxed-zmp": (MODEL2_Q, MODEL2_R)}
REST_KEYS = {"input", "gain_margin", "phase_margin_deg", "gain_crossover_radps",
             "phase_crossover_radps", "disk_margin"}


def _dense_disk_margin(L: ct.TransferFunction) -> float:
    """alpha = min_w 1 / |1/(1 + L(jw)) - 1/2| by numpy on 0, a 40000-point grid and w -> inf,
    the grid's minimum polished by scipy's bounded scalar minimizer in log w."""
    num, den = np.asarray(L.num[0][0], float), np.asarray(L.den[0][0], float)

    def alpha(w: np.ndarray | float) -> np.ndarray:
        s = 1j * np.asarray(w)
        S = np.polyval(den, s) / (np.polyval(den, s) + np.polyval(num, s))
        return 1.0 / np.abs(S - 0.5)

    w = np.logspace(-5, 5, 40000)
    a = alpha(w)
    k = int(np.argmin(a))
    lo, hi = np.log(w[max(k - 1, 0)]), np.log(w[min(k + 1, w.size - 1)])
    best = minimize_scalar(lambda x: float(alpha(np.exp(x))), bounds=(lo, hi),
                           method="bounded", options={"xatol": 1e-12})
    return float(min(best.fun, a.min(), float(alpha(0.0)), 2.0))  # S(inf) = 1: alpha -> 2


@pytest.mark.parametrize("k", [0.5, 2.0, 4.0])
def test_type1_third_order_loop_matches_its_analytic_margins(k: float) -> None:
    """L = k / (s (s+1)(s+2)): phase -180 deg at w = sqrt(2), where |L| = k/6, so GM = 6/k;
    |L| = 1 where w^6 + 5 w^4 + 4 w^2 = k^2, PM = 90 - atan(w) - atan(w/2)."""
    L = ct.tf([k], [1.0, 3.0, 2.0, 0.0])
    m = margins(L, "f")
    assert m.gain_margin == pytest.approx(6.0 / k, rel=1e-12)
    assert m.gain_margin_upper == pytest.approx(6.0 / k, rel=1e-12)
    assert m.gain_margin_lower is None
    assert m.phase_crossover_radps == pytest.approx(np.sqrt(2.0), rel=1e-12)
    roots = np.roots([1.0, 0.0, 5.0, 0.0, 4.0, 0.0, -k * k])
    wc = float(max(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0))
    assert m.gain_crossover_radps == pytest.approx(wc, rel=1e-10)
    assert m.phase_margin_deg == pytest.approx(
        90.0 - np.degrees(np.arctan(wc) + np.arctan(wc / 2)), rel=1e-10)
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(L)  # python-control's default choice agrees
    assert (m.gain_margin, m.phase_margin_deg, m.phase_crossover_radps,
            m.gain_crossover_radps) == pytest.approx((gm, pm, wpc, wgc), rel=1e-12)
    assert m.disk_margin == pytest.approx(_dense_disk_margin(L), rel=1e-7)


@pytest.mark.parametrize(("k", "a"), [(2.0, 1.0), (10.0, 3.0)])
def test_first_order_loop_has_infinite_gain_margin(k: float, a: float) -> None:
    """L = k / (s + a), k > a: the phase never reaches -180 deg (GM infinite, None);
    |L| = 1 at w = sqrt(k^2 - a^2), PM = 180 - atan(w / a)."""
    m = margins(ct.tf([k], [1.0, a]), "tau")
    wc = np.sqrt(k * k - a * a)
    assert m.gain_margin is None and m.gain_margin_upper is None and m.gain_margin_lower is None
    assert m.phase_crossover_radps is None
    assert m.gain_crossover_radps == pytest.approx(wc, rel=1e-12)
    assert m.phase_margin_deg == pytest.approx(180.0 - np.degrees(np.arctan(wc / a)), rel=1e-12)
    assert ct.stability_margins(ct.tf([k], [1.0, a]))[0] == np.inf
    d = m.to_dict()
    assert REST_KEYS <= set(d)
    assert d["gain_margin"] is None
    json.dumps(d, allow_nan=False)


def test_unstable_first_order_loop_has_a_gain_reduction_margin() -> None:
    """L = 2 / (s - 1): the closed-loop pole 1 - 2g is stable iff g > 1/2, a lower margin 1/2
    crossed at w = 0; |L| = 1 at w = sqrt(3), phase -180 + 60, PM = 60 deg; S(0) = 1/(1 - 2)
    = -1, so the balanced disk margin is 1 / |-1 - 1/2| = 2/3 at w = 0."""
    m = margins(ct.tf([2.0], [1.0, -1.0]), "f")
    assert m.gain_margin == pytest.approx(0.5, rel=1e-12)
    assert m.gain_margin_lower == pytest.approx(0.5, rel=1e-12) and m.gain_margin_upper is None
    assert m.phase_crossover_radps == 0.0
    assert m.phase_margin_deg == pytest.approx(60.0, rel=1e-12)
    assert m.gain_crossover_radps == pytest.approx(np.sqrt(3.0), rel=1e-12)
    assert m.disk_margin == pytest.approx(2.0 / 3.0, rel=1e-12)
    assert m.disk_margin_radps == 0.0


def test_integrator_has_disk_margin_two_at_every_frequency() -> None:
    """L = 1/s: |(1 - L)/(1 + L)| = |jw - 1| / |jw + 1| = 1, alpha = 2 for all w; PM = 90."""
    m = margins(ct.tf([1.0], [1.0, 0.0]), "f")
    assert m.disk_margin == pytest.approx(2.0, rel=1e-12)
    assert m.phase_margin_deg == pytest.approx(90.0, rel=1e-12)
    assert m.gain_margin is None and m.disk_gain_margin is None
    assert m.disk_phase_margin_deg == pytest.approx(90.0, rel=1e-12)


def test_disk_gain_and_phase_equal_python_controls() -> None:
    """Our (2 + a)/(2 - a) and 2 atan(a/2) against control.disk_margins' DGM (dB) and DPM."""
    omega = np.logspace(-2, 2, 400)
    for L in (ct.tf([2.0], [1.0, 3.0, 2.0, 0.0]), ct.tf([3.0, 1.0], [1.0, 1.0, 4.0, 0.0])):
        dm, dgm, dpm = ct.disk_margins(L, omega, skew=0.0, returnall=True)
        for a, g_db, p in zip(dm, dgm, dpm, strict=True):
            gain, phase = disk_gain_phase(float(a))
            if np.isinf(g_db):
                assert gain is None and a >= 2.0 * (1 - 1e-12)
            else:
                assert gain is not None
                assert 20 * np.log10(gain) == pytest.approx(g_db, rel=1e-9)
            assert phase == pytest.approx(p, rel=1e-9)


def _loops(plant: Plant, axis: str, preset: str):  # type: ignore[no-untyped-def]
    Q, R = WEIGHTS[preset]
    A, B = linear_model(plant, axis)
    return A, B, design_axis(plant, axis, Q, R).K


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
def test_loop_transfer_is_the_state_space_loop_and_closing_it_restores_the_design(
        plant: Plant, axis: str, preset: str) -> None:
    """L_i(jw) = K_i (jwI - A + b_j K_j)^-1 b_i by a direct solve; and 1 + L_i = 0 exactly at the
    closed-loop poles of A - B K (return difference: negative feedback w = -K_i x is the design)."""
    A, B, K = _loops(plant, axis, preset)
    poles = np.linalg.eigvals(A - B @ K)
    for i in range(2):
        j = 1 - i
        L = loop_transfer(A, B, K, i)
        Aj = A - np.outer(B[:, j], K[j])
        for w in (0.05, 1.0, 7.0, 300.0):
            ref = K[i] @ np.linalg.solve(1j * w * np.eye(3) - Aj, B[:, i])
            assert complex(L(1j * w)) == pytest.approx(ref, rel=1e-9)
        num, den = np.asarray(L.num[0][0]), np.asarray(L.den[0][0])
        char = np.polyadd(den, num)  # numerator of 1 + L
        np.testing.assert_allclose(np.sort_complex(np.roots(char)), np.sort_complex(poles),
                                   rtol=1e-8)


def _stable(A: np.ndarray, B: np.ndarray, K: np.ndarray, i: int, k: float) -> bool:
    gains = np.eye(2)
    gains[i, i] = k
    return bool(np.all(np.linalg.eigvals(A - B @ gains @ K).real < 0))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
def test_lqr_guaranteed_margins_in_each_input_channel(plant: Plant, axis: str,
                                                      preset: str) -> None:
    """Diagonal R: the loop broken at either input, the other closed, tolerates any gain in
    (1/2, inf) and any phase within 60 deg (Safonov & Athans 1977): PM >= 60 deg, the lower gain
    margin <= 1/2, no upper one; |1 + L_i| >= 1 puts the Nyquist plot outside the unit disk at
    -1, which contains the balanced disk of alpha = 2/3, so alpha >= 2/3."""
    A, B, K = _loops(plant, axis, preset)
    for i, m in enumerate(input_margins(A, B, K)):
        assert m.input == ("f", "tau")[i]
        assert m.phase_margin_deg is None or m.phase_margin_deg >= 60.0
        assert m.gain_margin_upper is None
        assert m.gain_margin_lower is None or m.gain_margin_lower <= 0.5
        assert m.disk_margin >= 2.0 / 3.0
        for k in (0.5 * (1 + 1e-9), 1.0, 10.0, 1e4):  # the eigenvalues agree
            assert _stable(A, B, K, i, k), k
        L = loop_transfer(A, B, K, i)
        w = np.logspace(-3, 4, 3000)
        assert np.all(np.abs(1.0 + np.asarray(L(1j * w))) >= 1.0 - 1e-9)
        assert m.disk_margin == pytest.approx(_dense_disk_margin(L), rel=1e-7)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
def test_lower_gain_margin_is_where_the_eigenvalues_cross(plant: Plant, axis: str,
                                                          preset: str) -> None:
    """Independent of the polynomial route: A - B diag(k) K is stable just above the lower
    margin and unstable just below it."""
    A, B, K = _loops(plant, axis, preset)
    found = 0
    for i, m in enumerate(input_margins(A, B, K)):
        if m.gain_margin_lower is not None:
            found += 1
            assert _stable(A, B, K, i, m.gain_margin_lower * (1 + 1e-6))
            assert not _stable(A, B, K, i, m.gain_margin_lower * (1 - 1e-6))
        else:
            assert _stable(A, B, K, i, 1e-6)
    assert found == 1  # the loop that sees the unstable pendulum has one, the other none


def test_fixed_zmp_force_loop_figures(plant: Plant) -> None:
    """The values the dashboard will show for Model 1's force loop: PM just above the LQR's 60
    deg, gain reduction to 0.44 before the pendulum falls; the torque loop barely acts (no
    crossovers, alpha -> 2 at high frequency)."""
    A, B, K = _loops(plant, "pitch", "fixed-zmp")
    f, tau = input_margins(A, B, K)
    assert 60.0 < f.phase_margin_deg < 62.0  # type: ignore[operator]
    assert 0.43 < f.gain_margin < 0.46  # type: ignore[operator]
    assert tau.gain_crossover_radps is None and tau.phase_margin_deg is None
    assert tau.disk_margin == pytest.approx(2.0, rel=1e-9) and tau.disk_margin_radps is None


@pytest.mark.parametrize("preset", WEIGHTS)
def test_bode_data_and_markers(plant: Plant, preset: str) -> None:
    """200 log-spaced points covering the crossovers, the loop's and the closed loop's poles;
    markers on the curve:
    |L| = 1 (0 dB) with phase -180 + PM at the gain crossover, phase -180 and |L| = 1/GM at the
    phase crossover; the phase continuous and equal to arg L mod 360."""
    A, B, K = _loops(plant, "pitch", preset)
    closed = np.abs(np.linalg.eigvals(A - B @ K))
    for i, (m, r) in enumerate(input_loops(A, B, K)):
        assert r is not None and m == input_margins(A, B, K)[i]
        L = loop_transfer(A, B, K, i)
        w = r.omega_radps
        assert w[0] < closed.min() and w[-1] > closed.max()
        assert w.size == 200 and not w.flags.writeable
        np.testing.assert_allclose(np.diff(np.log(w)), np.log(w[1] / w[0]), rtol=1e-9)
        poles = np.abs(L.poles())
        poles = poles[poles > 0]
        assert w[0] < poles.min() and w[-1] > poles.max()
        np.testing.assert_allclose(r.magnitude, np.abs(L(1j * w)), rtol=1e-12)
        np.testing.assert_allclose(r.magnitude_db, 20 * np.log10(r.magnitude), rtol=1e-12)
        wrapped = np.angle(np.asarray(L(1j * w)), deg=True)
        np.testing.assert_allclose(np.mod(r.phase_deg - wrapped + 180, 360) - 180, 0, atol=1e-9)
        assert np.all(np.abs(np.diff(r.phase_deg)) < 90)
        marks = {mk.kind: mk for mk in r.markers}
        if m.gain_crossover_radps is not None:
            gc = marks["gain_crossover"]
            assert w[0] < gc.omega_radps < w[-1]
            assert gc.magnitude == pytest.approx(1.0, rel=1e-9)
            assert gc.magnitude_db == pytest.approx(0.0, abs=1e-8)
            assert gc.phase_deg == pytest.approx(-180.0 + m.phase_margin_deg, abs=1e-9)
        if m.phase_crossover_radps is not None:
            pc = marks["phase_crossover"]
            assert pc.phase_deg == pytest.approx(-180.0, abs=1e-9)
            assert pc.magnitude == pytest.approx(1.0 / m.gain_margin, rel=1e-9)
        if m.disk_margin_radps is not None:
            dk = marks["disk_margin"]
            S = 1.0 / (1.0 + complex(L(1j * dk.omega_radps)))
            assert 1.0 / abs(S - 0.5) == pytest.approx(m.disk_margin, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(m_c=st.floats(20.0, 500.0), m_p=st.floats(5.0, 100.0), length=st.floats(0.1, 1.5),
       q=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
       r=st.lists(st.floats(-6.0, 2.0), min_size=2, max_size=2),
       axis=st.sampled_from(["pitch", "roll"]))
def test_lqr_guarantees_hold_on_random_plants_and_diagonal_weights(
        m_c: float, m_p: float, length: float, q: list[float], r: list[float],
        axis: str) -> None:
    """The same guarantees as above for any plant and any diagonal Q (v weighted), R."""
    plant = Plant(m_c_kg=m_c, m_p_kg=m_p, l_m=length)
    Q, R = np.diag(10.0 ** np.array(q)), np.diag(10.0 ** np.array(r))
    A, B = linear_model(plant, axis)
    K = design_axis(plant, axis, Q, R).K
    for i, m in enumerate(input_margins(A, B, K)):
        assert m.phase_margin_deg is None or m.phase_margin_deg >= 60.0 - 1e-6
        assert m.gain_margin_upper is None
        assert m.gain_margin_lower is None or m.gain_margin_lower <= 0.5 + 1e-9
        assert m.disk_margin >= 2.0 / 3.0 - 1e-9
        assert _stable(A, B, K, i, 0.5 * (1 + 1e-6)) and _stable(A, B, K, i, 1e3)
