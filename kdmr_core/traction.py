"""Wheel traction: whether the floor can give the driven wheels the cart force (model.md 14).

KDMR-1 drives its rear pair (differential drive) and rolls on front casters. The driven axle
is on the rear edge of the support polygon, ``x_r = -0.15 m`` from the pivot's projection,
the casters on the front edge, ``x_f = +0.15 m``. With the floor ZMP p and the vertical
ground force N (:mod:`kdmr_core.floor`), the normal loads are the two-support split whose
resultant acts at p:

    N_r = N (x_f - p) / (x_f - x_r),    N_f = N (p - x_r) / (x_f - x_r)

The casters roll freely, so the driven wheels must transmit the whole horizontal force, and
that is the cart force f (the floor's only horizontal force on the robot). Coulomb friction
bounds it by mu N_r, so ``traction_ratio = |f| / (mu N_r)`` (required over available) and
the wheels slip where it exceeds 1. Where N_r <= 0 (the ZMP at or past the front edge: the
driven wheels carry nothing) the ratio is +inf, or 0 where f = 0 too.

Sideways (the roll model's f_y) all four tyres resist sliding together: ``|f_y| / (mu N)``.

Hand calculation (the tests use it): N = 1000 N, p = +0.05 m, b = 0.3 m gives
N_r = 1000 (0.15 - 0.05) / 0.3 = 333.3 N and N_f = 666.7 N; with f = 200 N and mu = 0.8 the
available force is 266.7 N and the ratio 0.75. At p = +0.10 m: N_r = 166.7 N, available
133.3 N, ratio 1.5, slipping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kdmr_core.arrays import frozen
from kdmr_core.errors import ParameterError

#: Default tyre-floor friction coefficient [-] (docs/model.md, 14.1): dry rubber on a sealed
#: lab floor, and inside the bracket the paper's experiment sets (Fig. 6: no slip pushing
#: forward, slip "on deceleration").
MU_DEFAULT = 0.8
#: Driven axle and casters at the rear and front edges of the 0.3 m wheel base [m].
DRIVEN_AXLE_X_M = -0.15
CASTER_X_M = 0.15


def check_mu(mu: float, field: str = "wheel_friction") -> float:
    """A friction coefficient: finite and > 0 [-].

    Raises:
        ParameterError: naming ``field``.
    """
    v = float(mu)
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(field, f"must be a finite number > 0, got {mu!r}")
    return v


def axle_loads_n(zmp_x_m: np.ndarray | float, vertical_force_n: np.ndarray | float,
                 rear_x_m: float = DRIVEN_AXLE_X_M,
                 front_x_m: float = CASTER_X_M) -> tuple[np.ndarray, np.ndarray]:
    """(N_r, N_f): normal loads on the driven rear axle and the front casters [N].

    Args:
        zmp_x_m: floor ZMP along x relative to the pivot's projection [m].
        vertical_force_n: vertical ground force N [N].
        rear_x_m: x of the driven rear axle [m].
        front_x_m: x of the casters [m], ahead of the rear axle.

    Raises:
        ParameterError: ``rear_x_m`` not behind ``front_x_m``.
    """
    _check_axles(rear_x_m, front_x_m)
    p = np.asarray(zmp_x_m, dtype=float)
    n = np.asarray(vertical_force_n, dtype=float)
    base = front_x_m - rear_x_m
    return n * (front_x_m - p) / base, n * (p - rear_x_m) / base


def _check_axles(rear_x_m: float, front_x_m: float) -> None:
    if not (math.isfinite(rear_x_m) and math.isfinite(front_x_m) and rear_x_m < front_x_m):
        raise ParameterError("rear_x_m", f"must be finite and behind front_x_m = {front_x_m}")


def rear_axle_load_n(zmp_x_m: np.ndarray | float, vertical_force_n: np.ndarray | float,
                     rear_x_m: float = DRIVEN_AXLE_X_M,
                     front_x_m: float = CASTER_X_M) -> np.ndarray:
    """N_r of :func:`axle_loads_n` alone, ``N (x_f - p) / (x_f - x_r)`` [N].

    Raises:
        ParameterError: ``rear_x_m`` not behind ``front_x_m``.
    """
    _check_axles(rear_x_m, front_x_m)
    return (np.asarray(vertical_force_n, dtype=float) / (front_x_m - rear_x_m)
            * (front_x_m - np.asarray(zmp_x_m, dtype=float)))


@dataclass(frozen=True)
class TractionResponse:
    """Required against available friction force on one axis (read-only arrays).

    Attributes:
        t_s: sample times [s].
        normal_load_n: the normal load whose friction carries the force: the driven axle's
            N_r (longitudinal) or the whole N (lateral) [N].
        required_n: |force| the floor must give the wheels [N].
        available_n: mu x normal_load_n, 0 where the load is <= 0 [N].
        traction_ratio: required / available [-] (+inf where nothing is available and
            something is required).
        mu: the friction coefficient [-].
    """

    t_s: np.ndarray
    normal_load_n: np.ndarray
    required_n: np.ndarray
    available_n: np.ndarray
    traction_ratio: np.ndarray
    mu: float

    @property
    def traction_ratio_peak(self) -> float:
        """The largest traction_ratio over the run [-]."""
        return float(self.traction_ratio.max())

    @property
    def slip(self) -> bool:
        """The ratio exceeded 1 at some sample."""
        return bool((self.traction_ratio > 1.0).any())

    @property
    def slip_time_s(self) -> float:
        """Total time slipping [s]: every interval [t_k, t_k+1) whose left sample slips.

        Left-endpoint counting on the output grid: the error is at most one step per slip
        episode, and the last sample (which starts no interval) does not count.
        """
        dt = np.diff(self.t_s)
        return float(dt[self.traction_ratio[:-1] > 1.0].sum())

    @property
    def slip_start_s(self) -> float | None:
        """First instant the ratio exceeds 1, else None [s]."""
        hit = np.flatnonzero(self.traction_ratio > 1.0)
        return float(self.t_s[hit[0]]) if hit.size else None


def _own(values: np.ndarray) -> np.ndarray:
    """A new array of this module's, read-only without a copy."""
    values.setflags(write=False)
    return values


