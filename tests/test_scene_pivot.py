"""The 3D scene draws the robot at the run's pivot height, its wheels on the ground.

S (the scene's robot root) stands at ``plant.pivot_height_m``; the traction markers sit on
the drawn wheels (``kdmr_core.urdf.chassis``), the pivot-plane ZMP at S's height; a run with
another height redraws the platform, and the default run draws the nominal 0.28 m again.
"""

from __future__ import annotations

import numpy as np
import pytest
import viser

from kdmr_core import ScenarioIn, resolve
from kdmr_core.run import run_scenario
from kdmr_core.urdf import PIVOT_HEIGHT_M, chassis
from web.scene import WHEELS, Frames, RobotScene


def _frames(plant: dict) -> Frames:
    scenario = resolve(ScenarioIn.model_validate({"duration_s": 1.0, "plant": plant}))
    return Frames.from_run(run_scenario(scenario))


@pytest.fixture(scope="module")
def scene() -> RobotScene:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield RobotScene(server)
    server.stop()


@pytest.mark.parametrize("pivot_height_m", [0.45, 0.2, PIVOT_HEIGHT_M])
def test_the_robot_stands_at_the_runs_pivot_height(scene: RobotScene,
                                                   pivot_height_m: float) -> None:
    frames = _frames({"pivot_height_m": pivot_height_m})
    assert frames.pivot_height_m == pivot_height_m
    scene.set_run(frames)
    scene.show(len(frames.t_s) // 2)
    drawn = chassis(pivot_height_m)
    assert scene.root.position[2] == pytest.approx(pivot_height_m)
    assert scene.zmp_pivot.position[2] == pytest.approx(pivot_height_m)
    for name, _, driven in WHEELS:  # the wheels on the ground, their markers around them
        radius = drawn.wheel_radius_m if driven else drawn.caster_radius_m
        for handle in (scene.wheel_shapes[name], scene.wheels[name]):
            assert pivot_height_m + handle.position[2] - radius == pytest.approx(
                0.0, abs=1e-12), name
    np.testing.assert_allclose(scene.body.dimensions, drawn.body_size_m)


def test_the_pivot_plane_idealization_draws_the_nominal_robot(scene: RobotScene) -> None:
    scene.set_run(_frames({"pivot_height_m": 0.45}))
    scene.set_run(_frames({"pivot_height_m": 0.0}))
    assert scene.root.position[2] == pytest.approx(PIVOT_HEIGHT_M)
    assert scene.chassis == chassis()
