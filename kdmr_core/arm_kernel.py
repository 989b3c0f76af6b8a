"""Compiled twin of :mod:`kdmr_core.arm`, :mod:`kdmr_core.cct` and :mod:`kdmr_core.zmp`.

The same algorithms in scalar loops for numba (``@njit(cache=True)``: a fresh process loads the
machine code from the cache instead of compiling it). 3-vectors are tuples, every array is
allocated once per run, so the inner loop allocates nothing, and the helpers are inlined into
the loop (``inline="always"``; it costs compile time once, then halves the run time). The
readable reference path is the numpy one; ``tests/test_compiled.py`` holds the two together
to 1e-9.

Model arrays (from :func:`model_arrays`): ``axes`` (5,) int, ``off`` (5,3), ``mass`` (5,),
``com`` (5,3), ``inert`` (5,3) principal inertias (bodies as the dynamics see them, payload
in body 5), ``tool``
(3,), ``jm``, ``bm``, ``gear`` (5,). Controller array: :meth:`CctParams.as_array`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kdmr_core.arm import ArmModel

#: Reassociation and fused multiply-add, but no "no NaN / no infinity" assumptions: the
#: blow-up check relies on isfinite.
_FAST = {"contract", "reassoc", "nsz", "arcp", "afn"}
#: Blow-up bounds: any |theta_dot| or |theta_ddot| above these, or a non-finite number, ends
#: the run [rad/s], [rad/s^2].
QD_MAX = 1e3
QDD_MAX = 1e6
#: |det| of eq. (11)'s 3x3 system below which the arm counts as singular [m^3].
SINGULAR_DET = 1e-9
#: Why a run stopped early (kernel status codes).
STATUS_OK, STATUS_BLOWUP, STATUS_SINGULAR = 0, 1, 2


def model_arrays(model: ArmModel) -> tuple[np.ndarray, ...]:
    """The model as contiguous arrays in the kernel's order.

    Raises:
        ValueError: a body inertia is not diagonal in its joint frame.
    """
    inertia = np.asarray(model.body_inertias_kgm2)
    diag = np.array([np.diag(i) for i in inertia])
    if np.abs(inertia - np.array([np.diag(d) for d in diag])).max() > 1e-15:
        raise ValueError("the compiled kernel needs inertias diagonal in the joint frames")
    return (np.array(model.axes, dtype=np.int64), np.ascontiguousarray(model.offsets_m),
            np.ascontiguousarray(model.body_masses_kg), np.ascontiguousarray(model.body_coms_m),
            np.ascontiguousarray(diag), np.ascontiguousarray(model.tool_m),
            np.ascontiguousarray(model.drive_inertia_kgm2),
            np.ascontiguousarray(model.drive_damping_nms), np.ascontiguousarray(model.gear_ratio))


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _cross(a, b):  # noqa: ANN001, ANN202
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _row(A, i):  # noqa: ANN001, ANN202
    return (A[i, 0], A[i, 1], A[i, 2])


@njit(cache=True, inline="always", fastmath=_FAST, error_model="numpy")
def _rot(R, i, v):  # noqa: ANN001, ANN202
    """R[i] @ v."""
    return (R[i, 0, 0] * v[0] + R[i, 0, 1] * v[1] + R[i, 0, 2] * v[2],
            R[i, 1, 0] * v[0] + R[i, 1, 1] * v[1] + R[i, 1, 2] * v[2],
            R[i, 2, 0] * v[0] + R[i, 2, 1] * v[1] + R[i, 2, 2] * v[2])


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def frames(axes, off, inert, theta, R, o, z, Iw):  # noqa: ANN001, ANN201
    """Joint frames in B: rotations R, origins o, axes z, and world inertias Iw = R I R^T.

    ``inert`` holds each body's principal inertias (5, 3): the tensors are diagonal in the
    joint frames (checked by :func:`model_arrays`).
    """
    for i in range(5):
        c, s = math.cos(theta[i]), math.sin(theta[i])
        for r in range(3):
            if i == 0:
                o[i, r] = off[i, r]
                p0 = 1.0 if r == 0 else 0.0
                p1 = 1.0 if r == 1 else 0.0
                p2 = 1.0 if r == 2 else 0.0
            else:
                p0, p1, p2 = R[i - 1, r, 0], R[i - 1, r, 1], R[i - 1, r, 2]
                o[i, r] = o[i - 1, r] + p0 * off[i, 0] + p1 * off[i, 1] + p2 * off[i, 2]
            if axes[i] == 0:
                R[i, r, 0], R[i, r, 1], R[i, r, 2] = p0, c * p1 + s * p2, -s * p1 + c * p2
            else:
                R[i, r, 0], R[i, r, 1], R[i, r, 2] = c * p0 - s * p2, p1, s * p0 + c * p2
            z[i, r] = R[i, r, axes[i]]
        isotropic = inert[i, 0] == inert[i, 1] and inert[i, 1] == inert[i, 2]
        for a in range(3):
            for b in range(a, 3):
                if isotropic:  # R I R^T = I for I = I_i 1
                    acc = inert[i, 0] if a == b else 0.0
                else:
                    acc = (R[i, a, 0] * inert[i, 0] * R[i, b, 0]
                           + R[i, a, 1] * inert[i, 1] * R[i, b, 1]
                           + R[i, a, 2] * inert[i, 2] * R[i, b, 2])
                Iw[i, a, b] = acc
                Iw[i, b, a] = acc


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def forward_pass(com, R, o, z, qd, qdd, a0, w, wd, ao, c, cdd):  # noqa: ANN001, ANN201
    """Angular velocity/acceleration, origin and CoM accelerations of every body in B."""
    wp = (0.0, 0.0, 0.0)
    wdp = (0.0, 0.0, 0.0)
    ap = (a0[0], a0[1], a0[2])
    op = (0.0, 0.0, 0.0)
    for i in range(5):
        oi = _row(o, i)
        r = (oi[0] - op[0], oi[1] - op[1], oi[2] - op[2])
        t1 = _cross(wdp, r)
        t2 = _cross(wp, _cross(wp, r))
        a_o = (ap[0] + t1[0] + t2[0], ap[1] + t1[1] + t2[1], ap[2] + t1[2] + t2[2])
        zq = (z[i, 0] * qd[i], z[i, 1] * qd[i], z[i, 2] * qd[i])
        t3 = _cross(wp, zq)
        wi = (wp[0] + zq[0], wp[1] + zq[1], wp[2] + zq[2])
        wdi = (wdp[0] + z[i, 0] * qdd[i] + t3[0], wdp[1] + z[i, 1] * qdd[i] + t3[1],
               wdp[2] + z[i, 2] * qdd[i] + t3[2])
        rc = _rot(R, i, _row(com, i))
        t4 = _cross(wdi, rc)
        t5 = _cross(wi, _cross(wi, rc))
        for k in range(3):
            w[i, k], wd[i, k], ao[i, k] = wi[k], wdi[k], a_o[k]
            c[i, k] = oi[k] + rc[k]
            cdd[i, k] = a_o[k] + t4[k] + t5[k]
        wp, wdp, ap, op = wi, wdi, a_o, oi


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def rnea(mass, com, R, o, z, Iw, qd, qdd, a0, tau, w, wd, ao, c, cdd):  # noqa: ANN001, ANN201
    """Recursive Newton-Euler: tau = M qdd + V + G for base-origin acceleration a0."""
    forward_pass(com, R, o, z, qd, qdd, a0, w, wd, ao, c, cdd)
    F = (0.0, 0.0, 0.0)
    N = (0.0, 0.0, 0.0)
    for i in range(4, -1, -1):
        m = mass[i]
        f = (m * cdd[i, 0], m * cdd[i, 1], m * cdd[i, 2])
        wi = _row(w, i)
        wdi = _row(wd, i)
        Iw_w = (Iw[i, 0, 0] * wi[0] + Iw[i, 0, 1] * wi[1] + Iw[i, 0, 2] * wi[2],
                Iw[i, 1, 0] * wi[0] + Iw[i, 1, 1] * wi[1] + Iw[i, 1, 2] * wi[2],
                Iw[i, 2, 0] * wi[0] + Iw[i, 2, 1] * wi[1] + Iw[i, 2, 2] * wi[2])
        gyro = _cross(wi, Iw_w)
        rc = (c[i, 0] - o[i, 0], c[i, 1] - o[i, 1], c[i, 2] - o[i, 2])
        t1 = _cross(rc, f)
        if i < 4:
            t2 = _cross((o[i + 1, 0] - o[i, 0], o[i + 1, 1] - o[i, 1], o[i + 1, 2] - o[i, 2]), F)
        else:
            t2 = (0.0, 0.0, 0.0)
        N = (Iw[i, 0, 0] * wdi[0] + Iw[i, 0, 1] * wdi[1] + Iw[i, 0, 2] * wdi[2]
             + gyro[0] + t1[0] + N[0] + t2[0],
             Iw[i, 1, 0] * wdi[0] + Iw[i, 1, 1] * wdi[1] + Iw[i, 1, 2] * wdi[2]
             + gyro[1] + t1[1] + N[1] + t2[1],
             Iw[i, 2, 0] * wdi[0] + Iw[i, 2, 1] * wdi[1] + Iw[i, 2, 2] * wdi[2]
             + gyro[2] + t1[2] + N[2] + t2[2])
        F = (f[0] + F[0], f[1] + F[1], f[2] + F[2])
        tau[i] = z[i, 0] * N[0] + z[i, 1] * N[1] + z[i, 2] * N[2]


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def mass_matrix(mass, com, R, o, z, Iw, M, Jv):  # noqa: ANN001, ANN201
    """M of eq. (4) from the body Jacobians: sum m Jv^T Jv + Jw^T I Jw (frames computed).

    Leaves the CoM Jacobians in ``Jv`` (5 bodies, 5 joints, 3): column j of body i.
    """
    for j in range(5):
        for k in range(5):
            M[j, k] = 0.0
    for i in range(5):
        rc = _rot(R, i, _row(com, i))
        ci = (o[i, 0] + rc[0], o[i, 1] + rc[1], o[i, 2] + rc[2])
        for j in range(5):
            if j <= i:
                jv = _cross(_row(z, j), (ci[0] - o[j, 0], ci[1] - o[j, 1], ci[2] - o[j, 2]))
            else:
                jv = (0.0, 0.0, 0.0)
            Jv[i, j, 0], Jv[i, j, 1], Jv[i, j, 2] = jv
        for k in range(i + 1):
            Iz = (Iw[i, 0, 0] * z[k, 0] + Iw[i, 0, 1] * z[k, 1] + Iw[i, 0, 2] * z[k, 2],
                  Iw[i, 1, 0] * z[k, 0] + Iw[i, 1, 1] * z[k, 1] + Iw[i, 1, 2] * z[k, 2],
                  Iw[i, 2, 0] * z[k, 0] + Iw[i, 2, 1] * z[k, 1] + Iw[i, 2, 2] * z[k, 2])
            for j in range(k + 1):
                M[j, k] += (mass[i] * (Jv[i, j, 0] * Jv[i, k, 0] + Jv[i, j, 1] * Jv[i, k, 1]
                                       + Jv[i, j, 2] * Jv[i, k, 2])
                            + z[j, 0] * Iz[0] + z[j, 1] * Iz[1] + z[j, 2] * Iz[2])
    for j in range(5):
        for k in range(j):
            M[j, k] = M[k, j]


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def solve_spd(A, b, x, L):  # noqa: ANN001, ANN201
    """X = A^-1 b for symmetric positive definite A by L D L^T (no square roots).

    ``L`` is (n + 1) x n scratch: L below the diagonal, D on it, 1 / D in the last row.
    """
    n = A.shape[0]
    for i in range(n):
        for j in range(i):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k] * L[k, k]
            L[i, j] = s * L[n, j]
        d = A[i, i]
        for k in range(i):
            d -= L[i, k] * L[i, k] * L[k, k]
        L[i, i] = d
        L[n, i] = 1.0 / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i] * L[n, i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def solve3(A, b, x):  # noqa: ANN001, ANN201
    """X = A^-1 b for 3x3 A by the adjugate; returns det(A) (x untouched if singular)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if abs(det) < SINGULAR_DET:
        return det
    c10 = A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]
    c11 = A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
    c12 = A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]
    c20 = A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]
    c21 = A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]
    c22 = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    inv = 1.0 / det
    x[0] = (c00 * b[0] + c10 * b[1] + c20 * b[2]) * inv
    x[1] = (c01 * b[0] + c11 * b[1] + c21 * b[2]) * inv
    x[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) * inv
    return det


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def zmp(mass, R, Iw, w, wd, c, cdd, g, m_c, out, k):  # noqa: ANN001, ANN201
    """Whole-system ZMP (p_x, p_y) into out[:, k] from the bodies' motion (a0 = a_base)."""
    num_x = 0.0
    num_y = 0.0
    den = m_c * g
    for i in range(5):
        wi = _row(w, i)
        Iw_w = (Iw[i, 0, 0] * wi[0] + Iw[i, 0, 1] * wi[1] + Iw[i, 0, 2] * wi[2],
                Iw[i, 1, 0] * wi[0] + Iw[i, 1, 1] * wi[1] + Iw[i, 1, 2] * wi[2],
                Iw[i, 2, 0] * wi[0] + Iw[i, 2, 1] * wi[1] + Iw[i, 2, 2] * wi[2])
        gyro = _cross(wi, Iw_w)
        hx = Iw[i, 0, 0] * wd[i, 0] + Iw[i, 0, 1] * wd[i, 1] + Iw[i, 0, 2] * wd[i, 2] + gyro[0]
        hy = Iw[i, 1, 0] * wd[i, 0] + Iw[i, 1, 1] * wd[i, 1] + Iw[i, 1, 2] * wd[i, 2] + gyro[1]
        num_x -= hy
        num_y += hx
        if i == 0:  # link 1's mass is part of the cart
            continue
        m = mass[i]
        gz = g + cdd[i, 2]
        num_x += m * (c[i, 0] * gz - c[i, 2] * cdd[i, 0])
        num_y += m * (c[i, 1] * gz - c[i, 2] * cdd[i, 1])
        den += m * gz
    out[0, k] = num_x / den
    out[1, k] = num_y / den


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def _cartesian_rhs(r, c0, c1, c2, c3, c4, qd, ctl, xd, xd_dot, xd_ddot, X, jdqd, aw4,
                   aw5):  # noqa: ANN001, ANN202
    """Row r of eq. (11)'s right-hand side: X_cp'' (eq. (10)) - J' theta' - J_w a_w."""
    xdot = c0[r] * qd[0] + c1[r] * qd[1] + c2[r] * qd[2] + c3[r] * qd[3] + c4[r] * qd[4]
    a_cp = xd_ddot[r] + ctl[3 + r] * (xd_dot[r] - xdot) + ctl[r] * (xd[r] - X[r])
    return a_cp - jdqd[r] - c3[r] * aw4 - c4[r] * aw5