def _response(t_s: np.ndarray, load: np.ndarray, force: np.ndarray,
              mu: float) -> TractionResponse:
    required = _own(np.abs(force))
    available = _own(mu * np.maximum(load, 0.0))
    if available.size and available.min() > 0.0:  # the usual case: every wheel loaded
        ratio = required / available
    else:
        ratio = np.divide(required, available, out=np.where(required > 0, np.inf, 0.0),
                          where=available > 0)
    return TractionResponse(frozen(t_s), frozen(load), required, available, _own(ratio), mu)


def longitudinal_traction(t_s: np.ndarray, f_n: np.ndarray, zmp_floor_x_m: np.ndarray,
                          vertical_force_n: np.ndarray | float, mu: float = MU_DEFAULT,
                          rear_x_m: float = DRIVEN_AXLE_X_M,
                          front_x_m: float = CASTER_X_M) -> TractionResponse:
    """Traction of the driven rear axle against the cart force (pitch axis).

    Args:
        t_s: sample times [s].
        f_n: cart force f, all of which the driven wheels transmit [N].
        zmp_floor_x_m: floor ZMP along x, relative to the pivot's projection [m].
        vertical_force_n: vertical ground force N [N] (M g in the linear model).
        mu: tyre-floor friction coefficient [-].
        rear_x_m: x of the driven rear axle [m].
        front_x_m: x of the casters [m].
    """
    mu = check_mu(mu)
    t = np.asarray(t_s, dtype=float)
    f = np.broadcast_to(np.asarray(f_n, dtype=float), t.shape)
    rear = rear_axle_load_n(np.broadcast_to(zmp_floor_x_m, t.shape), vertical_force_n,
                            rear_x_m, front_x_m)
    return _response(t, np.broadcast_to(rear, t.shape), f, mu)


def lateral_traction(t_s: np.ndarray, f_n: np.ndarray, vertical_force_n: np.ndarray | float,
                     mu: float = MU_DEFAULT) -> TractionResponse:
    """Traction of all four tyres against the sideways force (roll axis).

    Args:
        t_s: sample times [s].
        f_n: sideways cart force f_y [N].
        vertical_force_n: vertical ground force N [N], shared by the four wheels.
        mu: tyre-floor friction coefficient [-].
    """
    mu = check_mu(mu)
    t = np.asarray(t_s, dtype=float)
    f = np.broadcast_to(np.asarray(f_n, dtype=float), t.shape)
    load = np.broadcast_to(np.asarray(vertical_force_n, dtype=float), t.shape)
    return _response(t, np.array(load), f, mu)
