"""LQR state feedback u = K (x_d - x) from the Riccati equation, eq. (18)-(21).

The weights are checked before anything is solved, so a bad Q or R is reported as the field
and the rule it broke, not as a failure deep inside the Riccati solver.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, lru_cache, partial

import control as ct
import numpy as np
from scipy.linalg import schur, solve_continuous_lyapunov
from scipy.linalg.lapack import dgebal

from kdmr_core.arrays import frozen
from kdmr_core.errors import NumericalError, ParameterError
from kdmr_core.plant import Axis, Plant, linear_model

#: Relative tolerance of the symmetry and definiteness checks.
_SYM_RTOL = 1e-9
#: R counts as positive definite when its smallest eigenvalue exceeds this times its largest.
_R_COND_MIN = 1e-12


@dataclass(frozen=True)
class LqrDesign:
    """Result of an LQR design (or the report of a given gain).

    Attributes:
        K: feedback gain, ``u = K (x_d - x)`` (m x n).
        closed_loop_poles: eigenvalues of A - B K.
        report: computes (S, zeros) when first asked for (see :attr:`S`, :attr:`zeros`):
            a run needs only K and the poles, and a study member with a given gain never
            reads the rest (its Lyapunov solve and zeros were ~8 % of the member).
    """

    K: np.ndarray
    closed_loop_poles: np.ndarray
    report: Callable[[], tuple[np.ndarray, np.ndarray]] = field(repr=False, compare=False)

    @cached_property
    def _reported(self) -> tuple[np.ndarray, np.ndarray]:
        S, zeros = self.report()
        return frozen(S), frozen(zeros)

    @property
    def S(self) -> np.ndarray:
        """The gain's LQ cost matrix (n x n).

        The stabilizing solution of the Riccati equation (20) for an LQR gain, of the
        Lyapunov equation for a given one.
        """
        return self._reported[0]

    @property
    def zeros(self) -> np.ndarray:
        """Zeros of v(s)/f(s), the cart velocity from the cart force.

        For the cart + pendulum these are +-sqrt(g/l), and the right-half-plane one is why
        a design that leaves the torque unused must reverse first.
        """
        return self._reported[1]

    @property
    def is_stable(self) -> bool:
        """True when every closed-loop pole lies in the open left half plane."""
        return bool(np.all(self.closed_loop_poles.real < 0))


def _known(S: np.ndarray, zeros: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return S, zeros


def _given_gain_report(A: np.ndarray, B: np.ndarray, K: np.ndarray, Q: np.ndarray,
                       R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(S, zeros) of a given gain K: the Lyapunov cost matrix and the zeros of v/f."""
    S = solve_continuous_lyapunov((A - B @ K).T, -(Q + K.T @ R @ K))
    return (S + S.T) / 2, _siso_zeros(A, B[:, 0], np.eye(1, A.shape[0])[0])


