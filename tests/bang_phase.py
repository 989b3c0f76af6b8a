"""The analytic bang phase of a step with the cart force clipped (tests' shared reference).

While f is clipped the loop is x' = (A - b_tau K_tau) x + b_tau K_tau x_d + b_f f_sat, linear
with constant input: the matrix exponential gives x(t) in closed form, and the bang ends when
|K_f (x_d - x(t))| falls back to f_max (the first sign change on a 1 ms grid, then Brent).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq


@dataclass(frozen=True)
class BangPhase:
    """The clipped phase from x = 0 towards ``x_d``: its force, its state, its end."""

    f_sat: float      # the clipped force [N]
    aug: np.ndarray   # the augmented system [[A - b_tau K_tau, c], [0, 0]]
    t_end_s: float    # when the demand falls back to the limit [s]

    def x(self, s: float) -> np.ndarray:
        """The state (v, phi, phi') ``s`` seconds into the phase."""
        return expm(self.aug * s)[:3, 3]


def bang_phase(A: np.ndarray, B: np.ndarray, K: np.ndarray, xd: np.ndarray,
               f_max: float) -> BangPhase:
    """The bang phase of gains ``K`` on model (A, B) stepping to ``xd`` with |f| <= f_max."""
    f_sat = math.copysign(f_max, K[0] @ xd)
    aug = np.zeros((4, 4))
    aug[:3, :3] = A - np.outer(B[:, 1], K[1])
    aug[:3, 3] = B[:, 1] * (K[1] @ xd) + B[:, 0] * f_sat

    def excess(s: float) -> float:
        return abs(K[0] @ (xd - expm(aug * s)[:3, 3])) - f_max

    grid = np.arange(1, 2001) * 1e-3
    first = next(i for i, s in enumerate(grid) if excess(s) < 0)
    return BangPhase(f_sat, aug, brentq(excess, grid[first - 1], grid[first], xtol=1e-12))
