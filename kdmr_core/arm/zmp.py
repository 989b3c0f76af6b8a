"""Whole-system ZMP from every body's motion (readable numpy reference).

The ground reaction balances gravity and the inertial forces of every body; taking moments
about a point p of the ZMP plane and asking the horizontal moment to vanish gives, with
inertial accelerations (platform + arm) and each body's angular momentum rate
``H_dot = I w_dot + w x I w`` about its own centre of mass:

    p_x = [sum m (x (g + z'') - z x'') - sum H_dot_y] / sum m (g + z'')
    p_y = [sum m (y (g + z'') - z y'') + sum H_dot_x] / sum m (g + z'')

Positions are relative to the shoulder S in the platform frame, and the ZMP plane is the pivot
plane, the convention under which eq. (3) holds (docs/model.md, section 8). The bodies: the cart
m_c at S (platform + link 1, as the linear model lumps them; link 1 adds only its spin about
the roll axis), links 2..5 and the payload. A static robot's ZMP is its CoM's projection; the
point pendulum gives back eq. (3).
"""

from __future__ import annotations

import numpy as np

from kdmr_core.arm.model import ArmModel, cross3


def zmp_m(model: ArmModel, g_mps2: float, cart_mass_kg: float, theta: np.ndarray,
          theta_dot: np.ndarray, theta_ddot: np.ndarray,
          a_base_mps2: np.ndarray) -> np.ndarray:
    """(p_x, p_y) of the whole robot relative to the pivot's projection [m]."""
    b = model.body_motion(theta, theta_dot, theta_ddot, a_base_mps2)
    num_x = num_y = 0.0
    den = cart_mass_kg * g_mps2
    for i in range(5):
        I_world = b["R"][i] @ model.body_inertias_kgm2[i] @ b["R"][i].T
        w, w_dot = b["w"][i], b["w_dot"][i]
        H_dot = I_world @ w_dot + cross3(w, I_world @ w)
        num_x -= H_dot[1]
        num_y += H_dot[0]
        if i == 0:  # link 1's mass is in the cart (its CoM is on the roll axis)
            continue
        m = model.body_masses_kg[i]
        (x, y, z), (ax, ay, az) = b["c"][i], b["c_ddot"][i]
        num_x += m * (x * (g_mps2 + az) - z * ax)
        num_y += m * (y * (g_mps2 + az) - z * ay)
        den += m * (g_mps2 + az)
    return np.array([num_x / den, num_y / den])
