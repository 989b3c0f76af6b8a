"""The inertia-equivalent pendulum: the arm's J about the pivot, not only its CoM (docs 15).

The paper (and our default) lumps links 2..5 and the payload into a point mass m_p at their
centre of mass, l above the pivot: first moment m_p l, moment of inertia m_p l^2. The arm's
real moment of inertia about the pivot, J, is larger (each body's own inertia and its offset
from the pendulum axis). A rigid body of mass m with first moment m l and inertia J on the cart
has ``T = (m_c + m) v^2 / 2 + m l cos(phi) v phi' + J phi'^2 / 2`` and ``V = m g l cos(phi)``,
which a point mass reproduces exactly when it keeps m l and J:

    l_eq = J / (m l),    m_eq = (m l)^2 / J,    m_c,eq = m_c + (m - m_eq)

(the rest of the mass rides with the cart, so the total is unchanged). Per axis: pitch rotates
about y through the shoulder S, roll about x through S (the roll axis of joint 1).
J = sum over bodies 2..5 (payload merged into 5) of the body's inertia about that axis plus
its mass times the squared distance of its centre of mass from the axis, at the nominal
posture; m l = sum m z (the CoM is straight above S there).

In a run (``plant.pendulum = "inertia_equivalent"``, :func:`axis_plant`) each axis model gets
its own equivalent from the arm's ratio kappa = J / (m l^2) about that axis: l_eq = kappa l,
m_eq = m_p / kappa, cart m_c + m_p - m_eq. With the default plant (m_p, l the arm's) that is
:func:`equivalent_plant` exactly; with a user's m_p, l it keeps the arm's shape of inertia.
``plant.m_c_kg`` stays the physical cart (platform + link 1) that the floor ZMP and the
whole-system ZMP use.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.params import ArmParams
from kdmr_core.errors import ParameterError
from kdmr_core.plant import Axis, Plant

#: The axis each model's pendulum turns about, in B: pitch about y, roll about x.
_AXIS_INDEX = {"pitch": 1, "roll": 0}


@dataclass(frozen=True)
class PivotInertia:
    """Inertial figures of the arm above the pivot (links 2..5 and payload), one axis.

    Attributes:
        axis: "pitch" (about y through S) or "roll" (about x through S).
        mass_kg: m, their total mass [kg].
        first_moment_kgm: m l, mass times CoM height above S [kg m].
        inertia_kgm2: J, moment of inertia about the axis through S [kg m^2].
    """

    axis: Axis
    mass_kg: float
    first_moment_kgm: float
    inertia_kgm2: float

    @property
    def com_height_m(self) -> float:
        """The point-mass pendulum's length l = m l / m [m]."""
        return self.first_moment_kgm / self.mass_kg

    @property
    def equivalent_length_m(self) -> float:
        """l_eq = J / (m l) [m]."""
        return self.inertia_kgm2 / self.first_moment_kgm

    @property
    def equivalent_mass_kg(self) -> float:
        """m_eq = (m l)^2 / J [kg]."""
        return self.first_moment_kgm**2 / self.inertia_kgm2


def pivot_inertia(model: ArmModel, axis: Axis, theta: np.ndarray | None = None) -> PivotInertia:
    """m, m l and J about the ``axis`` line through S, at ``theta`` (default: nominal).

    Raises:
        ParameterError: unknown axis, or the CoM not above S (m l <= 0).
    """
    if axis not in _AXIS_INDEX:
        raise ParameterError("axis", f"must be 'pitch' or 'roll', got {axis!r}")
    e = np.zeros(3)
    e[_AXIS_INDEX[axis]] = 1.0
    q = np.asarray(model.theta_nominal_rad if theta is None else theta, dtype=float)
    R, o = model.frames(q)
    mass = first = inertia = 0.0
    for i in range(1, 5):  # links 2..5, the payload merged into body 5
        m = float(model.body_masses_kg[i])
        c = o[i] + R[i] @ model.body_coms_m[i]
        I_world = R[i] @ model.body_inertias_kgm2[i] @ R[i].T
        r_perp = c - (c @ e) * e  # offset of the CoM from the axis through S
        mass += m
        first += m * float(c[2])
        inertia += float(e @ I_world @ e) + m * float(r_perp @ r_perp)
    if first <= 0.0:
        raise ParameterError("theta", "the arm's centre of mass must be above the pivot")
    return PivotInertia(axis, mass, first, inertia)


def point_mass_plant(plant: Plant, inertia: PivotInertia) -> Plant:
    """The paper's pendulum: m_p = m and l = m l / m, ``plant``'s m_c, g and spans."""
    return Plant(**{**plant.model_dump(), "m_p_kg": inertia.mass_kg,
                    "l_m": inertia.com_height_m})


def equivalent_plant(plant: Plant, inertia: PivotInertia) -> Plant:
    """The inertia-equivalent pendulum on ``plant``: same m l and J, the rest in the cart.

    ``plant.m_c_kg`` is read as the cart of the point-mass model (``plant.m_p_kg`` = m);
    the cart becomes m_c + (m - m_eq), so the total mass is kept.

    Raises:
        ParameterError: ``plant.m_p_kg`` is not the arm's mass m.
    """
    if not np.isclose(plant.m_p_kg, inertia.mass_kg, rtol=1e-9):
        raise ParameterError("plant.m_p_kg", f"must be the arm's mass {inertia.mass_kg} kg, "
                                             f"got {plant.m_p_kg}")
    m_eq = inertia.equivalent_mass_kg
    return Plant(**{**plant.model_dump(), "m_c_kg": plant.m_c_kg + (inertia.mass_kg - m_eq),
                    "m_p_kg": m_eq, "l_m": inertia.equivalent_length_m})


@lru_cache(maxsize=32)
def inertia_ratio(axis: Axis, params: ArmParams = ArmParams()) -> float:  # noqa: B008 - immutable
    """The ratio kappa = J / (m l^2) of the arm above the pivot about ``axis`` [-].

    At the nominal posture of the arm of ``params`` (Table 1 and its payload).
    """
    i = pivot_inertia(ArmModel.from_params(params), axis)
    return i.inertia_kgm2 / (i.mass_kg * i.com_height_m**2)


def axis_plant(plant: Plant, axis: Axis, arm: ArmParams = ArmParams()) -> Plant:  # noqa: B008
    """The point-mass parameters the ``axis`` model uses (docs/model.md, 16).

    ``plant`` itself for ``pendulum = "point_mass"``; for ``"inertia_equivalent"`` the
    pendulum with the same m_p l and J = kappa m_p l^2 (:func:`inertia_ratio`): l_eq = kappa l,
    m_eq = m_p / kappa, the rest of m_p in the cart (total mass kept). The result is a
    point-mass plant (``pendulum = "point_mass"``): applying this twice changes nothing more.
    ``arm``: the arm whose kappa it takes (its payload: ``ArmScenario.arm_params``).
    """
    if plant.pendulum == "point_mass":
        return plant
    kappa = inertia_ratio(axis, arm)
    m_eq = plant.m_p_kg / kappa
    return plant.model_copy(update={"m_c_kg": plant.m_c_kg + (plant.m_p_kg - m_eq),
                                    "m_p_kg": m_eq, "l_m": kappa * plant.l_m,
                                    "pendulum": "point_mass"})
