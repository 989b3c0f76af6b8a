"""Linear closed-loop simulation of u = K (x_d - x), eq. (18), for a velocity command.

The command is piecewise constant, so the closed loop ``x' = (A - B K) x + B K e1 v_des`` is
discretized exactly (zero-order hold, matrix exponential) over each sample; a breakpoint that
falls between two samples splits that sample into two exact sub-steps. The series are the
exact continuous-time solution at the sample instants.

The recursion runs in a small numba kernel (``compiled=True``, the default); the plain Python
loop is kept as the readable reference (``compiled=False``), and the tests hold them together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.linalg import expm

from kdmr_core.arrays import frozen
from kdmr_core.axis_kernels import closed_loop_run
from kdmr_core.axis_limits import AxisLimits
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.floor import axis_sign
from kdmr_core.kept import KeptByValue
from kdmr_core.lqr import LqrDesign
from kdmr_core.plant import Axis, Plant, linear_model, zmp_m


@dataclass(frozen=True)
class AxisSeries:
    """The time series every closed loop of one axis has, all sampled at ``t_s``.

    The exact linear loop (:class:`AxisResponse`) and the clipped, time-stepped one
    (:class:`kdmr_core.axis_loop.AxisLoopResponse`) both carry these, so the metrics, the
    decimation and the export read one set of names.

    Attributes:
        axis: "pitch" or "roll".
        t_s: sample times [s].
        v_mps, v_des_mps: cart velocity and its command [m/s].
        accel_mps2: cart acceleration dv/dt [m/s^2].
        phi_rad, phi_dot_radps: pendulum angle [rad] and rate [rad/s].
        f_n, tau_nm: cart force [N] and pivot torque [N m] (the applied ones).
        zmp_m: ZMP relative to the pivot, eq. (3) [m].
        zmp_norm: ZMP over the support polygon's half span [-].
    """

    axis: Axis
    t_s: np.ndarray
    v_mps: np.ndarray
    v_des_mps: np.ndarray
    accel_mps2: np.ndarray
    phi_rad: np.ndarray
    phi_dot_radps: np.ndarray
    f_n: np.ndarray
    tau_nm: np.ndarray
    zmp_m: np.ndarray
    zmp_norm: np.ndarray


@dataclass(frozen=True)
class AxisResponse(AxisSeries):
    """One axis' closed loop: the :class:`AxisSeries`, and its limits once computed.

    Attributes:
        limits: what the real machine's limits add (floor ZMP, traction, clipping, the
            nonlinear check; :class:`kdmr_core.axis_limits.AxisLimits`), once a run has
            computed them; None for the paper's model alone.
    """

    limits: AxisLimits | None = None


def time_grid(duration_s: float, dt_s: float) -> np.ndarray:
    """Sample times 0, dt, ..., duration; duration must be a whole number of steps."""
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise ParameterError("dt_s", f"must be a finite number > 0, got {dt_s!r}")
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ParameterError("duration_s", f"must be a finite number > 0, got {duration_s!r}")
    n = round(duration_s / dt_s)
    if n < 1 or abs(n * dt_s - duration_s) > 1e-9 * max(1.0, duration_s):
        raise ParameterError("duration_s", f"must be a whole number of dt_s = {dt_s} s steps")
    return np.arange(n + 1) * dt_s


#: Zero-order-hold maps kept by value (Acl, b, h): a slider move that leaves an axis' loop
#: alone, and every run of a study with the same gain and plant, reuse its matrix exponential.
_ZOH_KEPT: KeptByValue[tuple[np.ndarray, np.ndarray]] = KeptByValue(256)


def _zoh(Acl: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Phi = e^(Acl h), Gamma = int_0^h e^(Acl s) ds b, from one augmented exponential.

    Kept by value (:data:`_ZOH_KEPT`); the caller gets its own copies (writable, as the
    compiled loops' signatures expect).
    """
    Acl, b = np.ascontiguousarray(Acl, dtype=float), np.ascontiguousarray(b, dtype=float)
    Phi, Gamma = _ZOH_KEPT.get((Acl.shape, Acl.tobytes(), b.tobytes(), float(h)),
                               lambda: _zoh_of(Acl, b, h))
    return Phi.copy(), Gamma.copy()


