"""KDMR-1 arm parameters (Table 1) and the nominal bent posture.

The paper gives link masses, lengths and inertias but no drawing, so the layout is a documented
choice (docs/model.md, "Arm layout"):

* Joint 1 (roll, axis x) sits on the deck; link 1 (0.3 m) is the roll housing lying *along*
  the roll axis, ending at the shoulder S, the arm's base point and the pendulum pivot.
  Its centre of mass stays on the roll axis, so it moves with the platform: its mass is part
  of the cart, not of the pendulum.
* Joints 2 and 3 (pitch, axis y) form the bent "knee" of links 2 and 3 (0.3 m each), elbow
  forward, ending at the wrist W.
* Joint 4 (pitch, axis y) and joint 5 (roll about the tool axis, which is x in the nominal
  posture) carry links 4 and 5 (0.15 m each) along the tool axis to the end-effector T, where
  the 6 kg payload sits.

The nominal posture is *derived*, not picked: the tool axis is level, T is 0.48 m above the
base (the paper's figure), and the centre of mass of everything above the pivot lies straight
above it, which is what the pendulum model's upright equilibrium (phi = 0, ZMP at the pivot)
assumes. Each link's centre of mass is taken at its midpoint.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy.optimize import root

from kdmr_core.errors import ParameterError


@dataclass(frozen=True)
class JointParams:
    """One column of Table 1, all quantities at the joint (output) side.

    Attributes:
        gear_ratio: total gear ratio n_i [-].
        motor_inertia_kgm2: output inertia of motor, harmonic gear and pulley Jm_i [kg m^2].
        motor_damping_nms: output viscous friction Bm_i [N m s].
        link_inertia_kgm2: link inertia I_i about its centre of mass [kg m^2].
        link_mass_kg: link mass m_i [kg].
        link_length_m: link length l_i [m].
    """

    gear_ratio: float
    motor_inertia_kgm2: float
    motor_damping_nms: float
    link_inertia_kgm2: float
    link_mass_kg: float
    link_length_m: float


#: Table 1 of the paper, joints 1..5.
TABLE1: tuple[JointParams, ...] = (
    JointParams(296.3, 2.91, 162.6, 0.02, 8.0, 0.3),
    JointParams(190.0, 1.26, 84.92, 0.02, 8.0, 0.3),
    JointParams(120.0, 0.71, 75.24, 0.024, 4.8, 0.3),
    JointParams(187.5, 0.83, 76.72, 0.06, 8.5, 0.15),
    JointParams(181.3, 0.79, 71.70, 0.06, 8.5, 0.15),
)


@dataclass(frozen=True)
class SagittalPosture:
    """The arm in the XZ plane (theta1 = 0, tool level), points relative to the shoulder S.

    Attributes:
        theta2_rad: shoulder pitch, angle of link 2 from vertical, positive leaning forward.
        theta3_rad: elbow pitch, angle of link 3 relative to link 2.
        elbow_m, wrist_m, tool_m: (x, z) of the elbow, the wrist W and the end-effector T [m].
        masses_kg: masses above the pivot (links 2..5, payload).
        centres_m: their centres of mass, (x, z) each [m].
    """

    theta2_rad: float
    theta3_rad: float
    elbow_m: np.ndarray
    wrist_m: np.ndarray
    tool_m: np.ndarray
    masses_kg: np.ndarray
    centres_m: np.ndarray

    @property
    def mass_kg(self) -> float:
        """Total mass above the pivot [kg]."""
        return float(self.masses_kg.sum())

    @property
    def com_m(self) -> np.ndarray:
        """Centre of mass of everything above the pivot, (x, z) [m]."""
        return self.masses_kg @ self.centres_m / self.mass_kg


@dataclass(frozen=True)
class ArmParams:
    """The 5-DOF arm: Table 1, the payload and the nominal end-effector height.

    Attributes:
        joints: Table 1.
        payload_mass_kg: the payload, a point mass on the tool axis [kg] (Table 1's 6 kg).
        ee_height_m: height of the end-effector T above the shoulder, nominal posture [m].
        payload_offset_m: the payload's centre of mass beyond T along the tool axis [m].
    """

    joints: tuple[JointParams, ...] = TABLE1
    payload_mass_kg: float = 6.0
    ee_height_m: float = 0.48
    payload_offset_m: float = 0.0

    def sagittal(self, theta2_rad: float, theta3_rad: float) -> SagittalPosture:
        """Planar forward kinematics with a level tool axis (the nominal wrist)."""
        l2, l3 = self.joints[1].link_length_m, self.joints[2].link_length_m
        l4, l5 = self.joints[3].link_length_m, self.joints[4].link_length_m
        u2 = np.array([np.sin(theta2_rad), np.cos(theta2_rad)])
        u3 = np.array([np.sin(theta2_rad + theta3_rad), np.cos(theta2_rad + theta3_rad)])
        tool_axis = np.array([1.0, 0.0])
        elbow = l2 * u2
        wrist = elbow + l3 * u3
        joint5 = wrist + l4 * tool_axis
        tool = joint5 + l5 * tool_axis
        payload = tool + self.payload_offset_m * tool_axis
        centres = np.array([elbow / 2, (elbow + wrist) / 2, (wrist + joint5) / 2,
                            (joint5 + tool) / 2, payload])
        masses = np.array([j.link_mass_kg for j in self.joints[1:]] + [self.payload_mass_kg])
        return SagittalPosture(theta2_rad, theta3_rad, elbow, wrist, tool, masses, centres)

    @cached_property
    def nominal(self) -> SagittalPosture:
        """The nominal bent posture: tool level at ``ee_height_m``, CoM above the pivot.

        Solved once per value (:func:`nominal_posture`): the pendulum of a payload and the
        arm model of the same parameters share it.

        Raises:
            ParameterError: if no elbow-forward posture meets both conditions.
        """
        return nominal_posture(self)

    @property
    def pendulum_mass_kg(self) -> float:
        """m_p: mass of links 2..5 and the payload, the part that swings [kg]."""
        return self.nominal.mass_kg

    @property
    def pendulum_length_m(self) -> float:
        """L: height of their centre of mass above the pivot in the nominal posture [m]."""
        return float(self.nominal.com_m[1])


@lru_cache(maxsize=1024)
def nominal_posture(params: ArmParams) -> SagittalPosture:
    """:attr:`ArmParams.nominal` of ``params``, kept by value (a root solve).

    Raises:
        ParameterError: if no elbow-forward posture meets both conditions.
    """

    def conditions(theta: np.ndarray) -> np.ndarray:
        p = params.sagittal(float(theta[0]), float(theta[1]))
        return np.array([p.com_m[0], p.tool_m[1] - params.ee_height_m])

    sol = root(conditions, x0=np.array([0.2, -1.1]))
    posture = params.sagittal(float(sol.x[0]), float(sol.x[1]))
    if not sol.success or np.max(np.abs(conditions(sol.x))) > 1e-9 or posture.theta3_rad >= 0:
        raise ParameterError(
            "arm.payload_kg",
            f"no elbow-forward posture puts the end-effector ee_height_m = "
            f"{params.ee_height_m} m high with the centre of mass above the base for a "
            f"{params.payload_mass_kg:g} kg payload {params.payload_offset_m:g} m beyond the tool",
        )
    return posture


@lru_cache(maxsize=4096)
def pendulum_of_payload(payload_kg: float, payload_offset_m: float) -> tuple[float, float]:
    """m_p [kg] and l [m] of the pendulum model for a payload (docs/model.md, section 16).

    The mass of links 2..5 and the payload, and the height of their centre of mass in the
    nominal posture of that payload (cached per value: studies draw many).
    """
    arm = ArmParams(payload_mass_kg=payload_kg, payload_offset_m=payload_offset_m)
    return arm.pendulum_mass_kg, arm.pendulum_length_m
