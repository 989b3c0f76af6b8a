"""Compiled twins of an axis' series arithmetic, bit for bit the numpy expressions.

Two passes over a run's samples that numpy makes in ~20 array operations and as many
temporaries each:

* :func:`closed_loop_series`: from the closed loop's states x = [v, phi, phi_dot] the inputs
  u = K (x_d - x) of eq. (18), the cart acceleration (A x + B u)_1 of eq. (2) and the ZMP of
  eq. (3) (:func:`kdmr_core.simulate.simulate_axis`'s reference ``_response``);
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

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _closed_loop(x, v_des, K, A0, B0, zmp_sign, weight, half, v, phi, phi_dot, f, tau,  # noqa: ANN001, ANN202
                 accel, zmp, zmp_norm):
    for k in range(x.shape[0]):
        vk, pk, wk = x[k, 0], x[k, 1], x[k, 2]
        e = v_des[k] - vk
        fk = K[0, 0] * e - K[0, 1] * pk - K[0, 2] * wk
        tk = K[1, 0] * e - K[1, 1] * pk - K[1, 2] * wk
        v[k], phi[k], phi_dot[k], f[k], tau[k] = vk, pk, wk, fk, tk
        accel[k] = A0[0] * vk + A0[1] * pk + A0[2] * wk + B0[0] * fk + B0[1] * tk
        z = zmp_sign * tk / weight
        zmp[k] = z
        zmp_norm[k] = z / half


def _own(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    for a in arrays:
        a.setflags(write=False)
    return arrays


def closed_loop_series(x: np.ndarray, v_des: np.ndarray, K: np.ndarray, A: np.ndarray,
                       B: np.ndarray, zmp_sign: float, weight_n: float,
                       half_span_m: float) -> tuple[np.ndarray, ...]:
    """(v, phi, phi_dot, f, tau, accel, zmp, zmp_norm), read-only, from the states.

    Args:
        x: (n, 3) states [v_mps, phi_rad, phi_dot_radps].
        v_des: (n,) commanded velocity [m/s].
        K: (2, 3) gain of u = K (x_d - x), x_d = [v_des, 0, 0].
        A: the axis model's A of eq. (2) (only its first row is read).
        B: its B (only the first row is read).
        zmp_sign: s of eq. (3), p = s tau / (M g): -1 pitch, +1 roll.
        weight_n: M g of eq. (3) [N].
        half_span_m: the support polygon's half span [m].
    """
    n = x.shape[0]
    out = tuple(np.empty(n) for _ in range(8))
    _closed_loop(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(v_des, dtype=float),
                 np.ascontiguousarray(K, dtype=float), np.ascontiguousarray(A[0], dtype=float),
                 np.ascontiguousarray(B[0], dtype=float), float(zmp_sign), float(weight_n),
                 float(half_span_m), *out)
    return _own(*out)


@njit(cache=True, nogil=True)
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