def _as_matrix(value: object, field: str, shape: tuple[int, int]) -> np.ndarray:
    try:
        m = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ParameterError(field, f"must be a {shape[0]}x{shape[1]} matrix of numbers") from exc
    if m.shape != shape:
        raise ParameterError(field, f"must be {shape[0]}x{shape[1]}, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ParameterError(field, "must contain only finite numbers (no NaN or infinity)")
    return m


def _check_symmetric(m: np.ndarray, field: str) -> None:
    scale = max(1.0, float(np.max(np.abs(m))))
    if np.max(np.abs(m - m.T)) > _SYM_RTOL * scale:
        raise ParameterError(field, "must be symmetric")


def validate_weights(Q: object, R: object, n: int, m: int,
                     field_q: str = "Q", field_r: str = "R") -> tuple[np.ndarray, np.ndarray]:
    """Check Q (n x n, symmetric PSD) and R (m x m, symmetric PD); return them as arrays.

    Raises:
        ParameterError: naming ``field_q`` or ``field_r`` and the rule broken.
    """
    Qm = _as_matrix(Q, field_q, (n, n))
    Rm = _as_matrix(R, field_r, (m, m))
    _check_symmetric(Qm, field_q)
    _check_symmetric(Rm, field_r)
    q_eig = np.linalg.eigvalsh((Qm + Qm.T) / 2)
    if q_eig.min() < -_SYM_RTOL * max(1.0, float(np.abs(q_eig).max())):
        raise ParameterError(
            field_q, f"must be positive semidefinite (eigenvalue {q_eig.min():.3g})")
    r_eig = np.linalg.eigvalsh((Rm + Rm.T) / 2)
    if r_eig.max() <= 0 or r_eig.min() <= _R_COND_MIN * r_eig.max():
        raise ParameterError(
            field_r,
            f"must be positive definite (eigenvalues {r_eig.min():.3g} .. {r_eig.max():.3g}; "
            f"the smallest must exceed {_R_COND_MIN:g} x the largest)",
        )
    return Qm, Rm


def _uncontrollable_unstable(A: np.ndarray, B: np.ndarray) -> list[complex]:
    """Eigenvalues with Re >= 0 that fail the PBH rank test rank [A - lam I, B] = n.

    The test is made scale-free first: A is balanced by a diagonal similarity (a change of
    state units) and each column of B is scaled to the norm of A - lam I. Neither changes the
    rank, and without them a plant whose entries span many orders of magnitude (a heavy
    pendulum on a light cart, a tiny weight in Q) would look uncontrollable (undetectable)
    when it is not.
    """
    n = A.shape[0]
    bad: list[complex] = []
    # scipy's matrix_balance(A, permute=False) through LAPACK directly (30x less overhead)
    A, _, _, scale, _ = dgebal(np.asarray(A, dtype=float), scale=1, permute=0)
    B = B / scale[:, None]
    norms = np.linalg.norm(B, axis=0)
    B = B[:, norms > 0] / norms[norms > 0]
    lams = [lam for lam in np.linalg.eigvals(A) if lam.real >= -1e-9]
    if not lams:
        return bad
    # every mode at once: one batched SVD for the norms, one for the rank tests
    shifted = A[None, :, :] - np.asarray(lams)[:, None, None] * np.eye(n)[None, :, :]
    scales = np.maximum(np.linalg.svd(shifted, compute_uv=False)[:, 0], 1.0)
    stacked = np.concatenate([shifted, B[None, :, :] * scales[:, None, None]], axis=2)
    sv = np.linalg.svd(stacked, compute_uv=False)
    for lam, s in zip(lams, sv, strict=True):
        if s[-1] <= 1e-9 * max(1.0, s[0]):
            bad.append(complex(lam))
    return bad


def _care_schur(A: np.ndarray, B: np.ndarray, Q: np.ndarray,
                R: np.ndarray) -> np.ndarray | None:
    """Stabilizing solution of eq. (20) by the ordered real Schur form of the Hamiltonian.

    ``H = [[A, -B R^-1 B^T], [-Q, -A^T]]``; its stable invariant subspace [U1; U2] gives
    S = U2 U1^-1 (Laub's method), polished by one Newton-Kleinman step (a Lyapunov solve) when
    its residual is not already at rounding level.
    Returns None when the stable subspace cannot be ordered or found, or the residual is
    not right; the caller then uses python-control's solver. For the 3-state models this
    is much faster (README).
    """
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    try:
        T, U, sdim = schur(H, output="real", sort="lhp", check_finite=False)
    except np.linalg.LinAlgError:  # LAPACK could not reorder (eigenvalues too close)
        return None
    if sdim != n:
        return None
    U1, U2 = U[:n, :n], U[n:, :n]
    try:
        S = np.linalg.solve(U1.T, U2.T).T
    except np.linalg.LinAlgError:
        return None
    S = (S + S.T) / 2

    def small_residual(S: np.ndarray) -> bool:
        residual = A.T @ S + S @ A - S @ G @ S + Q
        scale = max(1.0, float(np.abs(S @ A).max()), float(np.abs(Q).max()))
        return bool(np.all(np.isfinite(S)) and np.abs(residual).max() <= 1e-12 * scale)

    if small_residual(S):
        return S
    K = np.linalg.solve(R, B.T @ S)
    S = solve_continuous_lyapunov((A - B @ K).T, -(Q + K.T @ R @ K))  # Newton-Kleinman
    S = (S + S.T) / 2
    return S if small_residual(S) else None


def _char_poly(A: np.ndarray) -> np.ndarray:
    """Coefficients of det(sI - A), highest power first (Faddeev-LeVerrier)."""
    n = A.shape[0]
    coeffs = np.zeros(n + 1)
    coeffs[0] = 1.0
    Mk = np.zeros_like(A)
    eye = np.eye(n)
    for k in range(1, n + 1):
        Mk = A @ Mk + coeffs[k - 1] * eye
        coeffs[k] = -np.trace(A @ Mk) / k
    return coeffs


def _siso_zeros(A: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Finite zeros of c (sI - A)^-1 b, the roots of its numerator polynomial.

    ``det(sI - A + b c) = det(sI - A) (1 + c (sI - A)^-1 b)``, so the numerator
    ``c adj(sI - A) b`` is the difference of the two characteristic polynomials.
    """
    num = _char_poly(A - np.outer(b, c)) - _char_poly(A)
    scale = np.abs(num).max()
    nonzero = np.flatnonzero(np.abs(num) > 1e-12 * scale)
    if scale == 0 or len(nonzero) == 0:
        return np.zeros(0, dtype=complex)
    num = num[nonzero[0]:]
    if len(num) == 3:  # the usual case here: a quadratic, in closed form
        a, b2, c2 = num
        root = np.sqrt(complex(b2 * b2 - 4 * a * c2))
        return np.sort_complex(np.array([(-b2 - root) / (2 * a), (-b2 + root) / (2 * a)]))
    return np.sort_complex(np.roots(num).astype(complex))


#: Designs kept by value (A, B, Q, R and the field names): a slider move or a study member
#: that changes one axis, the arm or the payload of the point-mass model designs the
#: unchanged axis once. Each design is a few kB of read-only arrays.
DESIGN_CACHE_SIZE = 512

_Key = tuple[tuple[tuple[int, ...], bytes], ...]


def _value_key(*arrays: object) -> _Key | None:
    """(shape, bytes) of each argument as a float array; None if one is not numeric."""
    out = []
    for value in arrays:
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return None
        out.append((a.shape, a.tobytes()))
    return tuple(out)


@lru_cache(maxsize=DESIGN_CACHE_SIZE)
def _design_of(key: _Key, field_q: str, field_r: str) -> LqrDesign:
    A, B, Q, R = (np.frombuffer(data).reshape(shape) for shape, data in key)
    return _design(A, B, Q, R, field_q, field_r)


def design_lqr(A: np.ndarray, B: np.ndarray, Q: object, R: object,
               field_q: str = "Q", field_r: str = "R") -> LqrDesign:
    """Solve eq. (20) and return K of eq. (21) with S and the closed-loop poles.

    ``zeros`` holds the zeros of the first output (x[0]) from the first input. Designs are
    kept by value (:data:`DESIGN_CACHE_SIZE`): the same A, B, Q, R give the same read-only
    design object; a refused design is refused again, by the same check.

    Raises:
        ParameterError: bad weights, an unstabilizable (A, B) or an undetectable (Q, A).
        NumericalError: valid weights for which the solver returns no finite, stabilizing
            gain (weights too many orders of magnitude apart); named ``field_r``.
    """
    key = _value_key(A, B, Q, R)
    if key is None:  # not numbers: refused by the checks, by name
        return _design(np.asarray(A, dtype=float), np.asarray(B, dtype=float), Q, R,
                       field_q, field_r)
    return _design_of(key, field_q, field_r)


@lru_cache(maxsize=DESIGN_CACHE_SIZE)
def _weights_of(key: _Key, n: int, m: int, field_q: str,
                field_r: str) -> tuple[np.ndarray, np.ndarray]:
    Q, R = (np.frombuffer(data).reshape(shape) for shape, data in key)
    Qm, Rm = validate_weights(Q, R, n, m, field_q, field_r)
    return frozen(Qm), frozen(Rm)


def _weights(Q: object, R: object, n: int, m: int, field_q: str,
             field_r: str) -> tuple[np.ndarray, np.ndarray]:
    """:func:`validate_weights`, kept by value.

    A study's members share Q and R while the plant changes; a refusal is checked again,
    not kept.
    """
    key = _value_key(Q, R)
    if key is None or any(len(shape) != 2 for shape, _ in key):  # refused by name there
        return validate_weights(Q, R, n, m, field_q, field_r)
    return _weights_of(key, n, m, field_q, field_r)


def _design(A: np.ndarray, B: np.ndarray, Q: object, R: object, field_q: str,
            field_r: str) -> LqrDesign:
    n, m = B.shape
    Qm, Rm = _weights(Q, R, n, m, field_q, field_r)
    if bad := _uncontrollable_unstable(A, B):
        raise ParameterError("plant", f"(A, B) is not stabilizable: modes {bad} cannot be moved")
    if bad := _uncontrollable_unstable(A.T, Qm):
        raise ParameterError(
            field_q,
            f"(Q, A) is not detectable: modes {bad} are unstable and unweighted, so no "
            "finite-cost design stabilizes them; weight a state that sees them",
        )
    advice = (f"{field_q} and {field_r} span too many orders of magnitude for this plant; "
              "bring their entries closer together")
    S_fast = _care_schur(A, B, Qm, Rm)
    if S_fast is not None:
        S = S_fast
        K = np.linalg.solve(Rm, B.T @ S)
        poles = np.linalg.eigvals(A - B @ K)
    else:
        try:
            K, S, poles = ct.lqr(A, B, Qm, Rm)
        except Exception as exc:  # the solver's own errors carry no field: give them one
            raise NumericalError(field_r,
                                 f"the Riccati solver failed ({exc}): {advice}") from exc
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(S))
            and np.all(np.isfinite(poles))):
        raise NumericalError(field_r, f"the Riccati solution is not finite: {advice}")
    if not np.all(np.real(poles) < 0):
        raise NumericalError(
            field_r, f"the Riccati solver lost accuracy: its gain leaves closed-loop poles "
                     f"{np.sort_complex(poles[np.real(poles) >= 0]).tolist()} in the right "
                     f"half plane; {advice}")
    zeros = _siso_zeros(A, B[:, 0], np.eye(1, n)[0])
    return LqrDesign(frozen(K), frozen(poles), partial(_known, S, zeros))


def given_gain_design(plant: Plant, axis: Axis, K: object, Q: object, R: object,
                      field: str | None = None) -> LqrDesign:
    """The report of a gain given instead of designed (``<axis>.K``) on ``plant``.

    K is the gain the controller runs; ``closed_loop_poles`` are those of A - B K on this
    plant, ``S`` is the gain's LQ cost matrix for Q and R, the solution of the Lyapunov
    equation (A - B K)^T S + S (A - B K) + Q + K^T R K = 0 (x0^T S x0 is the cost (19) from
    x0). For the LQR gain of the same Q, R on the same plant, S is the Riccati solution.

    Raises:
        ParameterError: naming ``field`` (default ``<axis>.K``): not a 2x3 matrix of finite
            numbers, or a closed loop with a pole in the closed right half plane (the robot
            falls); the weights by their fields.
    """
    A, B = linear_model(plant, axis)
    field = f"{axis}.K" if field is None else field
    n, m = B.shape
    Km = _as_matrix(K, field, (m, n))
    Qm, Rm = _weights(Q, R, n, m, f"{axis}.Q", f"{axis}.R")
    Acl = A - B @ Km
    poles = np.linalg.eigvals(Acl)
    if not np.all(poles.real < 0):
        worst = poles[np.argmax(poles.real)]
        raise ParameterError(field, "the closed loop A - B K is unstable on this plant (pole "
                                    f"{complex(worst):.4g}): the robot falls")
    return LqrDesign(frozen(Km), frozen(poles), partial(_given_gain_report, A, B, Km, Qm, Rm))


def design_axis(plant: Plant, axis: Axis, Q: object, R: object,
                prefix: str | None = None) -> LqrDesign:
    """LQR design for the pitch or roll model of ``plant`` (fields named under ``prefix``)."""
    A, B = linear_model(plant, axis)
    p = axis if prefix is None else prefix
    dot = "." if p else ""
    return design_lqr(A, B, Q, R, field_q=f"{p}{dot}Q", field_r=f"{p}{dot}R")
