"""The lqrd gain against quadrature, python-control's c2d and dlqr, a simulated cost and dt -> 0."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
from scipy.integrate import quad_vec, solve_ivp
from scipy.linalg import expm

from kdmr_core.discrete import design_discrete, design_discrete_axis, sampled_cost
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R

WEIGHTS = {"fixed-zmp": (MODEL1_Q, MODEL1_R), "relaxed-zmp": (MODEL2_Q, MODEL2_R)}
CASES = [(axis, preset) for axis in ("pitch", "roll") for preset in WEIGHTS]


def _problem(plant: Plant, axis: str, preset: str):  # type: ignore[no-untyped-def]
    Q, R = (np.array(m, dtype=float) for m in WEIGHTS[preset])
    A, B = linear_model(plant, axis)
    return A, B, Q, R


def _quadrature_weights(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                        dt: float) -> np.ndarray:
    """W = int_0^dt e^{F't} diag(Q, R) e^{Ft} dt by adaptive quadrature (no Van Loan)."""
    n, m = B.shape
    F = np.zeros((n + m, n + m))
    F[:n, :n], F[:n, n:] = A, B
    W = np.zeros((n + m, n + m))
    W[:n, :n], W[n:, n:] = Q, R
    val, _ = quad_vec(lambda t: expm(F.T * t) @ W @ expm(F * t), 0.0, dt, epsrel=1e-13,
                      epsabs=0.0)
    return np.asarray(val)


@pytest.mark.parametrize(("axis", "preset"), CASES)
def test_van_loan_weights_and_model_equal_quadrature_and_c2d(plant: Plant, axis: str,
                                                            preset: str) -> None:
    A, B, Q, R = _problem(plant, axis, preset)
    dt = 1e-3
    Phi, Gamma, Qd, Rd, N = sampled_cost(A, B, Q, R, dt)
    W = _quadrature_weights(A, B, Q, R, dt)
    scale = np.abs(W).max()
    np.testing.assert_allclose(Qd, W[:3, :3], rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(Rd, W[3:, 3:], rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(N, W[:3, 3:], rtol=1e-9, atol=1e-12 * scale)
    zoh = ct.c2d(ct.ss(A, B, np.eye(3), 0), dt, method="zoh")
    np.testing.assert_allclose(Phi, zoh.A, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Gamma, zoh.B, rtol=1e-10, atol=1e-18)


@pytest.mark.parametrize(("axis", "preset"), CASES)
def test_gain_equals_python_controls_dlqr_on_the_same_discretized_problem(
        plant: Plant, axis: str, preset: str) -> None:
    """dlqr(c2d(A, B), Q_d, R_d, N) with the weights from quadrature, at 1 kHz."""
    A, B, Q, R = _problem(plant, axis, preset)
    dt = 1e-3
    W = _quadrature_weights(A, B, Q, R, dt)
    zoh = ct.c2d(ct.ss(A, B, np.eye(3), 0), dt, method="zoh")
    K_ref, S_ref, E_ref = ct.dlqr(zoh.A, zoh.B, W[:3, :3], W[3:, 3:], W[:3, 3:])
    d = design_discrete_axis(plant, axis, Q, R, dt)
    np.testing.assert_allclose(d.K, K_ref, rtol=1e-7, atol=1e-9 * np.abs(K_ref).max())
    np.testing.assert_allclose(d.S, S_ref, rtol=1e-7, atol=1e-9 * np.abs(S_ref).max())
    np.testing.assert_allclose(np.sort_complex(d.poles_z), np.sort_complex(E_ref), rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(d.poles_z),
                               np.sort_complex(np.linalg.eigvals(d.Phi - d.Gamma @ d.K)),
                               rtol=1e-12)
    assert d.dt_s == dt and d.K.shape == (2, 3) and not d.K.flags.writeable and d.is_stable


def _matched(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a_i - b_pi(i)| under the closest matching (3 poles: try every order)."""
    from itertools import permutations
    return min((np.abs(a - b[list(p)]) for p in permutations(range(len(b)))),
               key=lambda e: float(e.max()))


@pytest.mark.parametrize(("axis", "preset"), CASES)
def test_discrete_poles_are_exp_lambda_dt_to_third_order(plant: Plant, axis: str,
                                                         preset: str) -> None:
    """Phi - Gamma K_d = e^{(A - BK) dt} + O(dt^3) (module docstring), so |z - e^{lambda dt}|
    falls 8x per halving of dt; at 1 kHz the equivalent poles log(z)/dt are within 1e-4 of
    lambda (relative)."""
    A, B, Q, R = _problem(plant, axis, preset)
    lam = design_axis(plant, axis, Q, R).closed_loop_poles
    errors = []
    for dt in (2e-3, 1e-3, 5e-4):
        d = design_discrete(A, B, Q, R, dt)
        errors.append(_matched(d.poles_z, np.exp(lam * dt)).max())
        if dt == 1e-3:
            eq = d.poles_equivalent_s
            assert _matched(eq, lam).max() <= 1e-4 * np.abs(lam).max()
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 6.5) & (ratios < 9.5)), ratios


@pytest.mark.parametrize(("axis", "preset"), CASES)
def test_gain_converges_to_the_continuous_one_at_first_order(plant: Plant, axis: str,
                                                             preset: str) -> None:
    """||K_d - K|| halves with dt (order 1), and K_d - K (I + (A - BK) dt/2) quarters (order 2):
    the held input acts on the state half a period ahead on average."""
    A, B, Q, R = _problem(plant, axis, preset)
    K = design_axis(plant, axis, Q, R).K
    Acl = A - B @ K
    first, second = [], []
    for dt in (2e-3, 1e-3, 5e-4, 2.5e-4):
        Kd = design_discrete(A, B, Q, R, dt).K
        first.append(np.linalg.norm(Kd - K))
        second.append(np.linalg.norm(Kd - K @ (np.eye(3) + Acl * dt / 2)))
    r1 = np.array(first[:-1]) / np.array(first[1:])
    r2 = np.array(second[:-1]) / np.array(second[1:])
    assert np.all(np.abs(np.log2(r1) - 1) < 0.05), r1
    assert np.all(np.abs(np.log2(r2) - 2) < 0.1), r2
    assert first[-1] < 1e-3 * np.linalg.norm(K)


@pytest.mark.parametrize(("axis", "preset"), CASES)
def test_discrete_cost_to_go_bounds_the_continuous_one(plant: Plant, axis: str,
                                                       preset: str) -> None:
    """x'S_d x is the continuous cost of the sampled-data loop, never below the continuous
    optimum x'S x, and S_d -> S as dt -> 0."""
    A, B, Q, R = _problem(plant, axis, preset)
    S = design_axis(plant, axis, Q, R).S
    gaps = []
    for dt in (4e-3, 1e-3):
        Sd = design_discrete(A, B, Q, R, dt).S
        assert np.linalg.eigvalsh(Sd - S).min() >= -1e-9 * np.abs(S).max()
        gaps.append(np.abs(Sd - S).max())
    assert gaps[1] < gaps[0] / 3


def _simulated_cost(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                    Kd: np.ndarray, dt: float, x0: np.ndarray, t_end: float) -> float:
    """int x'Qx + u'Ru dt of the continuous plant under u = -K_d x_k held for dt, by an adaptive
    ODE solver period by period (no matrix exponential, no Van Loan)."""
    x, cost = x0.copy(), 0.0
    for _ in range(int(round(t_end / dt))):
        u = -Kd @ x

        def rhs(_t: float, z: np.ndarray, u: np.ndarray = u) -> np.ndarray:
            xs = z[:3]
            return np.concatenate([A @ xs + B @ u, [xs @ Q @ xs + u @ R @ u]])

        sol = solve_ivp(rhs, (0.0, dt), np.concatenate([x, [0.0]]), method="DOP853",
                        rtol=1e-11, atol=1e-13)
        x, cost = sol.y[:3, -1], cost + sol.y[3, -1]
    return cost


def test_lqrd_minimizes_the_continuous_cost_of_the_sampled_loop(plant: Plant) -> None:
    """At 10 Hz (where the choice shows) on Model 2, pitch: the simulated continuous cost from
    x0 equals x0' S_d x0 (the meaning of lqrd), and it is lower than the cost of the naive
    c2d + dlqr(Q, R) gain, which weighs only the samples (by 4e-5 here; at 1 kHz the two gains
    differ by 3e-6 relative, docs/model.md section 12)."""
    A, B, Q, R = _problem(plant, "pitch", "relaxed-zmp")
    dt, x0, t_end = 0.1, np.array([0.5, 0.05, -0.2]), 15.0  # slowest pole -2.56: tail ~1e-33
    d = design_discrete(A, B, Q, R, dt)
    cost = _simulated_cost(A, B, Q, R, d.K, dt, x0, t_end)
    assert cost == pytest.approx(x0 @ d.S @ x0, rel=1e-8)
    zoh = ct.c2d(ct.ss(A, B, np.eye(3), 0), dt, method="zoh")
    K_naive, _, _ = ct.dlqr(zoh.A, zoh.B, Q, R)
    naive = _simulated_cost(A, B, Q, R, np.asarray(K_naive), dt, x0, t_end)
    assert naive > cost * (1 + 2e-5)


def test_bad_period_and_weights_are_named(plant: Plant) -> None:
    for dt in (0.0, -1e-3, float("nan"), float("inf"), True, "1e-3"):
        with pytest.raises(ParameterError) as err:
            design_discrete_axis(plant, "pitch", MODEL1_Q, MODEL1_R, dt)  # type: ignore[arg-type]
        assert err.value.field == "dt_s"
    with pytest.raises(ParameterError) as err:  # the continuous design's own check
        design_discrete_axis(plant, "roll", np.diag([0.0, 1.0, 1.0]), MODEL1_R, 1e-3)
    assert err.value.field == "roll.Q" and "detectable" in err.value.rule
