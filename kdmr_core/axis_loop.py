"""One axis' cart + pendulum under clipped state feedback, time-stepped (docs/model.md, 15).

What :func:`kdmr_core.simulate.simulate_axis` leaves out, in one compiled loop:

* actuator limits: ``u = clip(K (x_d - x))`` with f in [-f_max, f_max] [N] and tau in
  [-tau_max, tau_max] [N m] (``inf``: unlimited), x_d = [v_des(t), 0, 0] (eq. (18));
* the nonlinear pendulum: the plant is eq. (2)'s ``A x + B u`` or the full equations of
  docs/model.md section 1 (:func:`kdmr_core.plant.nonlinear_derivative`, pitch and roll sign
  conventions);
* a sampled controller: continuous, or evaluated every ``control_dt_s`` from t = 0 and held
  (zero-order hold) in between.

Integration: classical RK4 in equal steps of at most ``max_step_s`` that end on every event
(output sample, command breakpoint, control instant), so the right-hand side is smooth within
a step and RK4 keeps its fourth order; the one exception is a continuous controller crossing a
clip inside a step, where the kink costs one O(h^2) local error per crossing. The default step
is ``min(dt, 0.05 / rho)`` with rho the largest |eigenvalue| of the closed and the open loop
(the open loop rules while an input is clipped), which bounds RK4's relative error per step
by 0.05^5 / 120 ~ 3e-9 on the linear modes (measured errors: tests/test_axis_loop.py).

The series are sampled on the output grid; f and tau at a sample are the inputs in force right
after it (a control update or a breakpoint at that instant applies), like simulate_axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from kdmr_core.arrays import frozen
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.floor import PIVOT_PLANE, FloorGeometry, cart_pendulum_zmp_m
from kdmr_core.plant import Axis, Plant, linear_model
from kdmr_core.simulate import AxisResponse, AxisSeries

#: Default step: at most this over the fastest linear mode's |eigenvalue| [rad].
STEP_FRACTION = 0.05
#: Most RK4 steps in one run (they bound its cost).
STEPS_MAX = 5_000_000
STATUS_OK, STATUS_DIVERGED, STATUS_FELL = 0, 1, 2
_STATUS_TEXT = {STATUS_DIVERGED: "the state became non-finite",
                STATUS_FELL: "the pendulum fell past horizontal (|phi| >= 90 deg)"}


@njit(cache=True, inline="always", error_model="numpy")
def rhs(x0, x1, x2, f, tau, A, B, nonlinear, s, mc, mp, ln, g):  # noqa: ANN001, ANN201
    """dx/dt at state (v, phi, phi_dot) and input (f, tau); ``s`` = +1 pitch, -1 roll.

    The nonlinear branch solves ``M(phi) [v', phi''] = rhs`` of docs/model.md section 1 in the
    pitch convention, reached from roll through phi_y' = -phi_x, tau_y' = -tau_x.
    """
    if not nonlinear:
        return (A[0, 0] * x0 + A[0, 1] * x1 + A[0, 2] * x2 + B[0, 0] * f + B[0, 1] * tau,
                A[1, 0] * x0 + A[1, 1] * x1 + A[1, 2] * x2 + B[1, 0] * f + B[1, 1] * tau,
                A[2, 0] * x0 + A[2, 1] * x1 + A[2, 2] * x2 + B[2, 0] * f + B[2, 1] * tau)
    phi, w, tq = s * x1, s * x2, s * tau
    c, sn = math.cos(phi), math.sin(phi)
    r1 = f + mp * ln * sn * w * w
    r2 = tq + mp * g * ln * sn
    m11, m12, m22 = mc + mp, mp * ln * c, mp * ln * ln
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, x2, s * (m11 * r2 - m12 * r1) / det


@njit(cache=True, inline="always", error_model="numpy")
def _control(K, vd, x0, x1, x2, fmax, tmax):  # noqa: ANN001, ANN202
    """(f demand, tau demand, f, tau) of u = clip(K (x_d - x))."""
    e0 = vd - x0
    fd = K[0, 0] * e0 - K[0, 1] * x1 - K[0, 2] * x2
    td = K[1, 0] * e0 - K[1, 1] * x1 - K[1, 2] * x2
    return fd, td, min(max(fd, -fmax), fmax), min(max(td, -tmax), tmax)


@njit(cache=True, error_model="numpy")
def _run(A, B, K, nonlinear, s, mc, mp, ln, g, fmax, tmax, brk_t, brk_v, ctrl_dt,  # noqa: ANN001, ANN201
         dt, n, h_max, out_x, out_u, out_ud, out_dx, stats):
    """The loop; fills out_* (n + 1 rows) and stats (6,).

    stats = [sat f, sat tau, status, valid, t, sat f or tau], the times in s.
    """
    x0 = x1 = x2 = 0.0
    nb = brk_t.shape[0]
    jb, jc, k = 0, 0, 0
    vd = 0.0
    zoh = ctrl_dt > 0.0
    eps = 1e-9 * dt
    fd = td = f = tau = 0.0
    sat_f = sat_t = sat_any = 0.0
    status = 0
    t = 0.0
    while True:
        while jb < nb and brk_t[jb] <= t + eps:  # breakpoints at t apply now
            vd = brk_v[jb]
            jb += 1
        if zoh:
            if jc * ctrl_dt <= t + eps:  # a control instant: sample and hold
                fd, td, f, tau = _control(K, vd, x0, x1, x2, fmax, tmax)
                while jc * ctrl_dt <= t + eps:
                    jc += 1
        else:
            fd, td, f, tau = _control(K, vd, x0, x1, x2, fmax, tmax)
        if abs(t - k * dt) <= eps:  # an output sample
            d0, d1, d2 = rhs(x0, x1, x2, f, tau, A, B, nonlinear, s, mc, mp, ln, g)
            out_x[k, 0], out_x[k, 1], out_x[k, 2] = x0, x1, x2
            out_u[k, 0], out_u[k, 1] = f, tau
            out_ud[k, 0], out_ud[k, 1] = fd, td
            out_dx[k, 0], out_dx[k, 1], out_dx[k, 2] = d0, d1, d2
            if k == n:
                break
            k += 1
        t_next = k * dt
        if jb < nb and brk_t[jb] < t_next - eps:
            t_next = brk_t[jb]
        if zoh and jc * ctrl_dt < t_next - eps:
            t_next = jc * ctrl_dt
        m = max(1, int(math.ceil((t_next - t) / h_max - 1e-9)))
        h = (t_next - t) / m
        if zoh:
            if abs(fd) > fmax:
                sat_f += t_next - t
            if abs(td) > tmax:
                sat_t += t_next - t
            if abs(fd) > fmax or abs(td) > tmax:
                sat_any += t_next - t
        for _ in range(m):
            if not zoh:  # demand at the step's start decides its saturation
                fd, td, f, tau = _control(K, vd, x0, x1, x2, fmax, tmax)
                if abs(fd) > fmax:
                    sat_f += h
                if abs(td) > tmax:
                    sat_t += h
                if abs(fd) > fmax or abs(td) > tmax:
                    sat_any += h
            a0, a1, a2 = rhs(x0, x1, x2, f, tau, A, B, nonlinear, s, mc, mp, ln, g)
            y0, y1, y2 = x0 + 0.5 * h * a0, x1 + 0.5 * h * a1, x2 + 0.5 * h * a2
            if not zoh:
                _, _, f, tau = _control(K, vd, y0, y1, y2, fmax, tmax)
            b0, b1, b2 = rhs(y0, y1, y2, f, tau, A, B, nonlinear, s, mc, mp, ln, g)
            y0, y1, y2 = x0 + 0.5 * h * b0, x1 + 0.5 * h * b1, x2 + 0.5 * h * b2
            if not zoh:
                _, _, f, tau = _control(K, vd, y0, y1, y2, fmax, tmax)
            c0, c1, c2 = rhs(y0, y1, y2, f, tau, A, B, nonlinear, s, mc, mp, ln, g)
            y0, y1, y2 = x0 + h * c0, x1 + h * c1, x2 + h * c2
            if not zoh:
                _, _, f, tau = _control(K, vd, y0, y1, y2, fmax, tmax)
            e0, e1, e2 = rhs(y0, y1, y2, f, tau, A, B, nonlinear, s, mc, mp, ln, g)
            x0 += h / 6.0 * (a0 + 2.0 * b0 + 2.0 * c0 + e0)
            x1 += h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
            x2 += h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
        t = t_next
        if not (math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2)):
            status = 1
            break
        if abs(x1) >= 0.5 * math.pi:
            status = 2
            break
    stats[0], stats[1], stats[2], stats[3] = sat_f, sat_t, status, k if status else n + 1
    stats[4], stats[5] = t, sat_any


@dataclass(frozen=True)
class AxisLoopResponse(AxisSeries):
    """Time series of one axis under :func:`simulate_axis_loop`, sampled at ``t_s``.

    The :class:`~kdmr_core.simulate.AxisSeries` (``f_n``, ``tau_nm`` the applied, clipped
    inputs; ``zmp_m``, ``zmp_norm`` in the pivot plane, eq. (3), nonlinear: s tau / N), and
    what the time-stepped loop adds. Samples past ``valid`` (after a fall or a blow-up) hold
    the last valid one.

    Attributes:
        nonlinear: the plant was the nonlinear one.
        phi_ddot_radps2: pendulum acceleration [rad/s^2].
        f_demand_n, tau_demand_nm: what the feedback asked for, before clipping.
        vertical_force_n: floor's vertical force N (M g when linear) [N].
        zmp_floor_m, zmp_floor_norm: ZMP on the floor (docs/model.md 13) [m], [-].
        saturated_time_f_s, saturated_time_tau_s: time each demand exceeded its limit [s].
        saturated_time_either_s: time either demand exceeded its limit [s].
        status: "ok", or why the loop stopped and when.
        valid: number of valid samples.
    """

    nonlinear: bool
    phi_ddot_radps2: np.ndarray
    f_demand_n: np.ndarray
    tau_demand_nm: np.ndarray
    vertical_force_n: np.ndarray
    zmp_floor_m: np.ndarray
    zmp_floor_norm: np.ndarray
    saturated_time_f_s: float
    saturated_time_tau_s: float
    saturated_time_either_s: float
    status: str
    valid: int

    @property
    def saturated_time_s(self) -> tuple[float, float]:
        """(f, tau): time each input spent saturated [s]."""
        return self.saturated_time_f_s, self.saturated_time_tau_s

    def as_axis_response(self) -> AxisResponse:
        """The series :mod:`kdmr_core.simulate` has, with the pivot-plane ZMP."""
        return AxisResponse(**{f.name: getattr(self, f.name) for f in fields(AxisSeries)})


def _limit(value: float, field: str) -> float:
    v = float(value)
    if math.isnan(v) or v < 0.0:
        raise ParameterError(field, f"must be >= 0 (inf: unlimited), got {value!r}")
    return v


def default_max_step_s(plant: Plant, axis: Axis, K: np.ndarray, dt_s: float) -> float:
    """min(dt, STEP_FRACTION / rho), rho the largest |eigenvalue| of A - B K and of A [s]."""
    A, B = linear_model(plant, axis)
    rho = max(float(np.abs(np.linalg.eigvals(A - B @ K)).max()),
              float(np.abs(np.linalg.eigvals(A)).max()))
    return dt_s if rho == 0.0 else min(dt_s, STEP_FRACTION / rho)


def simulate_axis_loop(plant: Plant, axis: Axis, K: np.ndarray,
                       command: VelocityCommand, t_s: np.ndarray, *,
                       f_max_n: float = math.inf, tau_max_nm: float = math.inf,
                       nonlinear: bool = False, control_dt_s: float | None = None,
                       floor: FloorGeometry = PIVOT_PLANE,
                       max_step_s: float | None = None) -> AxisLoopResponse:
    """Simulate one axis from rest under u = clip(K (x_d - x)) on the grid ``t_s``.

    Args:
        plant: masses, length, g and half spans.
        axis: "pitch" or "roll".
        K: 2x3 feedback gain, u = K (x_d - x) (continuous or discrete design).
        command: the velocity command.
        t_s: uniform output grid from 0 (:func:`kdmr_core.simulate.time_grid`) [s].
        f_max_n: force limit, >= 0, ``inf`` for none [N].
        tau_max_nm: torque limit, >= 0, ``inf`` for none [N m].
        nonlinear: integrate the nonlinear pendulum instead of eq. (2).
        control_dt_s: sample-and-hold period of the controller [s]; None: continuous.
        floor: pivot and cart CoM heights for the floor ZMP.
        max_step_s: longest RK4 step [s]; None: :func:`default_max_step_s`.

    Raises:
        ParameterError: a bad limit, period, step, gain or grid, named.
    """
    Km = np.ascontiguousarray(K, dtype=float)
    if Km.shape != (2, 3) or not np.all(np.isfinite(Km)):
        raise ParameterError("K", f"must be a finite 2x3 gain, got shape {Km.shape}")
    t = np.asarray(t_s, dtype=float)
    n = len(t) - 1
    dt = float(t[1] - t[0]) if n >= 1 else 0.0
    if n < 1 or t[0] != 0.0 or not dt > 0 or np.abs(np.diff(t) - dt).max() > 1e-9 * dt:
        raise ParameterError("t_s", "must be a uniform grid from 0 with at least two samples")
    fmax, tmax = _limit(f_max_n, "f_max_n"), _limit(tau_max_nm, "tau_max_nm")
    if control_dt_s is not None and not (math.isfinite(control_dt_s) and control_dt_s > 0):
        raise ParameterError("control_dt_s", f"must be a finite number > 0, got {control_dt_s!r}")
    if control_dt_s is not None and t[-1] / control_dt_s > STEPS_MAX:
        raise ParameterError("control_dt_s", f"{t[-1] / control_dt_s:.3g} control updates: at "
                                             f"most {STEPS_MAX}")
    h_max = default_max_step_s(plant, axis, Km, dt) if max_step_s is None else max_step_s
    if not (math.isfinite(h_max) and h_max > 0):
        raise ParameterError("max_step_s", f"must be a finite number > 0, got {max_step_s!r}")
    if t[-1] / h_max > STEPS_MAX:
        raise ParameterError("max_step_s", f"{t[-1] / h_max:.3g} RK4 steps: at most "
                                           f"{STEPS_MAX} (the loop's fastest mode is too fast)")
    A, B = linear_model(plant, axis)
    out_x, out_dx = np.empty((n + 1, 3)), np.empty((n + 1, 3))
    out_u, out_ud = np.empty((n + 1, 2)), np.empty((n + 1, 2))
    stats = np.zeros(6)
    _run(A, B, Km, bool(nonlinear), 1.0 if axis == "pitch" else -1.0, plant.m_c_kg,
         plant.m_p_kg, plant.l_m, plant.g_mps2, fmax, tmax,
         np.asarray(command.times_s, dtype=float), np.asarray(command.values_mps, dtype=float),
         0.0 if control_dt_s is None else float(control_dt_s), dt, n, float(h_max),
         out_x, out_u, out_ud, out_dx, stats)
    valid, code = int(stats[3]), int(stats[2])
    status = "ok"
    if code:
        status = f"stopped at t = {stats[4]:.4f} s: {_STATUS_TEXT[code]}"
        for a in (out_x, out_u, out_ud, out_dx):
            a[valid:] = a[valid - 1]
    return _response(plant, axis, bool(nonlinear), floor, t, command.sample(t), out_x, out_u,
                     out_ud, out_dx, (float(stats[0]), float(stats[1]), float(stats[5])),
                     status, valid)


def _response(plant: Plant, axis: Axis, nonlinear: bool, floor: FloorGeometry,
              t: np.ndarray, v_des: np.ndarray, x: np.ndarray, u: np.ndarray,
              ud: np.ndarray, dx: np.ndarray, saturated: tuple[float, float, float],
              status: str, valid: int) -> AxisLoopResponse:
    mc, mp = plant.m_c_kg, plant.m_p_kg
    v, phi, phi_dot = (np.ascontiguousarray(x[:, i]) for i in range(3))
    accel, phi_ddot = np.ascontiguousarray(dx[:, 0]), np.ascontiguousarray(dx[:, 2])
    f, tau = np.ascontiguousarray(u[:, 0]), np.ascontiguousarray(u[:, 1])
    if nonlinear:
        vertical = (mc + mp) * plant.g_mps2 - mp * plant.l_m * (
            np.sin(phi) * phi_ddot + np.cos(phi) * phi_dot**2)
        zmp = cart_pendulum_zmp_m(axis, tau, f, accel, mc, mp, plant.g_mps2, PIVOT_PLANE,
                                  vertical)
        zmp_floor = cart_pendulum_zmp_m(axis, tau, f, accel, mc, mp, plant.g_mps2, floor,
                                        vertical)
    else:
        vertical = np.full_like(v, (mp + mc) * plant.g_mps2)
        zmp = cart_pendulum_zmp_m(axis, tau, f, accel, mc, mp, plant.g_mps2, PIVOT_PLANE)
        zmp_floor = cart_pendulum_zmp_m(axis, tau, f, accel, mc, mp, plant.g_mps2, floor)
    half = plant.half_span_m(axis)
    return AxisLoopResponse(
        axis=axis, nonlinear=nonlinear, t_s=frozen(t), v_mps=frozen(v),
        v_des_mps=frozen(v_des), accel_mps2=frozen(accel), phi_rad=frozen(phi),
        phi_dot_radps=frozen(phi_dot), phi_ddot_radps2=frozen(phi_ddot), f_n=frozen(f),
        tau_nm=frozen(tau), f_demand_n=frozen(ud[:, 0]), tau_demand_nm=frozen(ud[:, 1]),
        vertical_force_n=frozen(vertical), zmp_m=frozen(zmp), zmp_norm=frozen(zmp / half),
        zmp_floor_m=frozen(zmp_floor), zmp_floor_norm=frozen(zmp_floor / half),
        saturated_time_f_s=saturated[0], saturated_time_tau_s=saturated[1],
        saturated_time_either_s=saturated[2], status=status, valid=valid)


def nonlinear_zmp_deviation(nonlinear: AxisLoopResponse, linear: AxisLoopResponse) -> float:
    """Peak |ZMP_nonlinear - ZMP_linear| on the floor, over the half span [-].

    The two runs share plant, gains, limits, command, floor and grid and differ only in the
    plant's equations; compared over the samples both have valid.

    Raises:
        ParameterError: the runs are not a nonlinear and a linear one on the same grid.
    """
    if not nonlinear.nonlinear or linear.nonlinear:
        raise ParameterError("nonlinear", "needs a nonlinear run and a linear one, in order")
    if nonlinear.t_s.shape != linear.t_s.shape or not np.array_equal(nonlinear.t_s,
                                                                     linear.t_s):
        raise ParameterError("t_s", "the two runs must share their output grid")
    v = min(nonlinear.valid, linear.valid)
    return float(np.abs(nonlinear.zmp_floor_norm[:v] - linear.zmp_floor_norm[:v]).max())
