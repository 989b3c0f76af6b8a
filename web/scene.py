"""The 3D scene of one client: platform on its path, support polygon, ZMP, pendulum model.

World frame: x forward, y left, z up, ground at z = 0. The platform's pivot (the arm's base
and the pendulum's pivot) sits at the polygon's centre at deck height. The base moves by the
integral of the pitch and roll velocities (the linear models are decoupled translations; the
paper's rotation is shown as the lateral velocity it gives at the arm). The camera stays with
the robot: the ground, the path and the ZMP trail move under it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser
from scipy.integrate import cumulative_trapezoid

from kdmr_core.run import RunResult

DECK_HEIGHT_M = 0.25  # drawing only: the linear model puts the cart at the pivot
TRAIL_SAMPLES = 60
GREEN, AMBER, RED = (46, 160, 67), (245, 159, 0), (224, 49, 49)
_WHEEL_ALONG_Y = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)


def margin_color(zmp_norm_peak: float) -> tuple[int, int, int]:
    """Green well inside, amber within 30 % of the edge, red on or past it."""
    if zmp_norm_peak >= 1.0:
        return RED
    return AMBER if zmp_norm_peak >= 0.7 else GREEN


@dataclass(frozen=True)
class Frames:
    """Per-sample poses of everything the scene animates, precomputed once per run."""

    t_s: np.ndarray
    base_xy_m: np.ndarray       # (n, 2) platform position on the ground
    zmp_xy_m: np.ndarray        # (n, 2) ZMP relative to the pivot, on the ground
    zmp_norm_peak: np.ndarray   # (n,) max(|x_norm|, |y_norm|)
    bob_m: np.ndarray           # (n, 3) pendulum mass relative to the pivot

    @classmethod
    def from_run(cls, run: RunResult) -> Frames:
        """Integrate the base path and collect ZMP and pendulum poses."""
        s, t, p = run.series(), run.t_s, run.scenario.plant
        base = np.column_stack([cumulative_trapezoid(s["pitch.v_mps"], t, initial=0.0),
                                cumulative_trapezoid(s["roll.v_mps"], t, initial=0.0)])
        zmp = np.column_stack([s["pitch.zmp_norm"] * p.half_span_pitch_m,
                               s["roll.zmp_norm"] * p.half_span_roll_m])
        peak = np.maximum(np.abs(s["pitch.zmp_norm"]), np.abs(s["roll.zmp_norm"]))
        # phi_y tilts toward +x, phi_x toward -y (right-handed rotations, docs/model.md)
        d = np.column_stack([np.sin(s["pitch.phi_rad"]), -np.sin(s["roll.phi_rad"]),
                             np.zeros_like(t)])
        d[:, 2] = np.sqrt(np.clip(1.0 - d[:, 0] ** 2 - d[:, 1] ** 2, 0.0, 1.0))
        return cls(t, base, zmp, peak, p.l_m * d)


class RobotScene:
    """Scene nodes of one client and their per-frame update."""

    def __init__(self, scene: viser.SceneApi, half_x_m: float = 0.15,
                 half_y_m: float = 0.25) -> None:
        self._scene = scene
        scene.set_up_direction("+z")
        self.world = scene.add_frame("/world", show_axes=False)
        scene.add_grid("/world/ground", width=200.0, height=200.0, plane="xy",
                       cell_size=0.25, section_size=1.0, infinite_grid=True)
        self.path = scene.add_line_segments("/world/path", np.zeros((1, 2, 3)),
                                            (120, 120, 200), thickness=0.01)
        self.base = scene.add_frame("/base", show_axes=False)
        scene.add_box("/base/deck", color=(90, 98, 110), dimensions=(0.42, 0.58, 0.12),
                      position=(0.0, 0.0, DECK_HEIGHT_M - 0.06), opacity=0.45)
        for side in (-1, 1):
            scene.add_cylinder(f"/base/wheel_{'l' if side > 0 else 'r'}", radius=0.1,
                               height=0.05, color=(30, 30, 30), wxyz=_WHEEL_ALONG_Y,
                               position=(-half_x_m, side * half_y_m, 0.1))
            scene.add_icosphere(f"/base/caster_{'l' if side > 0 else 'r'}", radius=0.04,
                                color=(60, 60, 60), position=(half_x_m, side * half_y_m, 0.04))
        corners = np.array([[half_x_m, half_y_m], [half_x_m, -half_y_m],
                            [-half_x_m, -half_y_m], [-half_x_m, half_y_m]])
        ring = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
        self.polygon = scene.add_line_segments(
            "/base/polygon", np.concatenate([ring, np.full((4, 2, 1), 0.004)], axis=2),
            (240, 140, 0), thickness=0.012)
        self.rod = scene.add_line_segments("/base/pendulum_rod", np.zeros((1, 2, 3)),
                                           (150, 150, 150), thickness=0.015)
        self.bob = scene.add_icosphere("/base/pendulum_bob", radius=0.07,
                                       color=(130, 130, 230), opacity=0.6)
        self.zmp = scene.add_icosphere("/base/zmp", radius=0.035, color=GREEN,
                                       position=(0.0, 0.0, 0.01))
        self.trail = scene.add_line_segments("/world/trail", np.zeros((1, 2, 3)), GREEN,
                                             thickness=0.008)
        self.label = scene.add_label("/base/time", "t = 0.00 s",
                                     position=(0.0, 0.0, DECK_HEIGHT_M + 0.8))
        self.frames: Frames | None = None

    def set_run(self, frames: Frames) -> None:
        """Use a new run's frames; redraw its path."""
        self.frames = frames
        xy = frames.base_xy_m[:: max(1, len(frames.t_s) // 400)]
        pts = np.column_stack([xy, np.full(len(xy), 0.002)])
        self.path.points = np.stack([pts[:-1], pts[1:]], axis=1) if len(pts) > 1 else \
            np.zeros((1, 2, 3))

    def show(self, k: int) -> None:
        """Pose everything at sample ``k`` (call inside ``atomic()``)."""
        f = self.frames
        if f is None:
            return
        k = int(np.clip(k, 0, len(f.t_s) - 1))
        self.world.position = (-float(f.base_xy_m[k, 0]), -float(f.base_xy_m[k, 1]), 0.0)
        pivot = np.array([0.0, 0.0, DECK_HEIGHT_M])
        bob = pivot + f.bob_m[k]
        self.rod.points = np.array([[pivot, bob]])
        self.bob.position = tuple(bob)
        color = margin_color(float(f.zmp_norm_peak[k]))
        self.zmp.position = (float(f.zmp_xy_m[k, 0]), float(f.zmp_xy_m[k, 1]), 0.01)
        self.zmp.color = color
        lo = max(0, k - TRAIL_SAMPLES * 10)
        idx = np.arange(lo, k + 1, 10)
        world = f.base_xy_m[idx] + f.zmp_xy_m[idx]
        if len(world) >= 2:
            pts = np.column_stack([world, np.full(len(world), 0.006)])
            segments = np.stack([pts[:-1], pts[1:]], axis=1)
            self.trail.points = segments
            self.trail.colors = np.broadcast_to(np.array(color, dtype=np.uint8),
                                                segments.shape).copy()
        self.label.text = f"t = {f.t_s[k]:.2f} s"
