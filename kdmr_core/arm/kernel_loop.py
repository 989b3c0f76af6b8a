"""The compiled arm loop, twin of :func:`kdmr_core.arm.loop.simulate_reference`.

numba caches compiled code per source file and does not see changes in the files a kernel
inlines from (numba issue #1833): :func:`_loop` therefore closes over a fingerprint of every
kernel it inlines and of the constants they read, which is part of numba's cache key, so an
edit of any of them recompiles the loop instead of loading stale machine code.
"""

from __future__ import annotations

import hashlib
import math
from types import CodeType

import numpy as np
from numba import njit

from kdmr_core.arm import kernel_control, kernel_math
from kdmr_core.arm.cct import SINGULAR_DET
from kdmr_core.arm.kernel_control import (
    MISMATCH_G,
    MISMATCH_V,
    RESISTANCE,
    SUPPLY_V,
    TORQUE_CONSTANT,
    arm_wrench,
    cct_control,
    controller_array,
    zmp_floor,
)
from kdmr_core.arm.kernel_math import FAST, cross, frames, mass_matrix, rnea, rot, row, solve_spd
from kdmr_core.arm.loop import (
    QD_MAX,
    QDD_MAX,
    STATUS_BLOWUP,
    STATUS_OK,
    STATUS_SINGULAR,
    TRACE_CHANNELS,
    ArmTrace,
    hold_tail,
)
from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.arm.trajectory import ArmInputs
from kdmr_core.floor import PIVOT_PLANE, FloorGeometry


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



def _code_digest(code: CodeType, digest: hashlib._Hash) -> None:
    digest.update(code.co_code)
    digest.update(repr(code.co_names).encode())
    for const in code.co_consts:
        if isinstance(const, CodeType):
            _code_digest(const, digest)
        else:
            digest.update(repr(const).encode())


def kernel_fingerprint() -> str:
    """Digest of the kernels the loop inlines and of the constants they read."""
    digest = hashlib.sha256()
    for module in (kernel_math, kernel_control):
        for value in vars(module).values():
            if hasattr(value, "py_func"):
                _code_digest(value.py_func.__code__, digest)
    constants = (kernel_control.CONTROLLER_FIELDS, SINGULAR_DET, QD_MAX, QDD_MAX, STATUS_OK,
                 STATUS_BLOWUP, STATUS_SINGULAR, sorted(FAST))
    digest.update(repr(constants).encode())
    return digest.hexdigest()


