"""Compiled twin of :func:`kdmr_core.arm.trajectory.arm_inputs`' series, bit for bit.

One pass over the integration grid for what the numpy reference makes in ~25 array
operations: phi'' of each axis from eq. (2) (``(A x + B u)_3``), the base acceleration
(a_x, a_y, 0) and the desired end-effector trajectory ``X_d = X_0 + h T (phi_y, -phi_x, 0)``
with its two derivatives (docs/model.md, section 9). Every element is the reference's IEEE
operations in the reference's order, compiled without ``fastmath``, so the arrays are equal
(``tests/test_arm_inputs.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy")
def _inputs(py, pyd, pv, pf, ptau, pa, px, pxd, rv, rf, rtau, ra, Ap, Bp, Ar, Br, h, T,  # noqa: ANN001, ANN202
            x0, a_base, x_d, x_d_dot, x_d_ddot):
    for k in range(py.shape[0]):
        pydd = (Ap[0] * pv[k] + Ap[1] * py[k] + Ap[2] * pyd[k] + Bp[0] * pf[k]
                + Bp[1] * ptau[k])
        pxdd = (Ar[0] * rv[k] + Ar[1] * px[k] + Ar[2] * pxd[k] + Br[0] * rf[k]
                + Br[1] * rtau[k])
        a_base[k, 0], a_base[k, 1], a_base[k, 2] = pa[k], ra[k], 0.0
        for r in range(3):
            x_d[k, r] = x0[r] + h * (T[r, 0] * py[k] - T[r, 1] * px[k])
            x_d_dot[k, r] = 0.0 + h * (T[r, 0] * pyd[k] - T[r, 1] * pxd[k])
            x_d_ddot[k, r] = 0.0 + h * (T[r, 0] * pydd - T[r, 1] * pxdd)


def input_series(pitch: tuple[np.ndarray, ...], roll: tuple[np.ndarray, ...],
                 models: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
                 com_height_m: float, com_to_tool: np.ndarray,
                 tool_nominal_m: np.ndarray) -> tuple[np.ndarray, ...]:
    """(a_base, x_d, x_d_dot, x_d_ddot), each (n, 3), from both axes' responses.

    Args:
        pitch: the pitch axis' (phi, phi_dot, v, f, tau, accel) on the grid.
        roll: the roll axis' (phi, phi_dot, v, f, tau, accel).
        models: (A, B) of eq. (2) for pitch and for roll (their third rows are read).
        com_height_m: h, the pendulum CoM's height above the pivot [m].
        com_to_tool: T (3x3), end-effector shift per CoM shift [-].
        tool_nominal_m: X_0, the end-effector at the nominal posture [m].
    """
    n = pitch[0].shape[0]
    out = tuple(np.empty((n, 3)) for _ in range(4))
    c = np.ascontiguousarray
    (Ap, Bp), (Ar, Br) = models
    args = (*(c(a, dtype=float) for a in (*pitch, *roll)),
            *(c(row[2], dtype=float) for row in (Ap, Bp, Ar, Br)), float(com_height_m),
            c(com_to_tool, dtype=float), c(tool_nominal_m, dtype=float), *out)
    _inputs(*args)
    return out