@njit(cache=True, fastmath=_FAST, error_model="numpy", inline="always")
def cct_control(tool, jm, bm, volts_per_nm, ctl, theta, qd, M, bias_hat, jdqd, R, o, z,
                a_cp_out, xd, xd_dot, xd_ddot, J, Jc, rhs, qa, qdd_des, tau, volt):  # noqa: ANN001, ANN201
    """CCT (joints 1..3) + tool-level PD (4, 5), as :func:`kdmr_core.cct.control`.

    Needs the frames, M, the model's bias ``s_V V + s_G G`` and J' theta'. Writes the motor
    torques and voltages; returns (det J_c, peak |demanded voltage|).
    """
    rt = _rot(R, 4, (tool[0], tool[1], tool[2]))
    X = (o[4, 0] + rt[0], o[4, 1] + rt[1], o[4, 2] + rt[2])
    # the columns of J (3x5) as tuples: scalars the compiler can keep in registers
    c0 = _cross(_row(z, 0), (X[0] - o[0, 0], X[1] - o[0, 1], X[2] - o[0, 2]))
    c1 = _cross(_row(z, 1), (X[0] - o[1, 0], X[1] - o[1, 1], X[2] - o[1, 2]))
    c2 = _cross(_row(z, 2), (X[0] - o[2, 0], X[1] - o[2, 1], X[2] - o[2, 2]))
    c3 = _cross(_row(z, 3), (X[0] - o[3, 0], X[1] - o[3, 1], X[2] - o[3, 2]))
    c4 = _cross(_row(z, 4), (X[0] - o[4, 0], X[1] - o[4, 1], X[2] - o[4, 2]))
    q0, q1, q2, q3, q4 = qd[0], qd[1], qd[2], qd[3], qd[4]
    aw4 = ctl[6] * (-(theta[1] + theta[2]) - theta[3]) + ctl[8] * (-(q1 + q2) - q3)
    aw5 = ctl[7] * (-theta[0] - theta[4]) + ctl[9] * (-q0 - q4)
    b0 = _cartesian_rhs(0, c0, c1, c2, c3, c4, qd, ctl, xd, xd_dot, xd_ddot, X, jdqd, aw4, aw5)
    b1 = _cartesian_rhs(1, c0, c1, c2, c3, c4, qd, ctl, xd, xd_dot, xd_ddot, X, jdqd, aw4, aw5)
    b2 = _cartesian_rhs(2, c0, c1, c2, c3, c4, qd, ctl, xd, xd_dot, xd_ddot, X, jdqd, aw4, aw5)
    # J_c = J C: columns (c0 - c4, c1 - c3, c2 - c3); eq. (11) by the adjugate
    a00, a01, a02 = c0[0] - c4[0], c1[0] - c3[0], c2[0] - c3[0]
    a10, a11, a12 = c0[1] - c4[1], c1[1] - c3[1], c2[1] - c3[1]
    a20, a21, a22 = c0[2] - c4[2], c1[2] - c3[2], c2[2] - c3[2]
    m00 = a11 * a22 - a12 * a21
    m01 = a12 * a20 - a10 * a22
    m02 = a10 * a21 - a11 * a20
    det = a00 * m00 + a01 * m01 + a02 * m02
    if abs(det) < SINGULAR_DET:
        return det, 0.0
    inv = 1.0 / det
    qa0 = (m00 * b0 + (a02 * a21 - a01 * a22) * b1 + (a01 * a12 - a02 * a11) * b2) * inv
    qa1 = (m01 * b0 + (a00 * a22 - a02 * a20) * b1 + (a02 * a10 - a00 * a12) * b2) * inv
    qa2 = (m02 * b0 + (a01 * a20 - a00 * a21) * b1 + (a00 * a11 - a01 * a10) * b2) * inv
    dd3, dd4 = -(qa1 + qa2) + aw4, -qa0 + aw5
    qdd_des[0], qdd_des[1], qdd_des[2], qdd_des[3], qdd_des[4] = qa0, qa1, qa2, dd3, dd4
    s_m, s_d = ctl[10], ctl[13]
    saturate, limit = ctl[17] > 0.5, ctl[16]
    peak = 0.0
    for a in range(5):  # eq. (12) with the drive terms of eq. (17)
        acc = (bias_hat[a] + s_d * (bm[a] * qd[a] + jm[a] * qdd_des[a])
               + s_m * (M[a, 0] * qa0 + M[a, 1] * qa1 + M[a, 2] * qa2 + M[a, 3] * dd3
                        + M[a, 4] * dd4))
        v = volts_per_nm[a] * acc  # eq. (17)
        peak = max(peak, abs(v))
        if saturate and abs(v) > limit:
            v = math.copysign(limit, v)
            acc = v / volts_per_nm[a]
        tau[a] = acc
        volt[a] = v
    a_cp_out[0], a_cp_out[1], a_cp_out[2] = b0, b1, b2
    return det, peak


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def simulate(axes, off, mass, com, inert, tool, jm, bm, gear, ctl, g, m_c, dt, stride, hold,
             a_base, xd, xd_dot, xd_ddot, theta0, qd0, out_theta, out_qd, out_tau, out_volt,
             out_x, out_zmp, stats):  # noqa: ANN001, ANN201
    """The arm under CCT on the moving base, as :func:`kdmr_core.arm_sim.simulate_reference`.

    Args are the model arrays, the controller array, g [m/s^2], m_c [kg], the integration
    step [s], the output stride and the control hold (integration steps per output sample and
    per control update; one of them is 1), per-step base acceleration and desired
    end-effector trajectory (n+1, 3), the initial state, and the outputs (channels x samples,
    every ``stride``-th step).
    ``stats`` receives [peak |demanded V|, first step over the supply (or -1)].

    Returns:
        (status, step): STATUS_OK and n+1, or the failure code and the step it happened at.
    """
    n = a_base.shape[0] - 1
    R, Iw = np.empty((5, 3, 3)), np.empty((5, 3, 3))
    o, z = np.empty((5, 3)), np.empty((5, 3))
    w, wd, ao, c, cdd = (np.empty((5, 3)), np.empty((5, 3)), np.empty((5, 3)),
                         np.empty((5, 3)), np.empty((5, 3)))
    M, D, L, Jv, J = (np.empty((5, 5)), np.empty((5, 5)), np.zeros((6, 5)),
                      np.empty((5, 5, 3)), np.empty((3, 5)))
    G, h, zero, tau, volt, rhs, bias_hat = (np.empty(5), np.empty(5), np.zeros(5), np.empty(5),
                                            np.empty(5), np.empty(5), np.empty(5))
    theta, qd, qdd = theta0.copy(), qd0.copy(), np.empty(5)
    a0, a_cp = np.empty(3), np.empty(3)
    Jc, rhs3, qa, qdd_des = np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(5)
    stats[0], stats[1] = 0.0, -1.0
    peak = 0.0
    for a in range(5):
        tau[a] = 0.0
        volt[a] = 0.0
    limit = ctl[16]
    k_volt = np.empty(5)  # Rm / (n K_T) of eq. (17)
    for a in range(5):
        k_volt[a] = ctl[14] / (gear[a] * ctl[15])
    s_v, s_g = ctl[11], ctl[12]
    for k in range(n + 1):
        frames(axes, off, inert, theta, R, o, z, Iw)
        mass_matrix(mass, com, R, o, z, Iw, M, Jv)
        a0[0], a0[1], a0[2] = a_base[k, 0], a_base[k, 1], a_base[k, 2] + g
        if s_v != s_g:  # G alone, before the bias pass whose workspace the ZMP reuses
            rnea(mass, com, R, o, z, Iw, zero, zero, a0, G, w, wd, ao, c, cdd)
        rnea(mass, com, R, o, z, Iw, qd, zero, a0, h, w, wd, ao, c, cdd)  # V + G
        # J' theta' is the end-effector's acceleration in that pass less the uniform a0
        rt = _rot(R, 4, (tool[0], tool[1], tool[2]))
        t1 = _cross(_row(wd, 4), rt)
        t2 = _cross(_row(w, 4), _cross(_row(w, 4), rt))
        jdqd = (ao[4, 0] + t1[0] + t2[0] - a0[0], ao[4, 1] + t1[1] + t2[1] - a0[1],
                ao[4, 2] + t1[2] + t2[2] - a0[2])
        if s_v == s_g:
            for a in range(5):
                bias_hat[a] = s_v * h[a]
        else:
            for a in range(5):
                bias_hat[a] = s_v * (h[a] - G[a]) + s_g * G[a]
        control_now = k % hold == 0  # else the last command is held (zero-order hold)
        if control_now:
            det, peak = cct_control(tool, jm, bm, k_volt, ctl, theta, qd, M, bias_hat, jdqd, R,
                                    o, z, a_cp, xd[k], xd_dot[k], xd_ddot[k], J, Jc, rhs3, qa,
                                    qdd_des, tau, volt)
            if abs(det) < SINGULAR_DET:
                return STATUS_SINGULAR, k
        for a in range(5):  # the plant: (M + Jm) qdd = tau_m - Bm qd - (V + G)
            for b in range(5):
                D[a, b] = M[a, b]
            D[a, a] += jm[a]
            rhs[a] = tau[a] - bm[a] * qd[a] - h[a]
        solve_spd(D, rhs, qdd, L)
        ok = True
        for a in range(5):
            if not (math.isfinite(qdd[a]) and math.isfinite(theta[a])
                    and abs(qd[a]) <= QD_MAX and abs(qdd[a]) <= QDD_MAX):
                ok = False
        if not (ok and math.isfinite(peak)):
            return STATUS_BLOWUP, k
        if control_now and peak > stats[0]:  # only steps that are kept count
            stats[0] = peak
        if control_now and peak > limit and stats[1] < 0:
            stats[1] = k
        if k % stride == 0:
            row = k // stride
            for a in range(5):
                out_theta[a, row] = theta[a]
                out_qd[a, row] = qd[a]
                out_tau[a, row] = tau[a] - jm[a] * qdd[a] - bm[a] * qd[a]
                out_volt[a, row] = volt[a]
            for r in range(3):
                out_x[r, row] = o[4, r] + rt[r]
            # the bodies' motion with the actual qdd, by linearity from the bias pass (qdd = 0,
            # a0 = a_base + g): c'' += Jv qdd - g e_z, w' += sum_j<=i z_j qdd_j
            for i in range(5):
                for r in range(3):
                    acc = cdd[i, r] - (g if r == 2 else 0.0)
                    spin = wd[i, r]
                    for j in range(i + 1):
                        acc += Jv[i, j, r] * qdd[j]
                        spin += z[j, r] * qdd[j]
                    cdd[i, r] = acc
                    wd[i, r] = spin
            zmp(mass, R, Iw, w, wd, c, cdd, g, m_c, out_zmp, row)
        # semi-implicit Euler over the control period, torque held
        for a in range(5):
            qd[a] += dt * qdd[a]
            theta[a] += dt * qd[a]
    return STATUS_OK, n + 1
