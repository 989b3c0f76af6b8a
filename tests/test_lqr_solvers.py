"""The fast Riccati (Schur) and zero computations agree with python-control's."""

from __future__ import annotations

import control as ct
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from kdmr_core.lqr import _care_schur, _siso_zeros, design_lqr
from kdmr_core.plant import linear_model
from kdmr_core.scenario import ScenarioIn, resolve


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_schur_riccati_matches_python_control(seed: int) -> None:
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 2))
    X = rng.normal(size=(3, 3))
    Q = X @ X.T + 1e-3 * np.eye(3)
    R = np.diag(10.0 ** rng.uniform(-5, 2, 2))
    S = _care_schur(A, B, Q, R)
    K_ref, S_ref, _ = ct.lqr(A, B, Q, R)
    if S is not None:  # None means "fall back", which design_lqr does
        np.testing.assert_allclose(S, S_ref, rtol=1e-7, atol=1e-9 * np.abs(S_ref).max())
    design = design_lqr(A, B, Q, R)
    np.testing.assert_allclose(design.K, K_ref, rtol=1e-6, atol=1e-8 * np.abs(K_ref).max())


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_siso_zeros_match_python_control(seed: int) -> None:
    rng = np.random.default_rng(seed)
    A, b, c = rng.normal(size=(3, 3)), rng.normal(size=3), rng.normal(size=3)
    ref = np.sort_complex(ct.ss(A, b[:, None], c[None, :], np.zeros((1, 1))).zeros())
    # python-control sometimes reports an infinite zero as a huge finite one (1e16): drop it
    ref = ref[np.abs(ref) < 1e8]
    ours = _siso_zeros(A, b, c)
    assert len(ours) == len(ref)
    # match each zero to its nearest reference (the sort order of conjugates can differ)
    for z in ours:
        assert np.min(np.abs(ref - z)) < 1e-7 * max(1.0, abs(z))


def test_a_hamiltonian_lapack_cannot_reorder_falls_back_to_python_control() -> None:
    """A 10 g cart under a 1 kg pendulum (a case the scenario fuzzing found): the Schur
    reordering of its Hamiltonian fails in LAPACK ("eigenvalues could not be separated").
    The design falls back to python-control's solver and is its gain, never that error."""
    plant = resolve(ScenarioIn.model_validate({"plant": {
        "m_c_kg": 0.010016559305293488, "m_p_kg": 1.0, "l_m": 0.36787944117144233,
        "g_mps2": 1.0}})).plant
    A, B = linear_model(plant, "pitch")
    Q, R = np.diag([1.0, 0.0, 0.0]), np.diag([2.718281828459045, 1.2501528663867426e-09])
    assert _care_schur(A, B, Q, R) is None
    K_ref, _, _ = ct.lqr(A, B, Q, R)
    np.testing.assert_allclose(design_lqr(A, B, Q, R).K, K_ref, rtol=1e-9)
