"""Compiled twins of an axis' series arithmetic, bit for bit the numpy expressions.

Two passes over a run's samples that numpy makes in ~20 array operations and as many
temporaries each:

* :func:`closed_loop_run`: the closed loop's exact recursion (``_propagate`` of
  :mod:`kdmr_core.simulate`, the command sampled as ``VelocityCommand.sample``) and, from its
  states x = [v, phi, phi_dot], the inputs u = K (x_d - x) of eq. (18), the cart
  acceleration (A x + B u)_1 of eq. (2) and the ZMP of eq. (3) (``_response``'s series);
* :func:`floor_traction`: the floor ZMP (:func:`kdmr_core.floor.cart_pendulum_zmp_m`, linear
  model) and the wheels' traction (:mod:`kdmr_core.traction`, capped as
  :func:`kdmr_core.axis_run.traction_of` caps it).

Each element is the same IEEE operations in the same order as the numpy reference, and the
kernels are compiled without ``fastmath`` (no reassociation, no fused multiply-add), so the
arrays equal the reference's exactly (``tests/test_axis_kernels.py`` holds them together).
The scalar factors (``(h_p - h_c) m_c``, ``M g`` ...) are computed in Python by the caller,
as the reference computes them, and passed in.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy")
def _closed_loop(Phi, Gamma, times, values, t, split, P_s, q_s, K, A0, B0, zmp_sign,  # noqa: ANN001, ANN202
                 weight, half, v_des, v, phi, phi_dot, f, tau, accel, zmp, zmp_norm):
    """The recursion of simulate.py's ``_propagate`` with the series of its ``_response``.

    Returns a sum over every sample of every series: finite iff every value is (an overflow
    of the sum alone is a false alarm the caller's exact check clears).
    """
    n, nb = t.shape[0], times.shape[0]
    j = 0  # breakpoints at or before t[k]: np.searchsorted(times, t[k], side="right")
    s = 0  # next split sample
    x0 = x1 = x2 = 0.0
    total = 0.0
    for k in range(n):
        while j < nb and times[j] <= t[k]:
            j += 1
        r = 0.0 if j == 0 else values[j - 1]
        e = r - x0
        fk = K[0, 0] * e - K[0, 1] * x1 - K[0, 2] * x2
        tk = K[1, 0] * e - K[1, 1] * x1 - K[1, 2] * x2
        ak = A0[0] * x0 + A0[1] * x1 + A0[2] * x2 + B0[0] * fk + B0[1] * tk
        z = zmp_sign * tk / weight
        zn = z / half
        v_des[k], v[k], phi[k], phi_dot[k], f[k], tau[k] = r, x0, x1, x2, fk, tk
        accel[k], zmp[k], zmp_norm[k] = ak, z, zn
        total += ((x0 + x1) + (x2 + fk)) + ((tk + ak) + (z + zn))
        if k == n - 1:
            break
        if s < split.shape[0] and split[s] == k:  # the command changes inside this sample
            y0 = P_s[s, 0, 0] * x0 + P_s[s, 0, 1] * x1 + P_s[s, 0, 2] * x2 + q_s[s, 0]
            y1 = P_s[s, 1, 0] * x0 + P_s[s, 1, 1] * x1 + P_s[s, 1, 2] * x2 + q_s[s, 1]
            y2 = P_s[s, 2, 0] * x0 + P_s[s, 2, 1] * x1 + P_s[s, 2, 2] * x2 + q_s[s, 2]
            s += 1
        else:
            y0 = Phi[0, 0] * x0 + Phi[0, 1] * x1 + Phi[0, 2] * x2 + Gamma[0] * r
            y1 = Phi[1, 0] * x0 + Phi[1, 1] * x1 + Phi[1, 2] * x2 + Gamma[1] * r
            y2 = Phi[2, 0] * x0 + Phi[2, 1] * x1 + Phi[2, 2] * x2 + Gamma[2] * r
        x0, x1, x2 = y0, y1, y2
    return total


def _own(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    for a in arrays:
        a.setflags(write=False)
    return arrays


def closed_loop_run(Phi: np.ndarray, Gamma: np.ndarray, times_s: np.ndarray,
                    values_mps: np.ndarray, t_s: np.ndarray, split: np.ndarray,
                    P_s: np.ndarray, q_s: np.ndarray, K: np.ndarray, A: np.ndarray,
                    B: np.ndarray, zmp_sign: float, weight_n: float,
                    half_span_m: float) -> tuple[tuple[np.ndarray, ...], bool]:
    """The closed loop from rest and its series, read-only; and whether all are finite.

    ``x[k+1] = Phi x[k] + Gamma v_des[k]``, or ``P_s[i] x[k] + q_s[i]`` at the i-th sample
    in ``split`` (one the command changes inside), from x[0] = 0; then u = K (x_d - x)
    (eq. (18)), the cart acceleration (A x + B u)_1 (eq. (2)) and the ZMP s tau / (M g)
    (eq. (3)) at every sample.

    Args:
        Phi: (3, 3) e^(Acl dt).
        Gamma: (3,) the exact zero-order-hold input vector of v_des.
        times_s: the command's breakpoint times [s].
        values_mps: its values from each breakpoint on [m/s].
        t_s: (n,) the uniform grid [s].
        split: ascending indices of the samples a breakpoint splits.
        P_s: (len(split), 3, 3) their affine maps' matrices.
        q_s: (len(split), 3) their offsets.
        K: (2, 3) gain of u = K (x_d - x), x_d = [v_des, 0, 0].
        A: the axis model's A of eq. (2) (only its first row is read).
        B: its B (only the first row is read).
        zmp_sign: s of eq. (3), p = s tau / (M g): -1 pitch, +1 roll.
        weight_n: M g of eq. (3) [N].
        half_span_m: the support polygon's half span [m].

    Returns:
        (v_des, v, phi, phi_dot, f, tau, accel, zmp, zmp_norm), and False if some value may
        be non-finite (check them exactly then).
    """
    n = t_s.shape[0]
    out = tuple(np.empty(n) for _ in range(9))
    c = np.ascontiguousarray
    total = _closed_loop(c(Phi, dtype=float), c(Gamma, dtype=float), c(times_s, dtype=float),
                         c(values_mps, dtype=float), c(t_s, dtype=float),
                         c(split, dtype=np.int64), c(P_s, dtype=float).reshape(-1, 3, 3),
                         c(q_s, dtype=float).reshape(-1, 3), c(K, dtype=float),
                         c(A[0], dtype=float), c(B[0], dtype=float), float(zmp_sign),
                         float(weight_n), float(half_span_m), *out)
    return _own(*out), bool(math.isfinite(total))


@njit(cache=True, nogil=True, error_model="numpy")
def _floor_traction(tau, f, accel, sign, h_p, cart_term, weight, half, longitudinal,  # noqa: ANN001, ANN202
                    load_per_m, front_m, load_n, mu, cap, zmp_floor_norm, normal_load,
                    required, available, ratio):
    for k in range(tau.shape[0]):
        p = (sign * tau[k] - h_p * f[k] + cart_term * accel[k]) / weight
        zmp_floor_norm[k] = p / half
        load = load_per_m * (front_m - p) if longitudinal else load_n
        need = abs(f[k])
        have = mu * (0.0 if load <= 0.0 else load)  # np.maximum(load, 0.0), NaN kept
        normal_load[k], required[k], available[k] = load, need, have
        if have > 0.0:
            r = need / have
        else:
            r = np.inf if need > 0.0 else 0.0
        ratio[k] = r if not r > cap else cap  # np.minimum(r, cap), NaN kept


def floor_traction(tau_nm: np.ndarray, f_n: np.ndarray, accel_mps2: np.ndarray,
                   sign: float, pivot_height_m: float, cart_term_kg_m: float,
                   weight_n: float, half_span_m: float, longitudinal: bool,
                   load_per_m: float, front_x_m: float, mu: float,
                   cap: float) -> tuple[np.ndarray, ...]:
    """(zmp_floor_norm, normal_load_n, required_n, available_n, traction_ratio), read-only.

    The floor ZMP ``p = (s tau - h_p f + (h_p - h_c) m_c a) / N`` (docs/model.md, 13) over
    the half span, and the traction of docs/model.md 14: the driven axle's load
    ``N / (x_f - x_r) (x_f - p)`` (``longitudinal``) or the whole N, ``|f|`` against
    ``mu max(load, 0)``, the ratio capped at ``cap``.

    Args:
        tau_nm: (n,) pivot torque of the linear model [N m].
        f_n: (n,) cart force [N].
        accel_mps2: (n,) cart acceleration [m/s^2].
        sign: s of eq. (3).
        pivot_height_m: h_p [m].
        cart_term_kg_m: (h_p - h_c) m_c [kg m].
        weight_n: N = (m_p + m_c) g, the vertical ground force [N].
        half_span_m: the support polygon's half span [m].
        longitudinal: the pitch axis' driven rear axle (else the roll axis' four tyres).
        load_per_m: N / (x_f - x_r) [N/m] (longitudinal only).
        front_x_m: x_f, the casters [m] (longitudinal only).
        mu: tyre-floor friction coefficient [-].
        cap: largest ratio reported [-].
    """
    n = tau_nm.shape[0]
    out = tuple(np.empty(n) for _ in range(5))
    c = np.ascontiguousarray
    _floor_traction(c(tau_nm, dtype=float), c(f_n, dtype=float), c(accel_mps2, dtype=float),
                    float(sign), float(pivot_height_m), float(cart_term_kg_m), float(weight_n),
                    float(half_span_m), bool(longitudinal), float(load_per_m),
                    float(front_x_m), float(weight_n), float(mu), float(cap), *out)
    return _own(*out)
