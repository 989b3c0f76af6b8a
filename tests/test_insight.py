"""Pole table and channel zeros against their definitions and hand-derived transfer functions."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kdmr_core.insight import channel_zeros, pole_table, siso_transfer
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R

WEIGHTS = {"fixed-zmp": (MODEL1_Q, MODEL1_R), "relaxed-zmp": (MODEL2_Q, MODEL2_R)}


def test_damping_and_natural_frequency_of_known_poles() -> None:
    """-3 +- 4j: omega_n = 5, zeta = 0.6; -2: zeta = 1; +1: zeta = -1; +-2j: zeta = 0; 0: 0, 0."""
    table = pole_table(np.array([-3 + 4j, -3 - 4j, -2.0, 1.0, 2j, -2j, 0.0]))
    got = np.array([(p.re, p.im, p.damping, p.natural_frequency_radps) for p in table])
    np.testing.assert_allclose(got, [
        (0.0, 0.0, 0.0, 0.0), (1.0, 0.0, -1.0, 1.0),
        (0.0, -2.0, 0.0, 2.0), (-2.0, 0.0, 1.0, 2.0), (0.0, 2.0, 0.0, 2.0),
        (-3.0, -4.0, 0.6, 5.0), (-3.0, 4.0, 0.6, 5.0)], rtol=1e-15, atol=1e-15)


def test_pole_table_agrees_with_python_control_damp_and_the_second_order_form() -> None:
    """Each pole solves s^2 + 2 zeta omega_n s + omega_n^2 = 0 and matches control.damp."""
    sys_ = ct.tf([1.0], np.poly([-0.5 + 3j, -0.5 - 3j, -7.0, 2.0]).real)
    wn, zeta, poles = ct.damp(sys_, doprint=False)
    table = pole_table(poles)
    ref = sorted(zip(wn, zeta, poles, strict=True), key=lambda r: (r[0], r[2].imag))
    for p, (w, z, lam) in zip(table, ref, strict=True):
        assert p.natural_frequency_radps == pytest.approx(w, rel=1e-12)
        assert p.damping == pytest.approx(z, rel=1e-12)
        s = complex(p.re, p.im)
        assert s == pytest.approx(complex(lam), rel=1e-12)
        zw = p.damping * p.natural_frequency_radps
        assert abs(s * s + 2 * zw * s + p.natural_frequency_radps**2) < 1e-12 * abs(s) ** 2


@given(st.lists(st.complex_numbers(max_magnitude=1e4, allow_nan=False, allow_infinity=False,
                                   min_magnitude=1e-3), min_size=1, max_size=8))
def test_damping_and_frequency_place_every_pole_back(poles: list[complex]) -> None:
    """lambda = omega_n (-zeta +- j sqrt(1 - zeta^2)): zeta in [-1, 1], and the two numbers with
    the sign of Im give the pole back (to sqrt(eps) relative: sqrt(1 - zeta^2) amplifies the
    rounding of zeta near |zeta| = 1)."""
    table = pole_table(np.array(poles))
    assert [p.natural_frequency_radps for p in table] == sorted(abs(p) for p in poles)
    for p in table:
        assert -1.0 <= p.damping <= 1.0
        wn, z = p.natural_frequency_radps, p.damping
        rebuilt = wn * complex(-z, np.sign(p.im) * np.sqrt(max(0.0, 1 - z * z)))
        assert abs(rebuilt - complex(p.re, p.im)) <= 4 * np.sqrt(np.finfo(float).eps) * wn


def test_pole_at_rounding_distance_from_the_origin_is_reported_at_the_origin() -> None:
    """A structural integrator computed as 1e-16 must not read as zeta = +-1."""
    table = pole_table(np.array([1e-16, -5.0]))
    assert table[0] == pole_table(np.array([0.0]))[0]
    assert table[0].to_dict() == {"re": 0.0, "im": 0.0, "damping": 0.0,
                                  "natural_frequency_radps": 0.0}
    slow = pole_table(np.array([-1e-6, -5.0]))[0]  # a genuine slow pole stays
    assert slow.natural_frequency_radps == 1e-6 and slow.damping == 1.0


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", WEIGHTS)
def test_closed_loop_pole_table_of_the_presets(plant: Plant, axis: str,
                                               preset: str) -> None:
    """The REST shape; every LQR pole is damped (zeta > 0) and omega_n = |pole|."""
    Q, R = WEIGHTS[preset]
    design = design_axis(plant, axis, Q, R)
    rows = [p.to_dict() for p in pole_table(design.closed_loop_poles)]
    json.dumps(rows, allow_nan=False)
    assert [set(r) for r in rows] == [{"re", "im", "damping", "natural_frequency_radps"}] * 3
    got = np.sort_complex(np.array([complex(r["re"], r["im"]) for r in rows]))
    np.testing.assert_allclose(got, np.sort_complex(design.closed_loop_poles), rtol=1e-14)
    for r in rows:
        assert 0 < r["damping"] <= 1
        assert r["natural_frequency_radps"] == pytest.approx(abs(complex(r["re"], r["im"])))


def _channel(plant: Plant, axis: str, name: str):  # type: ignore[no-untyped-def]
    A, B = linear_model(plant, axis)
    return {c.name: c for c in channel_zeros(A, B)}[name]


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_v_from_f_zeros_are_plus_minus_sqrt_g_over_l(plant: Plant, axis: str) -> None:
    """v/f = (s^2 - g/l) / (m_c s (s^2 - w^2)) (docs/model.md section 1): RHP zero +sqrt(g/l)."""
    c = _channel(plant, axis, "v_mps from f_n")
    root = np.sqrt(plant.g_mps2 / plant.l_m)
    np.testing.assert_allclose(np.sort(c.zeros.real), [-root, root], rtol=1e-12)
    np.testing.assert_allclose(c.zeros.imag, 0.0, atol=1e-12)
    np.testing.assert_allclose(c.rhp_zeros.real, [root], rtol=1e-12)
    w = np.sqrt(plant.total_mass_kg * plant.g_mps2 / (plant.m_c_kg * plant.l_m))
    np.testing.assert_allclose(np.sort(c.poles.real), [-w, 0.0, w], atol=1e-12 * w)
    assert c.cancelled_at_origin == 0
    design = design_axis(plant, axis, MODEL1_Q, MODEL1_R)  # the LQR module's own zeros agree
    np.testing.assert_allclose(np.sort(c.zeros.real), np.sort(design.zeros.real), rtol=1e-9)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_v_from_tau_is_minus_s_over_mc_l_s2_minus_w2(plant: Plant, axis: str) -> None:
    """Hand derivation (pitch): s v = -a phi + b1 tau, (s^2 - w^2) phi = b3 tau with
    a = m_p g/m_c, b1 = -1/(m_c l), b3 = m/(m_p m_c l^2), so v/tau = (b1 (s^2 - w^2) - a b3) /
    (s (s^2 - w^2)) = -s^2 / (m_c l s (s^2 - w^2)) = -s / (m_c l (s^2 - w^2)): one zero at the
    origin after cancelling the momentum mode tau cannot move (roll: the sign flips)."""
    c = _channel(plant, axis, "v_mps from tau_nm")
    A, B = linear_model(plant, axis)
    tf = siso_transfer(A, B[:, 1], np.eye(3)[0])
    sign = 1.0 if axis == "pitch" else -1.0
    w2 = plant.total_mass_kg * plant.g_mps2 / (plant.m_c_kg * plant.l_m)
    np.testing.assert_allclose(tf.num[0][0], sign * np.array([-1 / (plant.m_c_kg * plant.l_m), 0]),
                               rtol=1e-12)
    np.testing.assert_allclose(tf.den[0][0], [1.0, 0.0, -w2], rtol=1e-12, atol=1e-12 * w2)
    assert c.zeros.tolist() == [0j]
    assert c.cancelled_at_origin == 1


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_phi_channels_have_no_zeros(plant: Plant, axis: str) -> None:
    """phi/f = b3_f / (s^2 - w^2), phi/tau = b3_tau / (s^2 - w^2): no zeros, relative degree 2."""
    w2 = plant.total_mass_kg * plant.g_mps2 / (plant.m_c_kg * plant.l_m)
    for name in ("phi_rad from f_n", "phi_rad from tau_nm"):
        c = _channel(plant, axis, name)
        assert c.zeros.size == 0
        np.testing.assert_allclose(np.sort(c.poles.real), [-np.sqrt(w2), np.sqrt(w2)], rtol=1e-12)
        assert c.cancelled_at_origin == 1


def test_cancelled_transfer_function_equals_the_state_space_response(plant: Plant) -> None:
    """Snapping and cancelling change nothing measurable: c (sI - A)^-1 b at test points."""
    A, B = linear_model(plant, "pitch")
    for j in range(2):
        for i in range(3):
            tf = siso_transfer(A, B[:, j], np.eye(3)[i])
            for s in (0.3j, 2.0 + 1.0j, 7.0j, -1.5 + 40j):
                ref = np.eye(3)[i] @ np.linalg.solve(s * np.eye(3) - A, B[:, j])
                assert complex(tf(s)) == pytest.approx(ref, rel=1e-10, abs=1e-14)


def test_snapping_threshold_keeps_a_slow_pole_and_removes_rounding() -> None:
    """Poles 1e-6 x the fast one stay; 1e-14 x (below ORIGIN_RTOL = 1e-10) become exactly 0."""
    b, c = np.array([1.0, 1.0]), np.array([1.0, 1.0])
    slow = siso_transfer(np.diag([-1e-5, -10.0]), b, c)
    assert np.sort(slow.poles().real) == pytest.approx([-10.0, -1e-5], rel=1e-9)
    noisy = siso_transfer(np.diag([1e-13, -10.0]), b, c)
    assert 0.0 in noisy.poles().real.tolist()
