"""Compiled twins of :func:`kdmr_core.arm.cct.control` and :func:`kdmr_core.arm.zmp.zmp_m`.

The kernel reads the arm's settings from one float array whose layout is
:data:`CONTROLLER_FIELDS`, built by :func:`controller_array` from the named fields of
:class:`~kdmr_core.arm.settings.ArmScenario`; the kernels index it by the constants below,
derived from that same tuple, so the array and the reads cannot disagree.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from kdmr_core.arm.cct import SINGULAR_DET
from kdmr_core.arm.kernel_math import FAST, cross, row
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.floor import floor_shift

#: The kernel's controller array, field by field (``saturate`` as 1.0 or 0.0).
CONTROLLER_FIELDS = (
    "kp_x", "kp_y", "kp_z", "kv_x", "kv_y", "kv_z", "kp_wrist_pitch", "kp_wrist_roll",
    "kv_wrist_pitch", "kv_wrist_roll", "mismatch_m", "mismatch_v", "mismatch_g",
    "mismatch_drive", "motor_resistance_ohm", "motor_torque_constant_nmpa", "supply_v",
    "saturate",
)
_AT = {name: i for i, name in enumerate(CONTROLLER_FIELDS)}
#: Indices the kernels read (the x, y, z gains follow each other).
KP_X, KV_X = _AT["kp_x"], _AT["kv_x"]
KP_WRIST_PITCH, KP_WRIST_ROLL = _AT["kp_wrist_pitch"], _AT["kp_wrist_roll"]
KV_WRIST_PITCH, KV_WRIST_ROLL = _AT["kv_wrist_pitch"], _AT["kv_wrist_roll"]
MISMATCH_M, MISMATCH_V = _AT["mismatch_m"], _AT["mismatch_v"]
MISMATCH_G, MISMATCH_DRIVE = _AT["mismatch_g"], _AT["mismatch_drive"]
RESISTANCE, TORQUE_CONSTANT = _AT["motor_resistance_ohm"], _AT["motor_torque_constant_nmpa"]
SUPPLY_V, SATURATE = _AT["supply_v"], _AT["saturate"]
assert _AT["kp_z"] == KP_X + 2 and _AT["kv_z"] == KV_X + 2


def controller_array(arm: ArmScenario) -> np.ndarray:
    """The arm's settings packed for the kernels, in :data:`CONTROLLER_FIELDS` order."""
    return np.array([float(getattr(arm, name)) for name in CONTROLLER_FIELDS])


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def arm_wrench(mass, o, z, c, cdd, S, F, N, qdd):  # noqa: ANN001, ANN201
    """The ZMP's sums: force and moment about B's origin of the bodies less link 1's mass.

    (F, N) is :func:`~kdmr_core.arm.kernel_math.rnea`'s wrench of the bias pass (qdd = 0,
    a0 = a_base + g e_z, so F = sum m (c'' + g e_z)) and ``S`` the mass matrix's wrench per
    unit qdd (:func:`~kdmr_core.arm.kernel_math.mass_matrix`): the wrench with the actual qdd
    is F + S qdd, by linearity. Link 1's mass is part of the cart, so its m_1 (c_1'' + g e_z)
    and that force's moment come off (its spin stays): with ``cdd`` the bias pass's,
    c_1'' + g e_z = cdd_1 + qdd_1 z_1 x (c_1 - o_1).

    Returns:
        (force, moment): each a 3-tuple [N], [N m].
    """
    f0, f1, f2, n0, n1, n2 = F[0], F[1], F[2], N[0], N[1], N[2]
    for j in range(5):
        q = qdd[j]
        f0 += q * S[j, 0]
        f1 += q * S[j, 1]
        f2 += q * S[j, 2]
        n0 += q * S[j, 3]
        n1 += q * S[j, 4]
        n2 += q * S[j, 5]
    t = cross(row(z, 0), (c[0, 0] - o[0, 0], c[0, 1] - o[0, 1], c[0, 2] - o[0, 2]))
    m, q = mass[0], qdd[0]
    f = (m * (cdd[0, 0] + q * t[0]), m * (cdd[0, 1] + q * t[1]), m * (cdd[0, 2] + q * t[2]))
    r = cross(row(c, 0), f)
    return (f0 - f[0], f1 - f[1], f2 - f[2]), (n0 - r[0], n1 - r[1], n2 - r[2])


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def zmp_floor(force, moment, g, m_c, a_x, a_y, h_p, h_c, out, out_floor, k):  # noqa: ANN001, ANN201
    """Whole-system ZMP into out[:, k] (pivot plane) and out_floor[:, k] (on the floor).

    ``force`` and ``moment`` are :func:`arm_wrench`'s: with the cart m_c at S, the numerators
    of :func:`kdmr_core.arm.zmp.zmp_m` are -moment_y and moment_x and the denominator
    m_c g + force_z. The floor lies h_p below the pivot and the cart's CoM h_c above it;
    (a_x, a_y) is the base's acceleration (:func:`kdmr_core.floor.whole_system_zmp_m` is the
    numpy twin): the floor's numerator is the pivot plane's less
    :func:`~kdmr_core.floor.floor_shift`, the denominator the same.
    """
    num_x, num_y = -moment[1], moment[0]
    den = m_c * g + force[2]
    out[0, k] = num_x / den
    out[1, k] = num_y / den
    out_floor[0, k] = (num_x - floor_shift(force[0], m_c, a_x, h_p, h_c)) / den
    out_floor[1, k] = (num_y - floor_shift(force[1], m_c, a_y, h_p, h_c)) / den


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def _cartesian_rhs(r, c0, c1, c2, c3, c4, qd, ctl, xd, xd_dot, xd_ddot, X, jdqd, aw4,
                   aw5):  # noqa: ANN001, ANN202
    """Row r of eq. (11)'s right-hand side: X_cp'' (eq. (10)) - J' theta' - J_w a_w."""
    xdot = c0[r] * qd[0] + c1[r] * qd[1] + c2[r] * qd[2] + c3[r] * qd[3] + c4[r] * qd[4]
    a_cp = xd_ddot[r] + ctl[KV_X + r] * (xd_dot[r] - xdot) + ctl[KP_X + r] * (xd[r] - X[r])
    return a_cp - jdqd[r] - c3[r] * aw4 - c4[r] * aw5


