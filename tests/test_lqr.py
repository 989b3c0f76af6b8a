"""LQR design against scipy's Riccati solver, analytic cases and the validation rules."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import solve_continuous_are

from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis, design_lqr
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R

WEIGHTS = {"model1": (MODEL1_Q, MODEL1_R), "model2": (MODEL2_Q, MODEL2_R)}


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("model", ["model1", "model2"])
def test_gain_matches_scipy_care_and_riccati_residual_vanishes(plant: Plant, axis: str,
                                                               model: str) -> None:
    Q, R = (np.array(m, dtype=float) for m in WEIGHTS[model])
    A, B = linear_model(plant, axis)
    design = design_axis(plant, axis, Q, R)
    S_ref = solve_continuous_are(A, B, Q, R)
    K_ref = np.linalg.solve(R, B.T @ S_ref)
    np.testing.assert_allclose(design.S, S_ref, rtol=1e-7, atol=1e-9 * np.abs(S_ref).max())
    np.testing.assert_allclose(design.K, K_ref, rtol=1e-6, atol=1e-9 * np.abs(K_ref).max())
    S = design.S
    residual = A.T @ S + S @ A - S @ B @ np.linalg.solve(R, B.T @ S) + Q
    assert np.abs(residual).max() < 1e-8 * max(1.0, np.abs(S @ A).max())
    np.testing.assert_allclose(np.sort_complex(design.closed_loop_poles),
                               np.sort_complex(np.linalg.eigvals(A - B @ design.K)), rtol=1e-8)
    assert design.is_stable
    assert np.all(np.linalg.eigvalsh((S + S.T) / 2) > 0)  # S positive definite


@settings(max_examples=60, deadline=None)
@given(a=st.floats(-5, 5), b=st.floats(0.1, 10), q=st.floats(0.01, 100), r=st.floats(0.01, 100))
def test_scalar_lqr_matches_closed_form(a: float, b: float, q: float, r: float) -> None:
    """x' = a x + b u: S = (a r + sqrt(a^2 r^2 + q r b^2)) / b^2, K = b S / r."""
    design = design_lqr(np.array([[a]]), np.array([[b]]), [[q]], [[r]])
    S = (a * r + np.sqrt(a**2 * r**2 + q * r * b**2)) / b**2
    assert design.S[0, 0] == pytest.approx(S, rel=1e-7)
    assert design.K[0, 0] == pytest.approx(b * S / r, rel=1e-7)
    assert design.closed_loop_poles[0].real == pytest.approx(-np.sqrt(a**2 + q * b**2 / r),
                                                             rel=1e-7)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_zeros_of_v_from_f_are_plus_minus_sqrt_g_over_l(plant: Plant, axis: str) -> None:
    """v(s)/f(s) = (s^2 - g/l) / (m_c s (s^2 - (m_c+m_p) g / (m_c l))): zeros at +-sqrt(g/l)."""
    design = design_axis(plant, axis, MODEL1_Q, MODEL1_R)
    expected = np.sqrt(plant.g_mps2 / plant.l_m)
    np.testing.assert_allclose(np.sort(design.zeros.real), [-expected, expected], rtol=1e-9)
    np.testing.assert_allclose(design.zeros.imag, 0, atol=1e-9)


def test_roll_gain_is_pitch_gain_through_the_sign_convention(plant: Plant) -> None:
    """Diagonal weights are invariant to the roll sign flips, so K_roll = P K_pitch T."""
    T, P = np.diag([1.0, -1.0, -1.0]), np.diag([1.0, -1.0])
    for Q, R in WEIGHTS.values():
        k_pitch = design_axis(plant, "pitch", Q, R).K
        k_roll = design_axis(plant, "roll", Q, R).K
        np.testing.assert_allclose(k_roll, P @ k_pitch @ T, rtol=1e-7, atol=1e-12)


def test_model1_force_gain_on_velocity_is_near_minus_sqrt_q_over_r(plant: Plant) -> None:
    """Model 1 barely uses the torque, so the velocity loop is a scalar LQR of the force.

    Its high-frequency return difference gives |K_f,v| ~= sqrt(q/r) = 182.6 N s/m, and the
    sign is negative: the cart first pushes *against* the command (the reverse action).
    """
    K = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R).K
    assert K[0, 0] == pytest.approx(-1 / np.sqrt(3e-5), rel=1e-3)
    assert abs(K[1, 0]) < 1e-2  # torque hardly used


BAD_WEIGHTS = [
    ([[1, 2, 0], [0, 0, 0], [0, 0, 0]], MODEL1_R, "pitch.Q", "symmetric"),
    ([[1, 0, 0], [0, -1, 0], [0, 0, 0]], MODEL1_R, "pitch.Q", "positive semidefinite"),
    ([[1, 0], [0, 1]], MODEL1_R, "pitch.Q", "3x3"),
    ([[float("nan"), 0, 0], [0, 0, 0], [0, 0, 0]], MODEL1_R, "pitch.Q", "finite"),
    (MODEL1_Q, [[1, 0], [0, 0]], "pitch.R", "positive definite"),
    (MODEL1_Q, [[1, 2], [2, 1]], "pitch.R", "positive definite"),
    (MODEL1_Q, [[1, 0], [0.5, 1]], "pitch.R", "symmetric"),
    (MODEL1_Q, [[1, 0, 0]], "pitch.R", "2x2"),
    (MODEL1_Q, [[float("inf"), 0], [0, 1]], "pitch.R", "finite"),
    (MODEL1_Q, [["a", 0], [0, 1]], "pitch.R", "matrix of numbers"),
    ([[0, 0, 0], [0, 0, 0], [0, 0, 0]], MODEL1_R, "pitch.Q", "not detectable"),
    ([[0, 0, 0], [0, 0, 0], [0, 0, 1]], MODEL1_R, "pitch.Q", "not detectable"),
]


@pytest.mark.parametrize("Q,R,field,rule", BAD_WEIGHTS)
def test_bad_weights_name_the_field_and_rule(plant: Plant, Q: object, R: object,
                                             field: str, rule: str) -> None:
    with pytest.raises(ParameterError, match=rule) as info:
        design_axis(plant, "pitch", Q, R)
    assert info.value.field == field


def test_unstabilizable_pair_is_rejected() -> None:
    """An unstable mode the input cannot reach: the error says (A, B) is not stabilizable."""
    A = np.array([[1.0, 0.0], [0.0, -1.0]])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(ParameterError, match="not stabilizable"):
        design_lqr(A, B, np.eye(2), [[1.0]])
