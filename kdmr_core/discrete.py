"""Discrete LQR gains at the control rate: the sampled-data equivalent of eq. (19), as lqrd.

The controller samples x every dt and holds u constant in between (zero-order hold). The gain
minimizes the *continuous* cost ``J = int x'Q x + u'R u dt`` of eq. (19) over that sampled-data
loop, as MATLAB's ``lqrd`` does (docs/model.md, section 12). With ``F = [[A, B], [0, 0]]`` the
state and the held input over one period are ``[x(t); u_k] = e^{F t} [x_k; u_k]``, so each
period's cost is exactly ``[x_k; u_k]' W [x_k; u_k]`` with

    W = int_0^dt e^{F' t} diag(Q, R) e^{F t} dt = [[Q_d, N], [N', R_d]],

which Van Loan's block exponential gives in one ``expm``:
``expm([[-F', diag(Q, R)], [0, F]] dt) = [[., G12], [0, G22]]``, ``G22 = e^{F dt}``,
``W = G22' G12``; ``G22`` also holds ``Phi = e^{A dt}`` and ``Gamma = int e^{A t} dt B``.
python-control's ``dlqr(Phi, Gamma, Q_d, R_d, N)`` then gives ``K_d``, ``u_k = K_d (x_d - x_k)``.

As dt -> 0, ``K_d = K (I + (A - B K) dt / 2) + O(dt^2)``: first order, the held input acting on
the state half a period ahead on average; the discrete closed loop ``Phi - Gamma K_d`` then
matches ``e^{(A - B K) dt}`` to second order, so its poles are ``e^{lambda dt} + O(dt^3)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from scipy.linalg import expm

from kdmr_core.arrays import frozen
from kdmr_core.errors import NumericalError, ParameterError
from kdmr_core.lqr import design_lqr
from kdmr_core.plant import Axis, Plant, linear_model


@dataclass(frozen=True)
class DiscreteLqr:
    """Discrete LQR of the zero-order-hold loop at period dt_s.

    Attributes:
        K: gain of ``u_k = K (x_d - x_k)`` (m x n), same units as the continuous K.
        dt_s: control period [s].
        Phi: e^{A dt} (n x n).
        Gamma: int_0^dt e^{A t} dt B (n x m).
        Q_d, R_d, N: weights of the equivalent discrete cost (n x n, m x m, n x m).
        S: discrete Riccati solution; x' S x is the continuous cost of the sampled-data loop
            from x (so S >= the continuous S).
        poles_z: closed-loop poles, eigenvalues of Phi - Gamma K.
    """

    K: np.ndarray
    dt_s: float
    Phi: np.ndarray
    Gamma: np.ndarray
    Q_d: np.ndarray
    R_d: np.ndarray
    N: np.ndarray
    S: np.ndarray
    poles_z: np.ndarray

    @property
    def poles_equivalent_s(self) -> np.ndarray:
        """Equivalent continuous poles log(z) / dt (principal branch) [1/s]."""
        return frozen(np.log(self.poles_z.astype(complex)) / self.dt_s, complex)

    @property
    def is_stable(self) -> bool:
        """True when every discrete pole lies inside the unit circle."""
        return bool(np.all(np.abs(self.poles_z) < 1.0))


def sampled_cost(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                 dt_s: float) -> tuple[np.ndarray, ...]:
    """(Phi, Gamma, Q_d, R_d, N) of the zero-order-hold model and cost (Van Loan).

    See the module docstring; W is symmetrized (it is a Gram matrix, symmetric in exact
    arithmetic).
    """
    n, m = B.shape
    F = np.zeros((n + m, n + m))
    F[:n, :n], F[:n, n:] = A, B
    W = np.zeros((n + m, n + m))
    W[:n, :n], W[n:, n:] = Q, R
    H = np.block([[-F.T, W], [np.zeros_like(F), F]])
    E = expm(H * dt_s)
    G12, G22 = E[:n + m, n + m:], E[n + m:, n + m:]
    Wd = G22.T @ G12
    Wd = (Wd + Wd.T) / 2
    return G22[:n, :n], G22[:n, n:], Wd[:n, :n], Wd[n:, n:], Wd[:n, n:]


def check_period(dt_s: object, field: str = "dt_s") -> float:
    """``dt_s`` as a float if it is a finite number > 0, else ParameterError naming field."""
    if isinstance(dt_s, bool) or not isinstance(dt_s, (int, float, np.floating)):
        raise ParameterError(field, f"must be a number of seconds, got {dt_s!r}")
    dt = float(dt_s)
    if not (np.isfinite(dt) and dt > 0):
        raise ParameterError(field, f"must be a finite number > 0 [s], got {dt_s!r}")
    return dt


def design_discrete(A: np.ndarray, B: np.ndarray, Q: object, R: object, dt_s: float,
                    field_q: str = "Q", field_r: str = "R",
                    field_dt: str = "dt_s", checked: bool = False) -> DiscreteLqr:
    """The lqrd gain of (A, B) with the continuous weights Q, R at period ``dt_s``.

    The continuous problem is checked first by :func:`kdmr_core.lqr.design_lqr` (weights,
    stabilizability, detectability), so a bad Q or R gets the same error as the continuous
    design; ``checked=True`` skips that when the caller has just designed it.

    Raises:
        ParameterError: bad weights, an unstabilizable or undetectable problem, a bad period.
        NumericalError: the discrete Riccati equation has no stabilizing solution (e.g. a
            period at which the sampled plant loses controllability); named ``field_dt``.
    """
    dt = check_period(dt_s, field_dt)
    if not checked:
        design_lqr(A, B, Q, R, field_q, field_r)
    Qm, Rm = np.asarray(Q, dtype=float), np.asarray(R, dtype=float)
    Phi, Gamma, Qd, Rd, N = sampled_cost(A, B, Qm, Rm, dt)
    try:
        K, S, poles = ct.dlqr(Phi, Gamma, Qd, Rd, N)
    except Exception as exc:  # python-control's own errors carry no field: give them one
        raise NumericalError(field_dt, f"the discrete Riccati solver failed at dt = {dt} s "
                                       f"({exc}); try another period") from exc
    K, S, poles = np.asarray(K), np.asarray(S), np.asarray(poles)
    if not (np.all(np.isfinite(K)) and np.all(np.abs(poles) < 1.0)):
        raise NumericalError(field_dt, f"no stabilizing discrete gain at dt = {dt} s "
                                       f"(poles {np.sort_complex(poles).tolist()})")
    return DiscreteLqr(frozen(K), dt, frozen(Phi), frozen(Gamma), frozen(Qd), frozen(Rd),
                       frozen(N), frozen((S + S.T) / 2), frozen(poles, complex))


def design_discrete_axis(plant: Plant, axis: Axis, Q: object, R: object, dt_s: float,
                         prefix: str | None = None, field_dt: str = "dt_s",
                         checked: bool = False) -> DiscreteLqr:
    """:func:`design_discrete` for the pitch or roll model (fields named under ``prefix``)."""
    A, B = linear_model(plant, axis)
    p = axis if prefix is None else prefix
    dot = "." if p else ""
    return design_discrete(A, B, Q, R, dt_s, field_q=f"{p}{dot}Q", field_r=f"{p}{dot}R",
                           field_dt=field_dt, checked=checked)
