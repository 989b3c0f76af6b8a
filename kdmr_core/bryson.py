"""Bryson's rule: LQR weights from the largest acceptable excursion of each state and input.

``Q = diag(1 / x_max^2)``, ``R = diag(1 / u_max^2)``: each term of eq. (19)'s cost is 1 when its
signal is at its limit, so the design trades them evenly. A state left unlimited (None) gets
weight 0; every input needs a limit (R must be positive definite).

The weights must still make a valid LQR problem: (Q, A) detectable, i.e. every mode of A with
Re >= 0 must show in a weighted state. For the cart + pendulum the cart velocity's mode
lambda = 0 (eigenvector [1, 0, 0]: v does not feed back into phi) shows only in v, so
``v_error_max_mps`` must be given; the pendulum's unstable mode +sqrt((m_c + m_p) g / (m_c l))
shows in all three states. :func:`check_detectable` raises a :class:`ParameterError` naming the
unlimited fields that would make the problem detectable, before the Riccati equation is
attempted (docs/model.md, section 12).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.linalg import matrix_balance

from kdmr_core.arrays import frozen
from kdmr_core.errors import ParameterError
from kdmr_core.limits import BRYSON_LIMIT_MAX, BRYSON_LIMIT_MIN
from kdmr_core.lqr import LqrDesign, design_lqr
from kdmr_core.plant import Axis, Plant, linear_model

#: The state limits' field names, in the order of x = [v, phi, phi_dot].
STATE_LIMITS = ("v_error_max_mps", "phi_max_rad", "phi_dot_max_radps")
#: The input limits' field names, in the order of u = [f, tau].
INPUT_LIMITS = ("f_max_n", "tau_max_nm")


def _positive(name: str, value: object, required: bool) -> None:
    if value is None:
        if required:
            raise ParameterError(name, "must be given: every input needs a limit, or R is not "
                                       "positive definite")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        kind = "a number" if required else "a number or None"
        raise ParameterError(name, f"must be {kind}, got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise ParameterError(name, f"must be a finite number > 0, got {value!r}")
    if not BRYSON_LIMIT_MIN <= value <= BRYSON_LIMIT_MAX:
        raise ParameterError(name, f"must be in [{BRYSON_LIMIT_MIN:g}, "
                                   f"{BRYSON_LIMIT_MAX:g}] (its weight 1 / x^2 within "
                                   f"the weights' limits), got {value!r}")


@dataclass(frozen=True)
class BrysonLimits:
    """Largest acceptable excursions; None leaves a state unweighted.

    Attributes:
        v_error_max_mps: |v_des - v| [m/s].
        phi_max_rad: |phi| [rad].
        phi_dot_max_radps: |phi_dot| [rad/s].
        f_max_n: |f| [N] (required).
        tau_max_nm: |tau| [N m] (required).
    """

    v_error_max_mps: float | None
    phi_max_rad: float | None
    phi_dot_max_radps: float | None
    f_max_n: float
    tau_max_nm: float

    def __post_init__(self) -> None:
        for f in fields(self):
            _positive(f.name, getattr(self, f.name), f.name in INPUT_LIMITS)


def bryson_weights(limits: BrysonLimits) -> tuple[np.ndarray, np.ndarray]:
    """(Q, R) = (diag(1/x_max^2), diag(1/u_max^2)), 0 for an unlimited state (read-only)."""
    q = [0.0 if (x := getattr(limits, name)) is None else 1.0 / float(x) ** 2
         for name in STATE_LIMITS]
    r = [1.0 / float(getattr(limits, name)) ** 2 for name in INPUT_LIMITS]
    return frozen(np.diag(q)), frozen(np.diag(r))


def _sees_all(A: np.ndarray, weighted: np.ndarray) -> list[complex]:
    """Modes with Re >= 0 that no weighted state sees (PBH: rank [A - lam I; E_w] < n).

    Scale-free: A is balanced by a diagonal similarity T (which only rescales the rows of
    E_w, and the rank does not see row scales), and E_w selects the weighted states with unit
    rows (the size of a positive diagonal weight does not change the rank either).
    """
    n = A.shape[0]
    Ab, _ = matrix_balance(A, permute=False)
    E = np.eye(n)[weighted]
    lams = np.linalg.eigvals(Ab)
    scale = max(1.0, float(np.abs(Ab).max()))
    unseen = []
    for lam in lams[lams.real >= -1e-9 * scale]:
        s = np.linalg.svd(np.vstack([Ab - lam * np.eye(n), E]), compute_uv=False)
        if s[-1] <= 1e-9 * max(1.0, s[0]):
            unseen.append(complex(lam))
    return unseen


def check_detectable(limits: BrysonLimits, A: np.ndarray) -> None:
    """Raise if the Bryson Q leaves a mode of A with Re >= 0 unweighted.

    Raises:
        ParameterError: named after the first unlimited state whose limit would make the
            problem detectable (its rule lists all of them).
    """
    weighted = np.array([getattr(limits, n) is not None for n in STATE_LIMITS])
    unseen = _sees_all(A, weighted)
    if not unseen:
        return
    fixes = [name for k, name in enumerate(STATE_LIMITS) if not weighted[k]
             and not _sees_all(A, weighted | (np.arange(len(STATE_LIMITS)) == k))]
    modes = ", ".join(f"{lam.real:.4g}" if lam.imag == 0 else f"{lam.real:.4g}{lam.imag:+.4g}j"
                      for lam in unseen)
    if not fixes:
        fixes = [name for k, name in enumerate(STATE_LIMITS) if not weighted[k]]
    raise ParameterError(
        fixes[0],
        f"must be given: with the states left unlimited, Q sees no weighted state in the "
        f"mode(s) {modes} of A, so (Q, A) is not detectable and no LQR gain exists; "
        f"limit one of {', '.join(fixes)}")


def design_bryson(plant: Plant, axis: Axis, limits: BrysonLimits) -> LqrDesign:
    """The LQR design of eq. (18)-(21) with Bryson's weights for ``axis``.

    Raises:
        ParameterError: the Q is not detectable (:func:`check_detectable`).
    """
    A, B = linear_model(plant, axis)
    check_detectable(limits, A)
    Q, R = bryson_weights(limits)
    return design_lqr(A, B, Q, R, field_q=f"{axis}.Q", field_r=f"{axis}.R")