@njit(cache=True, fastmath=FAST, error_model="numpy", inline="always")
def cct_control(X, jm, bm, volts_per_nm, ctl, theta, qd, M, bias_hat, jdqd, o, z, xd,
                xd_dot, xd_ddot, qdd_des, tau, volt):  # noqa: ANN001, ANN201
    """CCT (joints 1..3) + tool-level PD (4, 5), as :func:`kdmr_core.arm.cct.control`.

    Needs the end-effector X (3-tuple), the frames, M, the model's bias ``s_V V + s_G G`` and
    J' theta'. Writes the motor torques and voltages; returns (det J_c, peak |demanded
    voltage|).
    """
    # the columns of J (3x5) as tuples: scalars the compiler can keep in registers
    c0 = cross(row(z, 0), (X[0] - o[0, 0], X[1] - o[0, 1], X[2] - o[0, 2]))
    c1 = cross(row(z, 1), (X[0] - o[1, 0], X[1] - o[1, 1], X[2] - o[1, 2]))
    c2 = cross(row(z, 2), (X[0] - o[2, 0], X[1] - o[2, 1], X[2] - o[2, 2]))
    c3 = cross(row(z, 3), (X[0] - o[3, 0], X[1] - o[3, 1], X[2] - o[3, 2]))
    c4 = cross(row(z, 4), (X[0] - o[4, 0], X[1] - o[4, 1], X[2] - o[4, 2]))
    q0, q1, q2, q3, q4 = qd[0], qd[1], qd[2], qd[3], qd[4]
    aw4 = (ctl[KP_WRIST_PITCH] * (-(theta[1] + theta[2]) - theta[3])
           + ctl[KV_WRIST_PITCH] * (-(q1 + q2) - q3))
    aw5 = ctl[KP_WRIST_ROLL] * (-theta[0] - theta[4]) + ctl[KV_WRIST_ROLL] * (-q0 - q4)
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
    s_m, s_d = ctl[MISMATCH_M], ctl[MISMATCH_DRIVE]
    saturate, limit = ctl[SATURATE] > 0.5, ctl[SUPPLY_V]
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
    return det, peak
