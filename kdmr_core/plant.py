"""Cart + inverted pendulum models of the pitch (XZ) and roll (YZ) planes, eq. (1)-(3).

State ``x = [v, phi, phi_dot]`` (cart velocity [m/s], pendulum angle [rad], its rate [rad/s]),
input ``u = [f, tau]`` (force on the cart [N], torque on the pendulum at the pivot [N m]).

Derivation (docs/model.md): cart mass m_c at the pivot, point mass m_p at distance l,
Lagrangian ``T - V`` with ``T = m_c v^2/2 + m_p |d/dt (x + l sin phi, l cos phi)|^2 / 2`` and
``V = m_p g l cos phi``, generalized forces f on x and tau on phi. Linearized about phi = 0 this
gives eq. (1) with (m_p + m_c) where the paper prints (m_p + m_t).

Sign conventions, both right-handed with z up:

* pitch: phi = phi_y (rotation about +y, positive tilts the pendulum toward +x), tau = tau_y,
  f = f_x; ZMP ``p_x = -tau_y / ((m_p + m_c) g)``.
* roll: phi = phi_x (rotation about +x, positive tilts the pendulum toward -y), tau = tau_x,
  f = f_y; ZMP ``p_y = +tau_x / ((m_p + m_c) g)``. The roll model is the pitch model seen
  through ``phi_x = -phi_y'``, ``tau_x = -tau_y'``, which flips the signs of the phi columns and
  the tau row: ``A_roll = T A_pitch T``, ``B_roll = T B_pitch P`` with T = diag(1, -1, -1),
  P = diag(1, -1).

The real machine's parameters sit beside the paper's (docs/model.md, 13-16): where the floor is
(``pivot_height_m``, ``cart_com_height_m``; 0 puts the ZMP plane at the pivot, eq. (3)), the
tyres' friction (``wheel_friction``) and which pendulum the axis models use (``pendulum``: the
paper's point mass, or the one with the arm's moment of inertia about the pivot).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from kdmr_core import limits
from kdmr_core.errors import ParameterError
from kdmr_core.fields import CoreModel, quantity
from kdmr_core.traction import MU_DEFAULT

Axis = Literal["pitch", "roll"]
AXES: tuple[Axis, Axis] = ("pitch", "roll")
#: The state x and the input u of eq. (2), in order, with their units.
STATE_NAMES = ("v_mps", "phi_rad", "phi_dot_radps")
INPUT_NAMES = ("f_n", "tau_nm")

_T_STATE = np.diag([1.0, -1.0, -1.0])
_P_INPUT = np.diag([1.0, -1.0])
_ZMP_SIGN = {"pitch": -1.0, "roll": 1.0}

#: Default height of the pivot (the shoulder S) above the floor [m] (docs/model.md, 13.1):
#: a 0.2 m driven wheel (axle at 0.1 m), a chassis whose deck is 0.1 m above the axle and the
#: roll housing of joint 1 whose axis is ~0.08 m above the deck.
PIVOT_HEIGHT_M = 0.28
#: Default height of the lumped cart's centre of mass (platform + link 1) above the floor [m]:
#: the platform's 85 kg at 0.12 m (batteries and drives at axle level) and link 1's 8 kg on
#: the roll axis at 0.28 m, mass-weighted: 0.134 m, rounded. Never above the pivot that sits
#: on top of the cart: min(this, pivot_height_m) when not given.
CART_COM_HEIGHT_M = 0.13
#: The pendulum of the axis models: the paper's point mass at the arm's centre of mass, or the
#: one with the same m l and the arm's moment of inertia about the pivot (docs/model.md, 16).
Pendulum = Literal["point_mass", "inertia_equivalent"]

_MASS = {"ge": limits.MASS_MIN_KG, "le": limits.MASS_MAX_KG}
_HEIGHT = {"ge": 0.0, "le": limits.HEIGHT_MAX_M}
_SPAN = {"ge": limits.HALF_SPAN_MIN_M, "le": limits.HALF_SPAN_MAX_M}


class Plant(CoreModel):
    """Physical parameters of the cart + pendulum models and their support polygon.

    The defaults of m_c, m_p and l are derived (:func:`kdmr_core.defaults.default_plant`,
    docs/model.md section 5); g and the half spans are the paper's.
    """

    m_c_kg: float = quantity("cart (platform) mass", "kg", **_MASS)
    m_p_kg: float = quantity("pendulum (arm + payload) mass", "kg", **_MASS)
    l_m: float = quantity("pendulum length, pivot to CoM", "m", ge=limits.LENGTH_MIN_M,
                          le=limits.LENGTH_MAX_M)
    g_mps2: float = quantity("gravitational acceleration", "m/s^2", default=9.81,
                             ge=limits.G_MIN_MPS2, le=limits.G_MAX_MPS2)
    half_span_pitch_m: float = quantity("front-rear half span of the support polygon", "m",
                                        default=0.15, **_SPAN)
    half_span_roll_m: float = quantity("left-right half span of the support polygon", "m",
                                       default=0.25, **_SPAN)
    pivot_height_m: float = quantity(
        "height of the pivot (the shoulder S) above the floor, where the ZMP is taken "
        "beside eq. (3)'s pivot plane; 0: the floor is the pivot plane", "m",
        default=PIVOT_HEIGHT_M, **_HEIGHT)
    cart_com_height_m: float | None = quantity(
        f"height of the cart's (platform + link 1) centre of mass above the floor; null: "
        f"min({CART_COM_HEIGHT_M} m, pivot_height_m)", "m", default=None, **_HEIGHT)
    wheel_friction: float = quantity(
        "tyre-floor friction coefficient mu of every wheel (docs/model.md, 14.1)", "-",
        default=MU_DEFAULT, ge=limits.FRICTION_MIN, le=limits.FRICTION_MAX)
    pendulum: Pendulum = Field(
        default="point_mass",
        description="the axis models' pendulum: point_mass (the paper's: m_p at distance l) "
                    "or inertia_equivalent (the same m_p l and the arm's moment of inertia "
                    "about the pivot, the rest of m_p in the cart; docs/model.md, 16)")

    @property
    def floor_heights_m(self) -> tuple[float, float]:
        """(h_p, h_c): pivot and cart centre-of-mass heights above the floor [m]."""
        h_c = self.cart_com_height_m
        return self.pivot_height_m, min(CART_COM_HEIGHT_M, self.pivot_height_m) \
            if h_c is None else h_c

    @property
    def total_mass_kg(self) -> float:
        """m_p + m_c [kg]."""
        return self.m_p_kg + self.m_c_kg

    def half_span_m(self, axis: Axis) -> float:
        """Half span of the support polygon along the axis' direction of motion [m]."""
        return self.half_span_pitch_m if axis == "pitch" else self.half_span_roll_m