def _loop(fingerprint: str):  # noqa: ANN202
    """The loop kernel, its cache tied to ``fingerprint`` (see the module docstring)."""

    @njit(cache=True, fastmath=FAST, error_model="numpy", nogil=True)
    def simulate(axes, off, mass, com, inert, tool, jm, bm, gear, ctl, g, m_c, h_p, h_c, dt,  # noqa: ANN001, ANN201
                 stride, hold, a_base, xd, xd_dot, xd_ddot, theta0, qd0, out_theta, out_qd,
                 out_tau, out_volt, out_x, out_zmp, out_zmp_floor, stats):
        """The arm under CCT on the moving base, as the reference loop.

        Args are the model arrays, the controller array, g [m/s^2], m_c [kg], the pivot's and
        the cart CoM's heights above the floor [m], the integration step [s], the output
        stride and the control hold (integration steps per output sample and per control
        update; one of them is 1), per-step base acceleration and desired end-effector
        trajectory (n+1, 3), the initial state, and the outputs (channels x samples, every
        ``stride``-th step; the ZMP in the pivot plane and on the floor).
        ``stats`` receives [peak |demanded V|, first step over the supply (or -1)].

        Returns:
            (status, step): STATUS_OK and n+1, or the failure code and the step it happened at.
        """
        fingerprint  # noqa: B018 - a closure variable: part of numba's cache key
        n = a_base.shape[0] - 1
        R, Iw = np.empty((5, 3, 3)), np.empty((5, 3, 3))
        o, z, u = np.empty((5, 3)), np.empty((5, 3)), np.empty((5, 3))
        w, wd, ao, c, cdd = (np.empty((5, 3)), np.empty((5, 3)), np.empty((5, 3)),
                             np.empty((5, 3)), np.empty((5, 3)))
        M, L, S = np.empty((5, 5)), np.zeros((6, 5)), np.empty((5, 6))
        G, h, zero, tau, volt, rhs, bias_hat = (np.empty(5), np.empty(5), np.zeros(5), np.empty(5),
                                                np.empty(5), np.empty(5), np.empty(5))
        theta, qd, qdd = theta0.copy(), qd0.copy(), np.empty(5)
        a0, qdd_des = np.empty(3), np.empty(5)
        stats[0], stats[1] = 0.0, -1.0
        peak = 0.0
        for a in range(5):
            tau[a] = 0.0
            volt[a] = 0.0
        limit = ctl[SUPPLY_V]
        k_volt = np.empty(5)  # Rm / (n K_T) of eq. (17)
        for a in range(5):
            k_volt[a] = ctl[RESISTANCE] / (gear[a] * ctl[TORQUE_CONSTANT])
        s_v, s_g = ctl[MISMATCH_V], ctl[MISMATCH_G]
        for k in range(n + 1):
            frames(axes, off, com, inert, theta, R, o, z, u, c, Iw)
            mass_matrix(mass, o, z, u, c, Iw, M, S)
            a0[0], a0[1], a0[2] = a_base[k, 0], a_base[k, 1], a_base[k, 2] + g
            if s_v != s_g:  # G alone: joint i's momentum per unit rate, S[i, :3], against a0
                for a in range(5):
                    G[a] = S[a, 0] * a0[0] + S[a, 1] * a0[1] + S[a, 2] * a0[2]
            F, N = rnea(mass, o, z, u, c, Iw, qd, zero, a0, h, w, wd, ao, cdd)  # V + G
            # J' theta' is the end-effector's acceleration in that pass less the uniform a0
            rt = rot(R, 4, (tool[0], tool[1], tool[2]))
            X = (o[4, 0] + rt[0], o[4, 1] + rt[1], o[4, 2] + rt[2])
            t1 = cross(row(wd, 4), rt)
            t2 = cross(row(w, 4), cross(row(w, 4), rt))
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
                det, peak = cct_control(X, jm, bm, k_volt, ctl, theta, qd, M, bias_hat, jdqd, o, z,
                                        xd[k], xd_dot[k], xd_ddot[k], qdd_des, tau, volt)
                if abs(det) < SINGULAR_DET:
                    return STATUS_SINGULAR, k
            for a in range(5):  # the plant: (M + Jm) qdd = tau_m - Bm qd - (V + G)
                rhs[a] = tau[a] - bm[a] * qd[a] - h[a]
            solve_spd(M, jm, rhs, qdd, L)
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
                sample = k // stride
                for a in range(5):
                    out_theta[a, sample] = theta[a]
                    out_qd[a, sample] = qd[a]
                    out_tau[a, sample] = tau[a] - jm[a] * qdd[a] - bm[a] * qd[a]
                    out_volt[a, sample] = volt[a]
                out_x[0, sample], out_x[1, sample], out_x[2, sample] = X
                # the ZMP from the bias pass's base wrench plus the mass matrix's S qdd
                force, moment = arm_wrench(mass, o, z, c, cdd, S, F, N, qdd)
                zmp_floor(force, moment, g, m_c, a_base[k, 0], a_base[k, 1], h_p, h_c, out_zmp,
                          out_zmp_floor, sample)
            # semi-implicit Euler over the control period, torque held
            for a in range(5):
                qd[a] += dt * qdd[a]
                theta[a] += dt * qd[a]
        return STATUS_OK, n + 1

    return simulate


#: The compiled loop (signature in its docstring).
simulate = _loop(kernel_fingerprint())


def simulate_compiled(model: ArmModel, params: ArmScenario, g_mps2: float,
                      cart_mass_kg: float, inputs: ArmInputs, stride: int = 1,
                      hold: int = 1, arrays: tuple[np.ndarray, ...] | None = None,
                      floor: FloorGeometry = PIVOT_PLANE) -> ArmTrace:
    """The arm loop through the kernel: :func:`kdmr_core.arm.loop.simulate_reference`'s twin.

    ``arrays`` are the model's :func:`model_arrays`, when the caller keeps them; ``floor``
    where the floor is for the whole-system ZMP on it (docs/model.md, 13).
    """
    n = len(inputs.a_base_mps2) - 1
    m = n // stride + 1
    out = {k: np.empty((s, m)) for k, s in TRACE_CHANNELS}
    stats = np.zeros(2)
    c = np.ascontiguousarray
    status, fail = simulate(
        *(arrays or model_arrays(model)), controller_array(params), float(g_mps2),
        float(cart_mass_kg), float(floor.pivot_height_m), float(floor.cart_com_height_m),
        float(inputs.dt_s), int(stride), int(hold), c(inputs.a_base_mps2),
        c(inputs.x_d_m), c(inputs.x_d_dot_mps), c(inputs.x_d_ddot_mps2),
        c(inputs.theta0_rad, dtype=float), np.zeros(5), out["theta"], out["qd"], out["tau"],
        out["volt"], out["x"], out["zmp"], out["zmp_floor"], stats)
    valid = m if status == STATUS_OK else ((fail - 1) // stride + 1 if fail > 0 else 0)
    hold_tail(out, valid)
    return ArmTrace(out["theta"], out["qd"], out["tau"], out["volt"], out["x"], out["zmp"],
                    int(status), int(fail), float(stats[0]), int(stats[1]), valid,
                    out["zmp_floor"])
