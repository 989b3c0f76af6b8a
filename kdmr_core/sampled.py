"""The axis under a sampled-and-held controller: u_k = K_d (x_d(t_k) - x(t_k)), held for T.

A real controller samples the state every T and holds its output until the next sample (zero-
order hold). Between two events (control instants and output samples) the plant sees a
constant input, so ``x' = A x + B u`` is solved exactly by the matrix exponential of
``[[A, B], [0, 0]] h`` (Phi_h = e^{A h}, Gamma_h = int_0^h e^{A s} ds B). When T and the
simulation step h are whole multiples of one another, every event lies on the finer of the
two grids, so one (Phi, Gamma) of the finer step serves the whole run: the series are the
exact continuous-time solution at the sample instants, not an approximation (docs/model.md,
section 19). The command is read at the control instants only (that is what a sampled
controller sees: a breakpoint between two of them acts at the next one).

At each sample the series hold the input in force right after it (like
:func:`kdmr_core.simulate.simulate_axis`), so a control instant shows its new input.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.linalg import expm

from kdmr_core import limits
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.plant import Axis, Plant, linear_model
from kdmr_core.simulate import AxisResponse, axis_response


def hold_steps(control_period_s: float, step_s: float, duration_s: float,
               field: str) -> tuple[int, int]:
    """(sub-steps per simulation step, sub-steps per control period) on the finer grid.

    One of T and h must be a whole multiple of the other, and the finer grid's steps over
    the run are capped at :data:`kdmr_core.limits.CONTROL_STEPS_MAX`.

    Raises:
        ParameterError: naming ``field`` (e.g. ``pitch.control_rate_hz``).
    """
    ratio = control_period_s / step_s  # simulation steps per control period
    whole = round(ratio) if ratio >= 1 else round(1 / ratio)
    if whole < 1 or abs(whole - (ratio if ratio >= 1 else 1 / ratio)) > 1e-9 * whole:
        raise ParameterError(field, f"must be a whole multiple or a whole fraction of the "
                                    f"simulation's rate {1 / step_s:g} Hz for the discrete "
                                    "controller")
    n_sub, hold = (1, whole) if ratio >= 1 else (whole, 1)
    if duration_s / step_s * n_sub > limits.CONTROL_STEPS_MAX * (1 + 1e-12):
        raise ParameterError(field, f"duration_s x max(control_rate_hz, simulation rate) "
                                    f"must not exceed {limits.CONTROL_STEPS_MAX} steps")
    return n_sub, hold


@njit(cache=True)
def _held_loop(Phi, Gamma, K, r, n_sub, hold, x_out, u_out):  # noqa: ANN001, ANN202, N803
    """Fine steps x+ = Phi x + Gamma u; u = K (x_d - x) at every hold-th; store every n_sub-th."""
    x0 = x1 = x2 = 0.0
    u0 = u1 = 0.0
    n_out = x_out.shape[0]
    j = 0  # fine step
    for k in range(n_out):
        for m in range(n_sub):
            if j % hold == 0:
                e0 = r[j // hold] - x0
                u0 = K[0, 0] * e0 - K[0, 1] * x1 - K[0, 2] * x2
                u1 = K[1, 0] * e0 - K[1, 1] * x1 - K[1, 2] * x2
            if m == 0:
                x_out[k, 0], x_out[k, 1], x_out[k, 2] = x0, x1, x2
                u_out[k, 0], u_out[k, 1] = u0, u1
                if k == n_out - 1:
                    return
            y0 = Phi[0, 0] * x0 + Phi[0, 1] * x1 + Phi[0, 2] * x2 + Gamma[0, 0] * u0 \
                + Gamma[0, 1] * u1
            y1 = Phi[1, 0] * x0 + Phi[1, 1] * x1 + Phi[1, 2] * x2 + Gamma[1, 0] * u0 \
                + Gamma[1, 1] * u1
            y2 = Phi[2, 0] * x0 + Phi[2, 1] * x1 + Phi[2, 2] * x2 + Gamma[2, 0] * u0 \
                + Gamma[2, 1] * u1
            x0, x1, x2 = y0, y1, y2
            j += 1


def zoh_plant(A: np.ndarray, B: np.ndarray, h_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of the open-loop plant with its input held for ``h_s`` [s]."""
    n, m = B.shape
    F = np.zeros((n + m, n + m))
    F[:n, :n], F[:n, n:] = A, B
    E = expm(F * h_s)
    return E[:n, :n], E[:n, n:]


def simulate_sampled_axis(plant: Plant, axis: Axis, K: np.ndarray, control_period_s: float,
                          command: VelocityCommand, t_s: np.ndarray,
                          field: str = "control_rate_hz") -> AxisResponse:
    """One axis from rest under u_k = K (x_d(t_k) - x(t_k)) held for ``control_period_s``.

    Args:
        plant: the plant parameters.
        axis: ``"pitch"`` or ``"roll"``.
        K: the gain (2 x 3), e.g. the lqrd gain at this period.
        control_period_s: T [s]; control instants at 0, T, 2T, ...
        command: the velocity command, read at the control instants.
        t_s: uniform output grid from 0.
        field: how errors name the rate.

    Raises:
        ParameterError: T and the grid's step are not whole multiples of one another, or the
            run would take too many steps (named ``field``).
    """
    A, B = linear_model(plant, axis)
    h = float(t_s[1] - t_s[0])
    n_sub, hold = hold_steps(control_period_s, h, float(t_s[-1]), field)
    fine = h / n_sub
    Phi, Gamma = zoh_plant(A, B, fine)
    n_fine = (len(t_s) - 1) * n_sub
    # control instants on the fine grid: sample k plus m fine steps (exactly t_s[k] at m = 0)
    j = np.arange(0, n_fine + 1, hold)
    t_c = t_s[j // n_sub] + (j % n_sub) * fine
    r = np.ascontiguousarray(command.sample(t_c), dtype=float)
    x = np.zeros((len(t_s), 3))
    u = np.zeros((len(t_s), 2))
    _held_loop(np.ascontiguousarray(Phi), np.ascontiguousarray(Gamma),
               np.ascontiguousarray(K, dtype=float), r, n_sub, hold, x, u)
    return axis_response(plant, axis, A, B, t_s, command.sample(t_s), x,
                         np.ascontiguousarray(u[:, 0]), np.ascontiguousarray(u[:, 1]))