def linear_model(plant: Plant, axis: Axis) -> tuple[np.ndarray, np.ndarray]:
    """A, B of eq. (1)-(2) for ``axis``, linearized about the upright pendulum."""
    mc, mp, ln, g = plant.m_c_kg, plant.m_p_kg, plant.l_m, plant.g_mps2
    m = mc + mp
    A = np.array([
        [0.0, -mp * g / mc, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, m * g / (mc * ln), 0.0],
    ])
    B = np.array([
        [1.0 / mc, -1.0 / (mc * ln)],
        [0.0, 0.0],
        [-1.0 / (mc * ln), m / (mp * mc * ln**2)],
    ])
    if axis == "roll":
        return _T_STATE @ A @ _T_STATE, _T_STATE @ B @ _P_INPUT
    if axis != "pitch":
        raise ParameterError("axis", f"must be 'pitch' or 'roll', got {axis!r}")
    return A, B


def nonlinear_derivative(plant: Plant, axis: Axis, x: np.ndarray,
                         u: np.ndarray) -> np.ndarray:
    """dx/dt of the full nonlinear cart + pendulum (same Lagrangian, no small-angle step).

    Solves ``M(phi) [v_dot, phi_ddot] = rhs`` with
    ``M = [[m_c + m_p, m_p l cos phi], [m_p l cos phi, m_p l^2]]`` and
    ``rhs = [f + m_p l sin(phi) phi_dot^2, tau + m_p g l sin(phi)]`` (pitch convention; the roll
    axis is mapped through the sign flips of the module docstring).
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    if axis == "roll":
        return _T_STATE @ nonlinear_derivative(plant, "pitch", _T_STATE @ x, _P_INPUT @ u)
    mc, mp, ln, g = plant.m_c_kg, plant.m_p_kg, plant.l_m, plant.g_mps2
    _, phi, phi_dot = x
    f, tau = u
    c, s = np.cos(phi), np.sin(phi)
    mass = np.array([[mc + mp, mp * ln * c], [mp * ln * c, mp * ln**2]])
    rhs = np.array([f + mp * ln * s * phi_dot**2, tau + mp * g * ln * s])
    v_dot, phi_ddot = np.linalg.solve(mass, rhs)
    return np.array([v_dot, phi_dot, phi_ddot])


def zmp_m(plant: Plant, axis: Axis, tau_nm: np.ndarray | float) -> np.ndarray:
    """ZMP of the linear model relative to the pivot, eq. (3) [m]."""
    return _ZMP_SIGN[axis] * np.asarray(tau_nm) / (plant.total_mass_kg * plant.g_mps2)


def zmp_normalized(plant: Plant, axis: Axis, tau_nm: np.ndarray | float) -> np.ndarray:
    """ZMP divided by the support polygon's half span: 0 centre, +-1 on the edge [-]."""
    return zmp_m(plant, axis, tau_nm) / plant.half_span_m(axis)
