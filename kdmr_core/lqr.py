"""LQR state feedback u = K (x_d - x) from the Riccati equation, eq. (18)-(21).

The weights are checked before anything is solved, so a bad Q or R is reported as the field
and the rule it broke, not as a failure deep inside the Riccati solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.linalg import matrix_balance

from kdmr_core.errors import NumericalError, ParameterError
from kdmr_core.plant import Axis, PlantParams, linear_model

#: Relative tolerance of the symmetry and definiteness checks.
_SYM_RTOL = 1e-9
#: R counts as positive definite when its smallest eigenvalue exceeds this times its largest.
_R_COND_MIN = 1e-12


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float if not np.iscomplexobj(a) else complex)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class LqrDesign:
    """Result of an LQR design.

    Attributes:
        K: feedback gain, ``u = K (x_d - x)`` (m x n).
        S: stabilizing solution of the Riccati equation (20) (n x n).
        closed_loop_poles: eigenvalues of A - B K.
        zeros: zeros of v(s)/f(s), the cart velocity from the cart force; for the cart +
            pendulum these are +-sqrt(g/l), and the right-half-plane one is why a design that
            leaves the torque unused must reverse first.
    """

    K: np.ndarray
    S: np.ndarray
    closed_loop_poles: np.ndarray
    zeros: np.ndarray

    @property
    def is_stable(self) -> bool:
        """True when every closed-loop pole lies in the open left half plane."""
        return bool(np.all(self.closed_loop_poles.real < 0))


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
    bad = []
    A, T = matrix_balance(A, permute=False)
    B = np.linalg.solve(T, B)
    norms = np.linalg.norm(B, axis=0)
    B = B[:, norms > 0] / norms[norms > 0]
    for lam in np.linalg.eigvals(A):
        if lam.real < -1e-9:
            continue
        shifted = A - lam * np.eye(n)
        scale = max(float(np.linalg.norm(shifted, 2)), 1.0)
        sv = np.linalg.svd(np.hstack([shifted, B * scale]), compute_uv=False)
        if sv[-1] <= 1e-9 * max(1.0, sv[0]):
            bad.append(complex(lam))
    return bad


def design_lqr(A: np.ndarray, B: np.ndarray, Q: object, R: object,
               field_q: str = "Q", field_r: str = "R") -> LqrDesign:
    """Solve eq. (20) and return K of eq. (21) with S and the closed-loop poles.

    ``zeros`` holds the zeros of the first output (x[0]) from the first input.

    Raises:
        ParameterError: bad weights, an unstabilizable (A, B) or an undetectable (Q, A).
        NumericalError: valid weights for which the solver returns no finite, stabilizing
            gain (weights too many orders of magnitude apart); named ``field_r``.
    """
    n, m = B.shape
    Qm, Rm = validate_weights(Q, R, n, m, field_q, field_r)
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
    try:
        K, S, poles = ct.lqr(A, B, Qm, Rm)
    except Exception as exc:  # the solver's own errors carry no field: give them one
        raise NumericalError(field_r, f"the Riccati solver failed ({exc}): {advice}") from exc
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(S))
            and np.all(np.isfinite(poles))):
        raise NumericalError(field_r, f"the Riccati solution is not finite: {advice}")
    if not np.all(np.real(poles) < 0):
        raise NumericalError(
            field_r, f"the Riccati solver lost accuracy: its gain leaves closed-loop poles "
                     f"{np.sort_complex(poles[np.real(poles) >= 0]).tolist()} in the right "
                     f"half plane; {advice}")
    first = ct.ss(A, B[:, :1], np.eye(1, n), np.zeros((1, 1)))
    return LqrDesign(_frozen(K), _frozen(S), _frozen(poles), _frozen(first.zeros()))


def design_axis(plant: PlantParams, axis: Axis, Q: object, R: object,
                prefix: str | None = None) -> LqrDesign:
    """LQR design for the pitch or roll model of ``plant`` (fields named under ``prefix``)."""
    A, B = linear_model(plant, axis)
    p = axis if prefix is None else prefix
    dot = "." if p else ""
    return design_lqr(A, B, Q, R, field_q=f"{p}{dot}Q", field_r=f"{p}{dot}R")