def _zoh_of(Acl: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    n = Acl.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = Acl
    aug[:n, n] = b
    e = expm(aug * h)
    return frozen(e[:n, :n]), frozen(e[:n, n])


@njit(cache=True, nogil=True)
def _propagate(Phi, Gamma, r, special, P_s, q_s, x):  # noqa: ANN001, ANN202
    """x[k+1] = Phi x[k] + Gamma r[k], or the affine map (P_s, q_s)[special[k]] if >= 0."""
    for k in range(x.shape[0] - 1):
        j = special[k]
        for i in range(3):
            if j >= 0:
                x[k + 1, i] = (P_s[j, i, 0] * x[k, 0] + P_s[j, i, 1] * x[k, 1]
                               + P_s[j, i, 2] * x[k, 2] + q_s[j, i])
            else:
                x[k + 1, i] = (Phi[i, 0] * x[k, 0] + Phi[i, 1] * x[k, 1] + Phi[i, 2] * x[k, 2]
                               + Gamma[i] * r[k])


def _special_maps(Acl: np.ndarray, b: np.ndarray, command: VelocityCommand,
                  t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples a breakpoint splits (ascending) and each one's affine map x -> P x + q.

    Each split sample is folded into one exact map: zero-order-hold sub-steps between its
    breakpoints.
    """
    n = len(t_s)
    maps_P: list[np.ndarray] = []
    maps_q: list[np.ndarray] = []
    breaks = np.asarray(command.times_s, dtype=float)
    ks = np.searchsorted(t_s, breaks, side="right") - 1  # the sample each breakpoint is in
    split = sorted({int(k) for k, tb in zip(ks, breaks, strict=True)
                    if 0 <= k < n - 1 and tb > t_s[k]})
    for k in split:
        t0, t1 = t_s[k], t_s[k + 1]
        P, q = np.eye(3), np.zeros(3)
        tau, r = float(t0), float(command.sample(t_s[k:k + 1])[0])
        for j in np.flatnonzero((breaks > t0) & (breaks < t1)):
            Pj, Gj = _zoh(Acl, b, float(breaks[j] - tau))
            P, q = Pj @ P, Pj @ q + Gj * r
            tau, r = float(breaks[j]), command.values_mps[j]
        Pj, Gj = _zoh(Acl, b, float(t1 - tau))
        maps_P.append(Pj @ P)
        maps_q.append(Pj @ q + Gj * r)
    return (np.array(split, dtype=np.int64), np.array(maps_P).reshape(-1, 3, 3),
            np.array(maps_q).reshape(-1, 3))


def _states_compiled(Acl: np.ndarray, b: np.ndarray, Phi: np.ndarray, Gamma: np.ndarray,
                     command: VelocityCommand, t_s: np.ndarray,
                     v_des: np.ndarray) -> np.ndarray:
    """The reference loop's recursion, compiled (split samples as one affine map each).

    :func:`closed_loop` runs the same recursion fused with the series; this is its
    reference (``tests/test_axis_kernels.py``).
    """
    split, maps_P, maps_q = _special_maps(Acl, b, command, t_s)
    special = np.full(len(t_s), -1, dtype=np.int64)
    special[split] = np.arange(len(split))
    x = np.zeros((len(t_s), 3))
    _propagate(Phi, Gamma, np.ascontiguousarray(v_des, dtype=float), special, maps_P, maps_q,
               x)
    return x


def closed_loop(plant: Plant, axis: Axis, design: LqrDesign, command: VelocityCommand,
                t_s: np.ndarray) -> tuple[AxisResponse, bool]:
    """:func:`simulate_axis`'s compiled response, and False if a series may be non-finite.

    One compiled pass makes the recursion and every series
    (:func:`kdmr_core.axis_kernels.closed_loop_run`); the flag lets a caller skip the exact
    finiteness check (:func:`kdmr_core.axis_run.check_finite`) when it is True.
    """
    A, B = linear_model(plant, axis)
    K = np.asarray(design.K)
    Acl = A - B @ K
    b = B @ K[:, 0]  # x_d = [v_des, 0, 0], so only K's first column drives the loop
    Phi, Gamma = _zoh(Acl, b, float(t_s[1] - t_s[0]))
    split, maps_P, maps_q = _special_maps(Acl, b, command, t_s)
    (v_des, v, phi, phi_dot, f, tau, accel, zmp, zmp_norm), finite = closed_loop_run(
        Phi, Gamma, np.asarray(command.times_s, dtype=float),
        np.asarray(command.values_mps, dtype=float), t_s, split, maps_P, maps_q, K, A, B,
        axis_sign(axis), plant.total_mass_kg * plant.g_mps2, plant.half_span_m(axis))
    return AxisResponse(axis, frozen(t_s), v, v_des, accel, phi, phi_dot, f, tau, zmp,
                        zmp_norm), finite


def simulate_axis(plant: Plant, axis: Axis, design: LqrDesign,
                  command: VelocityCommand, t_s: np.ndarray,
                  compiled: bool = True) -> AxisResponse:
    """Simulate one axis from rest (x = 0) on the uniform grid ``t_s``."""
    if compiled:
        return closed_loop(plant, axis, design, command, t_s)[0]
    A, B = linear_model(plant, axis)
    K = np.asarray(design.K)
    Acl = A - B @ K
    b = B @ K[:, 0]  # x_d = [v_des, 0, 0], so only K's first column drives the loop
    dt = float(t_s[1] - t_s[0])
    Phi, Gamma = _zoh(Acl, b, dt)
    breaks = np.asarray(command.times_s, dtype=float)
    v_des = command.sample(t_s)

    x = np.zeros((len(t_s), 3))
    xk = np.zeros(3)
    j = 0  # next breakpoint to pass
    for k in range(len(t_s) - 1):
        t0, t1 = t_s[k], t_s[k + 1]
        while j < len(breaks) and breaks[j] <= t0:
            j += 1
        r = v_des[k]
        if j < len(breaks) and breaks[j] < t1:  # the command changes inside this sample
            tau = t0
            while j < len(breaks) and breaks[j] < t1:
                P, G = _zoh(Acl, b, float(breaks[j] - tau))
                xk = P @ xk + G * r
                tau, r = float(breaks[j]), command.values_mps[j]
                j += 1
            P, G = _zoh(Acl, b, float(t1 - tau))
            xk = P @ xk + G * r
        else:
            xk = Phi @ xk + Gamma * r
        x[k + 1] = xk
    return _response(plant, axis, A, B, K, t_s, v_des, x)


def _response(plant: Plant, axis: Axis, A: np.ndarray, B: np.ndarray, K: np.ndarray,
              t_s: np.ndarray, v_des: np.ndarray, x: np.ndarray) -> AxisResponse:
    v, phi, phi_dot = (np.ascontiguousarray(x[:, i]) for i in range(3))
    # u = K (x_d - x), column by column ((n, 3) @ (3, 2) products are slow on these shapes)
    f = K[0, 0] * (v_des - v) - K[0, 1] * phi - K[0, 2] * phi_dot
    tau = K[1, 0] * (v_des - v) - K[1, 1] * phi - K[1, 2] * phi_dot
    return axis_response(plant, axis, A, B, t_s, v_des, x, f, tau)


def axis_response(plant: Plant, axis: Axis, A: np.ndarray, B: np.ndarray, t_s: np.ndarray,
                  v_des: np.ndarray, x: np.ndarray, f: np.ndarray,
                  tau: np.ndarray) -> AxisResponse:
    """The response's series from the states ``x`` (n, 3) and the inputs in force at t_s.

    The acceleration is eq. (2)'s first row with those inputs, the ZMP eq. (3)'s.
    """
    v, phi, phi_dot = (np.ascontiguousarray(x[:, i]) for i in range(3))
    accel = A[0, 0] * v + A[0, 1] * phi + A[0, 2] * phi_dot + B[0, 0] * f + B[0, 1] * tau
    zmp = zmp_m(plant, axis, tau)
    return AxisResponse(
        axis=axis,
        t_s=frozen(t_s),
        v_mps=frozen(v),
        v_des_mps=frozen(v_des),
        accel_mps2=frozen(accel),
        phi_rad=frozen(phi),
        phi_dot_radps=frozen(phi_dot),
        f_n=frozen(f),
        tau_nm=frozen(tau),
        zmp_m=frozen(zmp),
        zmp_norm=frozen(zmp / plant.half_span_m(axis)),
    )
