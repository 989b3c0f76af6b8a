"""ZMP on the real floor, below the pivot plane of eq. (3) (docs/model.md, section 13).

Eq. (3) and :mod:`kdmr_core.zmp` take the ZMP plane at pivot height with the cart's mass on
it. The floor lies ``h_p`` (pivot height) below the pivot, and the cart's own centre of mass
sits ``h_c`` above the floor. The moment balance about a floor point,

    p = [sum m (x (g + z'') - z x'') - sum H_dot_y] / sum m (g + z'')       (z from the floor)

differs from the pivot-plane one only in the heights: every arm body is ``h_p`` higher and the
cart (at the pivot in eq. (3)) moves to ``h_c``. The denominator (the vertical ground force)
does not change, so

    num_floor = num_pivot - h_p sum_arm m x'' - h_c m_c a
    p_floor   = p_pivot - (h_p sum_arm m x'' + h_c m_c a) / den

(the same in y with y''). For the cart + pendulum the arm is the bob, and the horizontal
momentum balance ``m_c a + m_p x_bob'' = f`` (the floor's only horizontal force is the cart
force, linear and nonlinear models alike) turns it into

    p_floor = (s tau - h_p f + (h_p - h_c) m_c a) / N

with s = -1 (pitch) or +1 (roll) as in eq. (3), and N the vertical ground force: M g in the
linear model, ``M g - m_p l (sin(phi) phi'' + cos(phi) phi'^2)`` in the nonlinear one.
With h_p = h_c = 0 every formula is the pivot-plane one, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.zmp import zmp_m as pivot_plane_zmp_m
from kdmr_core.errors import ParameterError
from kdmr_core.plant import CART_COM_HEIGHT_M, PIVOT_HEIGHT_M, Axis, Plant

_SIGN = {"pitch": -1.0, "roll": 1.0}


def check_height(value: float, field: str) -> float:
    """A height above the floor: finite and >= 0 [m].

    Raises:
        ParameterError: naming ``field``.
    """
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ParameterError(field, f"must be a finite number >= 0 [m], got {value!r}")
    return v


@dataclass(frozen=True)
class FloorGeometry:
    """Where the floor is, seen from the pendulum model.

    Attributes:
        pivot_height_m: h_p, the pivot (shoulder S) above the floor [m].
        cart_com_height_m: h_c, the lumped cart's centre of mass above the floor [m].
    """

    pivot_height_m: float = PIVOT_HEIGHT_M
    cart_com_height_m: float = CART_COM_HEIGHT_M

    def __post_init__(self) -> None:
        check_height(self.pivot_height_m, "pivot_height_m")
        check_height(self.cart_com_height_m, "cart_com_height_m")


#: The paper's convention: the ZMP plane at pivot height with the cart on it (eq. (3)).
PIVOT_PLANE = FloorGeometry(0.0, 0.0)


def floor_of(plant: Plant) -> FloorGeometry:
    """The floor of ``plant``: its pivot height and its (given or derived) cart CoM height."""
    return FloorGeometry(*plant.floor_heights_m)


def axis_sign(axis: Axis) -> float:
    """The sign s of eq. (3), p = s tau / (M g): -1 for pitch, +1 for roll."""
    if axis not in _SIGN:
        raise ParameterError("axis", f"must be 'pitch' or 'roll', got {axis!r}")
    return _SIGN[axis]


def cart_pendulum_zmp_m(axis: Axis, tau_nm: np.ndarray | float, f_n: np.ndarray | float,
                        accel_mps2: np.ndarray | float, m_c_kg: float, m_p_kg: float,
                        g_mps2: float, floor: FloorGeometry = PIVOT_PLANE,
                        vertical_force_n: np.ndarray | float | None = None) -> np.ndarray:
    """ZMP of the cart + pendulum on the floor, relative to the pivot's projection [m].

    ``p = (s tau - h_p f + (h_p - h_c) m_c a) / N`` (module docstring). With the default
    ``floor=PIVOT_PLANE`` and ``vertical_force_n=None`` (N = (m_p + m_c) g) this is eq. (3),
    bit for bit equal to :func:`kdmr_core.plant.zmp_m`.

    Args:
        axis: "pitch" or "roll" (the sign of eq. (3)).
        tau_nm: pivot torque tau [N m].
        f_n: cart force f [N].
        accel_mps2: cart acceleration dv/dt [m/s^2].
        m_c_kg: cart mass [kg].
        m_p_kg: pendulum mass [kg].
        g_mps2: gravitational acceleration [m/s^2].
        floor: pivot and cart CoM heights above the floor.
        vertical_force_n: vertical ground force N [N]; None for the linear model's M g.
    """
    h_p, h_c = floor.pivot_height_m, floor.cart_com_height_m
    num = (axis_sign(axis) * np.asarray(tau_nm) - h_p * np.asarray(f_n)
           + (h_p - h_c) * m_c_kg * np.asarray(accel_mps2))
    if vertical_force_n is None:
        return num / ((m_p_kg + m_c_kg) * g_mps2)
    return num / np.asarray(vertical_force_n)


def nonlinear_vertical_force_n(phi_rad: np.ndarray | float, phi_dot_radps: np.ndarray | float,
                               phi_ddot_radps2: np.ndarray | float, m_c_kg: float,
                               m_p_kg: float, l_m: float, g_mps2: float) -> np.ndarray:
    """N = M g - m_p l (sin(phi) phi'' + cos(phi) phi'^2): the floor's vertical force [N].

    The bob's vertical acceleration is ``-l (sin(phi) phi'' + cos(phi) phi'^2)`` and the cart
    moves horizontally. The expression is even in (phi, phi', phi''), so it holds for the roll
    convention (phi_x = -phi_y') too.
    """
    phi = np.asarray(phi_rad)
    return ((m_p_kg + m_c_kg) * g_mps2
            - m_p_kg * l_m * (np.sin(phi) * np.asarray(phi_ddot_radps2)
                              + np.cos(phi) * np.asarray(phi_dot_radps) ** 2))


@njit(cache=True, inline="always")
def floor_shift(sum_m_acc: float, m_c_kg: float, cart_accel_mps2: float,
                pivot_height_m: float, cart_com_height_m: float) -> float:
    """What moving the ZMP plane to the floor subtracts from the pivot-plane numerator [N m].

    ``h_p sum_arm m x'' + h_c m_c a``, with ``sum_m_acc`` the sum over the arm's bodies (links
    2..5 and the payload) of mass times inertial horizontal CoM acceleration [N]. A compiled
    ZMP loop adds it at the cost of one multiply-add per body (accumulate ``m * cdd[i, 0]``
    beside ``num_x``) and this call: ``num_x -= floor_shift(...)``, ``den`` unchanged.
    """
    return pivot_height_m * sum_m_acc + cart_com_height_m * m_c_kg * cart_accel_mps2


def whole_system_zmp_m(model: ArmModel, g_mps2: float, cart_mass_kg: float,
                       theta: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray,
                       a_base_mps2: np.ndarray,
                       floor: FloorGeometry = PIVOT_PLANE) -> np.ndarray:
    """(p_x, p_y) of the whole robot on the floor, relative to the pivot's projection [m].

    The same bodies and quantities as :func:`kdmr_core.zmp.zmp_m` (the cart m_c, platform +
    link 1, now at ``cart_com_height_m`` above the floor; links 2..5 and the payload
    ``pivot_height_m`` higher than in the pivot plane), so with :data:`PIVOT_PLANE` the
    result is that function's, bit for bit.

    Args:
        model: the arm.
        g_mps2: gravitational acceleration [m/s^2].
        cart_mass_kg: m_c (platform + link 1) [kg].
        theta: joint angles (5,) [rad].
        theta_dot: joint rates (5,) [rad/s].
        theta_ddot: joint accelerations (5,) [rad/s^2].
        a_base_mps2: the platform's acceleration (a_x, a_y, 0) [m/s^2].
        floor: pivot and cart CoM heights above the floor.
    """
    p = pivot_plane_zmp_m(model, g_mps2, cart_mass_kg, theta, theta_dot, theta_ddot,
                          a_base_mps2)
    sx, sy, den = _arm_sums(model, g_mps2, cart_mass_kg, theta, theta_dot, theta_ddot,
                            a_base_mps2)
    a = np.asarray(a_base_mps2, dtype=float)
    h_p, h_c = floor.pivot_height_m, floor.cart_com_height_m
    shift_x = floor_shift(sx, cart_mass_kg, float(a[0]), h_p, h_c)
    shift_y = floor_shift(sy, cart_mass_kg, float(a[1]), h_p, h_c)
    return np.array([p[0] - shift_x / den, p[1] - shift_y / den])


def _arm_sums(model: ArmModel, g_mps2: float, cart_mass_kg: float, theta: np.ndarray,
              theta_dot: np.ndarray, theta_ddot: np.ndarray,
              a_base_mps2: np.ndarray) -> tuple[float, float, float]:
    """(sum_arm m x'', sum_arm m y'', m_c g + sum_arm m (g + z'')) over links 2..5 (+ payload)."""
    b = model.body_motion(theta, theta_dot, theta_ddot, a_base_mps2)
    masses = model.body_masses_kg[1:]
    acc = b["c_ddot"][1:]  # inertial CoM accelerations
    return (float(masses @ acc[:, 0]), float(masses @ acc[:, 1]),
            cart_mass_kg * g_mps2 + float(masses @ (g_mps2 + acc[:, 2])))


def ground_force_n(model: ArmModel, g_mps2: float, cart_mass_kg: float, theta: np.ndarray,
                   theta_dot: np.ndarray, theta_ddot: np.ndarray,
                   a_base_mps2: np.ndarray) -> tuple[float, float, float]:
    """(F_x, F_y, N): the floor's force on the whole robot [N].

    ``F = m_c a + sum_arm m c''`` horizontally (what the wheels must transmit) and
    ``N = m_c g + sum_arm m (g + z'')`` vertically (the ZMP's denominator), with the same
    bodies as :func:`whole_system_zmp_m`.
    """
    sx, sy, den = _arm_sums(model, g_mps2, cart_mass_kg, theta, theta_dot, theta_ddot,
                            a_base_mps2)
    a = np.asarray(a_base_mps2, dtype=float)
    return cart_mass_kg * float(a[0]) + sx, cart_mass_kg * float(a[1]) + sy, den


def whole_system_series(model: ArmModel, g_mps2: float, cart_mass_kg: float,
                        theta: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray,
                        a_base_mps2: np.ndarray,
                        floor: FloorGeometry = PIVOT_PLANE) -> tuple[np.ndarray, np.ndarray]:
    """Floor ZMP (n, 2) [m] and ground force (n, 3) [N] over n samples (rows of the inputs).

    :func:`whole_system_zmp_m` and :func:`ground_force_n` sample by sample (the numpy
    reference; a compiled kernel adds :func:`floor_shift` to its own ZMP instead).
    """
    q, qd, qdd = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (theta, theta_dot,
                                                                        theta_ddot))
    a = np.atleast_2d(np.asarray(a_base_mps2, dtype=float))
    zmp = np.empty((len(q), 2))
    force = np.empty((len(q), 3))
    for k in range(len(q)):
        zmp[k] = whole_system_zmp_m(model, g_mps2, cart_mass_kg, q[k], qd[k], qdd[k], a[k],
                                    floor)
        force[k] = ground_force_n(model, g_mps2, cart_mass_kg, q[k], qd[k], qdd[k], a[k])
    return zmp, force
