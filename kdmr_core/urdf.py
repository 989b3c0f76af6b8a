"""URDF of KDMR-1 generated from :class:`kdmr_core.arm.ArmModel` (one source of truth).

The tree is ``platform -> link1 .. link5 -> payload``. The platform's frame is the base frame B
of :mod:`kdmr_core.arm` (origin at the shoulder S, the pendulum pivot); the deck and wheels are
drawn below it at ``DECK_DEPTH_M``, a depth the paper does not give and that only the picture
uses (the ZMP is taken in the pivot plane like eq. (3), docs/model.md). Joint origins, axes,
masses, centres of mass and inertias are the model's own numbers; visuals are primitives only
(boxes, cylinders, a sphere), so viser's ViserUrdf and yourdfpy load it without mesh files.
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from kdmr_core.arm.model import X_AXIS, ArmModel
from kdmr_core.defaults import default_plant

#: Drawn depth of the deck top below S, wheel radius, wheel-base and track [m] (picture only;
#: the wheel base 0.3 m and track 0.5 m are the paper's).
DECK_DEPTH_M = 0.12
WHEEL_RADIUS_M = 0.1
WHEEL_BASE_M = 0.3
TRACK_M = 0.5
LINK_RADIUS_M = 0.035
CASTER_RADIUS_M = 0.05
WHEEL_WIDTH_M = 0.05
#: Drawn depth of the body under the deck top [m].
BODY_DEPTH_M = 0.06
#: Height of S above the ground in the picture: deck, body, then the driven wheels [m].
PIVOT_HEIGHT_M = DECK_DEPTH_M + BODY_DEPTH_M + WHEEL_RADIUS_M


def _v(values: np.ndarray | list[float]) -> str:
    return " ".join(f"{float(x):.12g}" for x in values)


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray) -> str:
    i = inertia
    return (f'<inertial><origin xyz="{_v(com)}" rpy="0 0 0"/><mass value="{mass:.12g}"/>'
            f'<inertia ixx="{i[0, 0]:.12g}" ixy="{i[0, 1]:.12g}" ixz="{i[0, 2]:.12g}" '
            f'iyy="{i[1, 1]:.12g}" iyz="{i[1, 2]:.12g}" izz="{i[2, 2]:.12g}"/></inertial>')


def _visual(geometry: str, xyz: np.ndarray | list[float], rpy: str = "0 0 0",
            material: str = "arm") -> str:
    return (f'<visual><origin xyz="{_v(xyz)}" rpy="{rpy}"/><geometry>{geometry}</geometry>'
            f'<material name="{material}"/></visual>')


def _link_visual(offset: np.ndarray) -> str:
    """A cylinder from the frame origin to ``offset`` (along x or z of the frame)."""
    length = float(np.linalg.norm(offset))
    rpy = "0 1.57079632679 0" if abs(offset[0]) > abs(offset[2]) else "0 0 0"
    return _visual(f'<cylinder radius="{LINK_RADIUS_M}" length="{length:.12g}"/>',
                   offset / 2, rpy)


@dataclass(frozen=True)
class Chassis:
    """The drawn platform below S for a pivot height (picture only) [m].

    The drawing's own pivot height is ``PIVOT_HEIGHT_M``; a lower pivot shrinks the deck,
    the body and the wheels in proportion, a higher one lengthens the body, so the wheels
    always stand on the ground. A pivot height of 0 (the ZMP taken in the pivot plane,
    eq. (3): the paper's idealization, not a platform of no height) draws the nominal one.
    """

    height_m: float
    deck_depth_m: float
    body_depth_m: float
    wheel_radius_m: float
    caster_radius_m: float

    @property
    def body_size_m(self) -> tuple[float, float, float]:
        """The body box (length, width, depth)."""
        return (WHEEL_BASE_M + 0.1, TRACK_M - 0.08, self.body_depth_m)

    @property
    def body_centre_m(self) -> tuple[float, float, float]:
        """The body box's centre in the platform frame B."""
        return (0.0, 0.0, -self.deck_depth_m - self.body_depth_m / 2)

    @property
    def wheel_z_m(self) -> float:
        """The driven wheels' axle height in B."""
        return -self.height_m + self.wheel_radius_m

    @property
    def caster_z_m(self) -> float:
        """The casters' centre height in B."""
        return -self.height_m + self.caster_radius_m


def chassis(pivot_height_m: float = PIVOT_HEIGHT_M) -> Chassis:
    """The drawn platform under a pivot ``pivot_height_m`` above the ground (:class:`Chassis`)."""
    h = pivot_height_m if pivot_height_m > 0 else PIVOT_HEIGHT_M
    s = min(1.0, h / PIVOT_HEIGHT_M)
    deck, wheel = DECK_DEPTH_M * s, WHEEL_RADIUS_M * s
    return Chassis(h, deck, h - deck - wheel, wheel, CASTER_RADIUS_M * s)


def robot_urdf(model: ArmModel | None = None, cart_mass_kg: float | None = None,
               draw_platform: bool = True, pivot_height_m: float = PIVOT_HEIGHT_M) -> str:
    """The URDF text of the robot.

    Args:
        pivot_height_m: h_p, where the platform's wheels meet the ground below S
            (:func:`chassis`; picture only).
        draw_platform: include the platform's body box and wheels among the visuals (the
            dashboard draws its own: the body see-through, so that the ZMP on the ground
            below stays visible, and both redrawn for each run's pivot height).
        model: the arm (default: Table 1 and the nominal layout).
        cart_mass_kg: m_c, the platform *including* link 1 (docs/model.md): the platform link
            gets ``m_c - m_1`` with its CoM placed so that platform + link 1 balance at S;
            default: the default plant's.
    """
    m = model or ArmModel.from_params()
    if cart_mass_kg is None:
        cart_mass_kg = default_plant().m_c_kg
    m1 = float(m.link_masses_kg[0])
    link1_com_in_b = m.offsets_m[0] + m.link_coms_m[0]
    platform_mass = max(cart_mass_kg - m1, 1e-3)
    platform_com = -m1 * link1_com_in_b / platform_mass
    box = 0.1 * platform_mass  # a box-like platform inertia, for completeness only
    platform_inertia = np.diag([box * 0.5**2 / 12 * 2, box * 0.3**2 / 12 * 2, box * 0.2])
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="kdmr1">',
        '<material name="deck"><color rgba="0.25 0.27 0.3 1"/></material>',
        '<material name="arm"><color rgba="0.85 0.55 0.15 1"/></material>',
        '<material name="wheel"><color rgba="0.1 0.1 0.1 1"/></material>',
        '<material name="payload"><color rgba="0.2 0.5 0.85 1"/></material>',
        '<link name="platform">',
        _inertial(platform_mass, platform_com, platform_inertia),
    ]
    ch = chassis(pivot_height_m)
    if draw_platform:
        parts.append(_visual(f"<box size=\"{_v(list(ch.body_size_m))}\"/>",
                             list(ch.body_centre_m), material="deck"))
        # driven wheels at the rear, casters at the front (Section II.B); all on the ground
        for y in (-TRACK_M / 2, TRACK_M / 2):
            parts.append(_visual(
                f'<cylinder radius="{ch.wheel_radius_m:.12g}" length="{WHEEL_WIDTH_M}"/>',
                [-WHEEL_BASE_M / 2, y, ch.wheel_z_m], "1.57079632679 0 0", "wheel"))
            parts.append(_visual(f'<sphere radius="{ch.caster_radius_m:.12g}"/>',
                                 [WHEEL_BASE_M / 2, y, ch.caster_z_m], material="wheel"))
    parts.append("</link>")
    parent = "platform"
    for i in range(5):
        name = f"link{i + 1}"
        axis = "1 0 0" if m.axes[i] == X_AXIS else "0 1 0"
        parts.append(
            f'<joint name="joint{i + 1}" type="revolute"><parent link={quoteattr(parent)}/>'
            f'<child link="{name}"/><origin xyz="{_v(m.offsets_m[i])}" rpy="0 0 0"/>'
            f'<axis xyz="{axis}"/><limit lower="-3.14159265359" upper="3.14159265359" '
            f'effort="1000" velocity="10"/></joint>')
        tip = m.offsets_m[i + 1] if i < 4 else m.tool_m
        parts.append(f'<link name="{name}">'
                     + _inertial(float(m.link_masses_kg[i]), m.link_coms_m[i],
                                 m.link_inertias_kgm2[i])
                     + _link_visual(np.asarray(tip)) + "</link>")
        parent = name
    parts += [
        f'<joint name="tool" type="fixed"><parent link="link5"/><child link="payload"/>'
        f'<origin xyz="{_v(m.tool_m)}" rpy="0 0 0"/></joint>',
        '<link name="payload">'
        + _inertial(m.payload_kg, m.payload_point_m - m.tool_m, np.zeros((3, 3)))
        + _visual('<box size="0.1 0.1 0.06"/>', [0, 0, 0.03], material="payload")
        + "</link>",
        "</robot>",
    ]
    return "\n".join(parts) + "\n"
