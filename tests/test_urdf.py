"""The generated URDF loads in yourdfpy with Table 1's masses and the model's kinematics."""

from __future__ import annotations

import io

import numpy as np
import pytest
import yourdfpy

from kdmr_core.arm.model import ArmModel
from kdmr_core.arm.params import TABLE1
from kdmr_core.urdf import PIVOT_HEIGHT_M, chassis, robot_urdf

MODEL = ArmModel.from_params()


@pytest.fixture(scope="module")
def robot() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(robot_urdf(MODEL, 93.05)))


def test_masses_are_table1_and_the_payload(robot: yourdfpy.URDF) -> None:
    links = robot.robot.links
    masses = {link.name: link.inertial.mass for link in links}
    assert [masses[f"link{i}"] for i in range(1, 6)] == [j.link_mass_kg for j in TABLE1]
    assert masses["payload"] == pytest.approx(6.0)
    assert sum(masses.values()) == pytest.approx(93.05 + 35.8)  # m_c (with link 1) + m_p
    inertia = {link.name: link.inertial.inertia for link in links}
    for i, joint in enumerate(TABLE1, start=1):
        np.testing.assert_allclose(np.diag(inertia[f"link{i}"]), joint.link_inertia_kgm2)


def test_joints_and_kinematics_match_the_model(robot: yourdfpy.URDF) -> None:
    assert robot.actuated_joint_names == [f"joint{i}" for i in range(1, 6)]
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-2, 2, 5)
        robot.update_cfg(q)
        T = robot.get_transform("payload", "platform")
        np.testing.assert_allclose(T[:3, 3], MODEL.forward_kinematics(q), atol=1e-12)


@pytest.mark.parametrize("pivot_height_m", [0.0, 0.05, 0.2, 0.28, 0.45, 0.9])
def test_the_drawn_wheels_stand_on_the_ground_under_any_pivot_height(
        pivot_height_m: float) -> None:
    """With S at the run's pivot height (0: the pivot-plane idealization, drawn at the
    nominal 0.28 m), every wheel's and caster's lowest point is on the ground, z = 0, and
    the body reaches down to the driven wheels' axle."""
    drawn = chassis(pivot_height_m)
    assert drawn.height_m == (pivot_height_m or PIVOT_HEIGHT_M)
    robot = yourdfpy.URDF.load(io.StringIO(robot_urdf(MODEL, 93.05,
                                                      pivot_height_m=pivot_height_m)))
    platform = next(link for link in robot.robot.links if link.name == "platform")
    lowest, body = [], None
    for visual in platform.visuals:
        z = drawn.height_m + visual.origin[2, 3]  # the platform frame B is at S
        geometry = visual.geometry
        if geometry.cylinder is not None:
            lowest.append(z - geometry.cylinder.radius)  # axle along y: a disc in x-z
        elif geometry.sphere is not None:
            lowest.append(z - geometry.sphere.radius)
        elif geometry.box is not None:
            body = z - geometry.box.size[2] / 2
    assert len(lowest) == 4
    np.testing.assert_allclose(lowest, 0.0, atol=1e-12)
    assert body is not None
    assert body == pytest.approx(drawn.wheel_radius_m, abs=1e-12)  # bottom at the axle
