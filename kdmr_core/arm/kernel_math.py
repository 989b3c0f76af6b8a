"""Compiled rigid-body kernels of the arm, twins of :mod:`kdmr_core.arm.model`.

The same algorithms as the numpy reference in scalar loops for numba: frames, the forward
Newton-Euler pass, RNEA, the mass matrix and an LDL^T solve. 3-vectors are tuples and every
array is allocated by the caller, so nothing allocates in the loop; the helpers are inlined
into their callers (``inline="always"``). Each one can also be called from Python, and
``tests/test_kernels.py`` holds it against its reference.

Model arrays (:func:`kdmr_core.arm.kernel_loop.model_arrays`): ``axes`` (5,) int, ``off``
(5,3), ``mass`` (5,), ``com`` (5,3), ``inert`` (5,3) principal inertias (the bodies as the
dynamics see them, payload in body 5), ``tool`` (3,), ``jm``, ``bm``, ``gear`` (5,).
"""

from __future__ import annotations

import math

from numba import njit

#: Reassociation and fused multiply-add, but no "no NaN / no infinity" assumptions: the
#: blow-up check relies on isfinite.
FAST = {"contract", "reassoc", "nsz", "arcp", "afn"}


@njit(cache=True, inline="always", fastmath=FAST, error_model="numpy")
def cross(a, b):  # noqa: ANN001, ANN201
    """A x b of two 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, inline="always", fastmath=FAST, error_model="numpy")
def row(A, i):  # noqa: ANN001, ANN201
    """Row i of a 2-D array as a 3-tuple."""
    return (A[i, 0], A[i, 1], A[i, 2])


@njit(cache=True, inline="always", fastmath=FAST, error_model="numpy")
def rot(R, i, v):  # noqa: ANN001, ANN201
    """R[i] @ v."""
    return (R[i, 0, 0] * v[0] + R[i, 0, 1] * v[1] + R[i, 0, 2] * v[2],
            R[i, 1, 0] * v[0] + R[i, 1, 1] * v[1] + R[i, 1, 2] * v[2],
            R[i, 2, 0] * v[0] + R[i, 2, 1] * v[1] + R[i, 2, 2] * v[2])


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def frames(axes, off, com, inert, theta, R, o, z, u, c, Iw):  # noqa: ANN001, ANN201
    """Joint frames in B: rotations R, origins o, axes z, CoMs c and inertias Iw = R I R^T.

    Also each axis' moment about B's origin, u = z x o (the mass matrix and the ZMP use it).

    ``inert`` holds each body's principal inertias (5, 3): the tensors are diagonal in the
    joint frames (checked by :func:`model_arrays`). The previous frame is carried in
    scalars (row-major ``P``), not read back from ``R``.
    """
    P = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    op = (0.0, 0.0, 0.0)
    for i in range(5):
        cq, sq = math.cos(theta[i]), math.sin(theta[i])
        f0, f1, f2 = off[i, 0], off[i, 1], off[i, 2]
        oi = (op[0] + P[0] * f0 + P[1] * f1 + P[2] * f2,
              op[1] + P[3] * f0 + P[4] * f1 + P[5] * f2,
              op[2] + P[6] * f0 + P[7] * f1 + P[8] * f2)
        if axes[i] == 0:  # about x: columns 1, 2 turn
            Ri = (P[0], cq * P[1] + sq * P[2], cq * P[2] - sq * P[1],
                  P[3], cq * P[4] + sq * P[5], cq * P[5] - sq * P[4],
                  P[6], cq * P[7] + sq * P[8], cq * P[8] - sq * P[7])
        else:  # about y: columns 0, 2 turn
            Ri = (cq * P[0] - sq * P[2], P[1], cq * P[2] + sq * P[0],
                  cq * P[3] - sq * P[5], P[4], cq * P[5] + sq * P[3],
                  cq * P[6] - sq * P[8], P[7], cq * P[8] + sq * P[6])
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = Ri
        R[i, 0, 0], R[i, 0, 1], R[i, 0, 2] = r00, r01, r02
        R[i, 1, 0], R[i, 1, 1], R[i, 1, 2] = r10, r11, r12
        R[i, 2, 0], R[i, 2, 1], R[i, 2, 2] = r20, r21, r22
        o[i, 0], o[i, 1], o[i, 2] = oi
        zi = (r00, r10, r20) if axes[i] == 0 else (r01, r11, r21)
        z[i, 0], z[i, 1], z[i, 2] = zi
        u[i, 0], u[i, 1], u[i, 2] = cross(zi, oi)
        k0, k1, k2 = com[i, 0], com[i, 1], com[i, 2]
        c[i, 0] = oi[0] + r00 * k0 + r01 * k1 + r02 * k2
        c[i, 1] = oi[1] + r10 * k0 + r11 * k1 + r12 * k2
        c[i, 2] = oi[2] + r20 * k0 + r21 * k1 + r22 * k2
        d0, d1, d2 = inert[i, 0], inert[i, 1], inert[i, 2]
        if d0 == d1 and d1 == d2:  # R I R^T = I for I = I_i 1
            e00 = e11 = e22 = d0
            e01 = e02 = e12 = 0.0
        else:
            e00 = r00 * d0 * r00 + r01 * d1 * r01 + r02 * d2 * r02
            e11 = r10 * d0 * r10 + r11 * d1 * r11 + r12 * d2 * r12
            e22 = r20 * d0 * r20 + r21 * d1 * r21 + r22 * d2 * r22
            e01 = r00 * d0 * r10 + r01 * d1 * r11 + r02 * d2 * r12
            e02 = r00 * d0 * r20 + r01 * d1 * r21 + r02 * d2 * r22
            e12 = r10 * d0 * r20 + r11 * d1 * r21 + r12 * d2 * r22
        Iw[i, 0, 0], Iw[i, 1, 1], Iw[i, 2, 2] = e00, e11, e22
        Iw[i, 0, 1], Iw[i, 0, 2], Iw[i, 1, 2] = e01, e02, e12
        Iw[i, 1, 0], Iw[i, 2, 0], Iw[i, 2, 1] = e01, e02, e12
        P, op = Ri, oi


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def forward_pass(o, z, c, qd, qdd, a0, w, wd, ao, cdd):  # noqa: ANN001, ANN201
    """Angular velocity/acceleration, origin and CoM accelerations of every body in B.

    B does not rotate, so body 1's origin moves with a0 and its w' is z_1 qdd_1.
    """
    wp = (0.0, 0.0, 0.0)
    wdp = (0.0, 0.0, 0.0)
    a_o = (a0[0], a0[1], a0[2])
    for i in range(5):
        zq = (z[i, 0] * qd[i], z[i, 1] * qd[i], z[i, 2] * qd[i])
        if i > 0:
            r = (o[i, 0] - o[i - 1, 0], o[i, 1] - o[i - 1, 1], o[i, 2] - o[i - 1, 2])
            t1 = cross(wdp, r)
            t2 = cross(wp, cross(wp, r))
            a_o = (a_o[0] + t1[0] + t2[0], a_o[1] + t1[1] + t2[1], a_o[2] + t1[2] + t2[2])
            t3 = cross(wp, zq)
            wdp = (wdp[0] + t3[0], wdp[1] + t3[1], wdp[2] + t3[2])
        wi = (wp[0] + zq[0], wp[1] + zq[1], wp[2] + zq[2])
        wdi = (wdp[0] + z[i, 0] * qdd[i], wdp[1] + z[i, 1] * qdd[i], wdp[2] + z[i, 2] * qdd[i])
        rc = (c[i, 0] - o[i, 0], c[i, 1] - o[i, 1], c[i, 2] - o[i, 2])
        t4 = cross(wdi, rc)
        t5 = cross(wi, cross(wi, rc))
        for k in range(3):
            w[i, k], wd[i, k], ao[i, k] = wi[k], wdi[k], a_o[k]
            cdd[i, k] = a_o[k] + t4[k] + t5[k]
        wp, wdp = wi, wdi


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def rnea(mass, o, z, u, c, Iw, qd, qdd, a0, tau, w, wd, ao, cdd):  # noqa: ANN001, ANN201
    """Recursive Newton-Euler: tau = M qdd + V + G for base-origin acceleration a0.

    The backward pass sums moments about B's origin, N; about o_i it is N - o_i x F, so
    tau_i = z_i . N - u_i . F with u = z x o (:func:`frames`).

    Returns:
        (F, N): the bodies' total m c'' and their moment about B's origin (with I w' +
        w x I w), the wrench they need from the base.
    """
    forward_pass(o, z, c, qd, qdd, a0, w, wd, ao, cdd)
    F = (0.0, 0.0, 0.0)
    N = (0.0, 0.0, 0.0)
    for i in range(4, -1, -1):
        m = mass[i]
        f = (m * cdd[i, 0], m * cdd[i, 1], m * cdd[i, 2])
        wi = row(w, i)
        wdi = row(wd, i)
        Iw_w = (Iw[i, 0, 0] * wi[0] + Iw[i, 0, 1] * wi[1] + Iw[i, 0, 2] * wi[2],
                Iw[i, 1, 0] * wi[0] + Iw[i, 1, 1] * wi[1] + Iw[i, 1, 2] * wi[2],
                Iw[i, 2, 0] * wi[0] + Iw[i, 2, 1] * wi[1] + Iw[i, 2, 2] * wi[2])
        gyro = cross(wi, Iw_w)
        t = cross(row(c, i), f)
        N = (Iw[i, 0, 0] * wdi[0] + Iw[i, 0, 1] * wdi[1] + Iw[i, 0, 2] * wdi[2]
             + gyro[0] + t[0] + N[0],
             Iw[i, 1, 0] * wdi[0] + Iw[i, 1, 1] * wdi[1] + Iw[i, 1, 2] * wdi[2]
             + gyro[1] + t[1] + N[1],
             Iw[i, 2, 0] * wdi[0] + Iw[i, 2, 1] * wdi[1] + Iw[i, 2, 2] * wdi[2]
             + gyro[2] + t[2] + N[2])
        F = (f[0] + F[0], f[1] + F[1], f[2] + F[2])
        tau[i] = (z[i, 0] * N[0] + z[i, 1] * N[1] + z[i, 2] * N[2]
                  - u[i, 0] * F[0] - u[i, 1] * F[1] - u[i, 2] * F[2])
    return F, N


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def mass_matrix(mass, o, z, u, c, Iw, M, S):  # noqa: ANN001, ANN201
    """M of eq. (4) by composite rigid bodies (frames computed), O(n^2) against O(n^3).

    Bodies i..4 accumulated from the tool back: mass m, first moment h = sum m_k c_k and
    rotational inertia about B's origin J = sum Iw_k + m_k (|c_k|^2 1 - c_k c_k^T). Turning
    them at unit rate about joint i's axis (w = z_i through o_i) gives the momentum
    F = w x (h - m o_i) and the angular momentum about the origin N = J w - h x (w x o_i);
    about o_j it is N - o_j x F, so M[j, i] = z_j . N - (z_j x o_j) . F for j <= i.
    ``S`` (5, 6) receives (F, N) of each joint i: the wrench about B's origin that a unit
    acceleration of joint i needs from the base, at rest. F is also the bodies' momentum per
    unit rate of joint i, so the torques of a uniform field a0 (RNEA with qd = qdd = 0) are
    G_i = F_i . a0.
    """
    m_c = 0.0
    h0 = h1 = h2 = 0.0
    j00 = j01 = j02 = j11 = j12 = j22 = 0.0
    for i in range(4, -1, -1):
        m = mass[i]
        c0, c1, c2 = c[i, 0], c[i, 1], c[i, 2]
        m_c += m
        h0 += m * c0
        h1 += m * c1
        h2 += m * c2
        j00 += Iw[i, 0, 0] + m * (c1 * c1 + c2 * c2)
        j11 += Iw[i, 1, 1] + m * (c0 * c0 + c2 * c2)
        j22 += Iw[i, 2, 2] + m * (c0 * c0 + c1 * c1)
        j01 += Iw[i, 0, 1] - m * c0 * c1
        j02 += Iw[i, 0, 2] - m * c0 * c2
        j12 += Iw[i, 1, 2] - m * c1 * c2
        zi = row(z, i)
        F = cross(zi, (h0 - m_c * o[i, 0], h1 - m_c * o[i, 1], h2 - m_c * o[i, 2]))
        t = cross((h0, h1, h2), row(u, i))
        N = (j00 * zi[0] + j01 * zi[1] + j02 * zi[2] - t[0],
             j01 * zi[0] + j11 * zi[1] + j12 * zi[2] - t[1],
             j02 * zi[0] + j12 * zi[1] + j22 * zi[2] - t[2])
        S[i, 0], S[i, 1], S[i, 2] = F
        S[i, 3], S[i, 4], S[i, 5] = N
        for j in range(i + 1):
            v = (z[j, 0] * N[0] + z[j, 1] * N[1] + z[j, 2] * N[2]
                 - u[j, 0] * F[0] - u[j, 1] * F[1] - u[j, 2] * F[2])
            M[j, i] = v
            M[i, j] = v


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def solve_spd(A, d, b, x, L):  # noqa: ANN001, ANN201
    """X = (A + diag(d))^-1 b for symmetric positive definite A + diag(d) by L D L^T.

    No square roots, and A is read, not copied (the plant's M + Jm with M the controller's).
    ``L`` is (n + 1) x n scratch: L below the diagonal, D on it, L D above it (transposed),
    1 / D in the last row.
    """
    n = A.shape[0]
    for i in range(n):
        for j in range(i):  # L[j, i] keeps L[i, j] D[j], which row i's later terms reuse
            s = A[i, j]
            for k in range(j):
                s -= L[k, i] * L[j, k]
            L[j, i] = s
            L[i, j] = s * L[n, j]
        e = A[i, i] + d[i]
        for k in range(i):
            e -= L[k, i] * L[i, k]
        L[i, i] = e
        L[n, i] = 1.0 / e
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
