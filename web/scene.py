"""The 3D scene of one client: KDMR-1 on its path, support polygon, ZMPs, pendulum model.

World frame: x forward, y left, z up, ground at z = 0. The robot is the generated URDF
(:mod:`kdmr_core.urdf`), animated by the run's joint angles; its root is the shoulder S (the
pendulum pivot) at the run's pivot height, the platform drawn to reach the ground from there
(:func:`kdmr_core.urdf.chassis`; h_p = 0, the ZMP in the pivot plane, draws the nominal
one). The base moves by the integral of the pitch and roll
velocities (the linear models are decoupled translations; the paper's rotation is shown as
the lateral velocity it gives at the arm). The camera stays with the robot: the ground, the
path and the ZMP trail move under it.

Markers: the whole-system ZMP on the floor (solid, coloured by its margin, with a trail),
the linear model's floor ZMP (a grey ghost), the whole-system ZMP in the pivot plane of eq. (3)
(a small translucent blue sphere at pivot height: the paper's idealization), the pendulum model
(a faint rod and mass: where the arm's CoM is meant to be), the CCT's desired end-effector
position (a small cross-hair sphere), and the wheels where their traction runs out: amber
from 80 % of the friction available, red where they slip (docs/model.md, 14; the driven rear
pair for the forward force, all four for the sideways one).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache

import numpy as np
import viser
import yourdfpy
from scipy.integrate import cumulative_trapezoid
from viser.extras import ViserUrdf

from kdmr_core import Plant, RunResult, robot_urdf
from kdmr_core.urdf import (
    TRACK_M,
    WHEEL_BASE_M,
    WHEEL_WIDTH_M,
    chassis,
)

#: Where the camera starts (position, look-at) [m]: the robot from behind its left shoulder.
CAMERA_POSITION_M = (-1.4, -1.7, 1.4)
CAMERA_LOOK_AT_M = (0.1, 0.0, 0.3)
TRAIL_SAMPLES = 60
#: Segments of the drawn base path. Fat-line segments are what a software-rendered browser
#: pays most for (README, "Latency"); the path is smooth, and 60 chords of a 6 s run are
#: 0.1 s apart.
PATH_SEGMENTS = 60
GREEN, AMBER, RED = (46, 160, 67), (245, 159, 0), (224, 49, 49)
#: The wheels' colour (the URDF's wheel material).
WHEEL_COLOR = (26, 26, 26)


#: Traction ratio from which a wheel is drawn amber (red above 1: slipping).
TRACTION_WARN = 0.8
#: The wheel markers: (name, (x, y) in the platform frame B, driven).
WHEELS = tuple(
    (f"{kind}_{side}", (x, y), kind == "rear")
    for kind, x in (("rear", -WHEEL_BASE_M / 2), ("caster", WHEEL_BASE_M / 2))
    for side, y in (("left", TRACK_M / 2), ("right", -TRACK_M / 2)))
_WHEEL_AXLE_WXYZ = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # cylinder z -> y


def margin_color(zmp_norm_peak: float) -> tuple[int, int, int]:
    """Green well inside, amber within 30 % of the edge, red on or past it."""
    if zmp_norm_peak >= 1.0:
        return RED
    return AMBER if zmp_norm_peak >= 0.7 else GREEN


def traction_color(ratio: float) -> tuple[int, int, int] | None:
    """A wheel's marker colour from its traction ratio (required / available friction).

    None (not drawn) with friction to spare, amber from 80 % of what the floor gives, red past
    it (slipping).
    """
    if ratio > 1.0:
        return RED
    return AMBER if ratio >= TRACTION_WARN else None


def wheel_ratios(pitch_ratio: float, roll_ratio: float) -> dict[str, float]:
    """Each wheel's traction ratio, by marker name.

    The driven pair carries the forward force and, with the casters, the sideways one
    (docs/model.md, 14), so a driven wheel shows the larger of the two.
    """
    return {name: max(pitch_ratio, roll_ratio) if driven else roll_ratio
            for name, _, driven in WHEELS}


@cache
def _urdf_text() -> str:
    """The robot's URDF without its platform; masses do not show.

    The scene draws the platform itself: the body see-through, body and wheels for each
    run's pivot height.
    """
    return robot_urdf(draw_platform=False)


def polygon_segments(half_spans_m: np.ndarray) -> np.ndarray:
    """The support polygon's four edges (4, 2, 3), just above the ground."""
    hx, hy = float(half_spans_m[0]), float(half_spans_m[1])
    corners = np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy]])
    ring = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
    return np.concatenate([ring, np.full((4, 2, 1), 0.004)], axis=2)


@dataclass(frozen=True)
class Frames:
    """Per-sample poses of everything the scene animates, precomputed once per run."""

    t_s: np.ndarray
    base_xy_m: np.ndarray       # (n, 2) platform position on the ground
    zmp_xy_m: np.ndarray        # (n, 2) whole-system ZMP on the floor, from the pivot
    linear_zmp_xy_m: np.ndarray  # (n, 2) the linear models' floor ZMP
    pivot_zmp_xy_m: np.ndarray  # (n, 2) whole-system ZMP in the pivot plane (eq. (3)'s)
    zmp_norm_peak: np.ndarray   # (n,) max(|x_norm|, |y_norm|) of the whole-system floor ZMP
    traction: np.ndarray        # (n, 2) traction ratio of the pitch and roll axes
    bob_m: np.ndarray           # (n, 3) pendulum mass relative to the pivot
    q_rad: np.ndarray           # (n, 5) joint angles
    ee_des_m: np.ndarray        # (n, 3) CCT's desired end-effector position from S
    half_spans_m: np.ndarray    # (2,) the run's support polygon: front-rear, left-right
    pivot_height_m: float       # the run's h_p: where S stands above the ground

    @classmethod
    def from_run(cls, run: RunResult) -> Frames:
        """The frames of a run just computed."""
        return cls.from_series(run.series(), run.scenario.plant)

    @classmethod
    def from_series(cls, s: Mapping[str, np.ndarray], p: Plant) -> Frames:
        """Frames from a run's series (as a run or the store holds them) on its plant.

        Integrates the base path and collects the ZMPs, pendulum and arm poses. A run stored
        before the floor existed (model version 2) has its ZMP in the pivot plane only and no
        traction: the markers then show the pivot plane's and the wheels stay unmarked.
        """
        t = s["t_s"]
        spans = np.array([p.half_span_pitch_m, p.half_span_roll_m])
        base = np.column_stack([cumulative_trapezoid(s["pitch.v_mps"], t, initial=0.0),
                                cumulative_trapezoid(s["roll.v_mps"], t, initial=0.0)])
        def floor(name: str, plane: str) -> np.ndarray:
            return s[name] if name in s else s[plane]

        whole = np.column_stack([floor("zmp.x_floor_norm", "zmp.x_norm"),
                                 floor("zmp.y_floor_norm", "zmp.y_norm")])
        linear = np.column_stack([floor("pitch.zmp_floor_norm", "pitch.zmp_norm"),
                                  floor("roll.zmp_floor_norm", "roll.zmp_norm")])
        pivot = np.column_stack([s["zmp.x_norm"], s["zmp.y_norm"]])
        traction = np.column_stack([s.get(f"{a}.traction_ratio", np.zeros_like(t))
                                    for a in ("pitch", "roll")])
        # phi_y tilts toward +x, phi_x toward -y (right-handed rotations, docs/model.md)
        d = np.column_stack([np.sin(s["pitch.phi_rad"]), -np.sin(s["roll.phi_rad"]),
                             np.zeros_like(t)])
        d[:, 2] = np.sqrt(np.clip(1.0 - d[:, 0] ** 2 - d[:, 1] ** 2, 0.0, 1.0))
        q = np.column_stack([s[f"q.{j}_rad"] for j in range(1, 6)])
        ee_des = np.column_stack([s[f"ee.{c}_des_m"] for c in "xyz"])
        return cls(t, base, whole * spans, linear * spans, pivot * spans,
                   np.abs(whole).max(axis=1), traction, p.l_m * d, q, ee_des, spans,
                   float(p.pivot_height_m))


class RobotScene:
    """Scene nodes of one client (or of a server, to record them) and their per-frame update."""

    def __init__(self, target: viser.ClientHandle | viser.ViserServer) -> None:
        scene = target.scene
        scene.set_up_direction("+z")
        # no shadow maps: on a software-rendered browser they cost most of every frame
        scene.configure_default_lights(cast_shadow=False)
        scene.configure_environment_map(None)  # image-based lighting: same reason
        scene.add_light_ambient("/ambient", intensity=1.2)
        self.world = scene.add_frame("/world", show_axes=False)
        scene.add_grid("/world/ground", width=200.0, height=200.0, plane="xy",
                       cell_size=0.25, section_size=1.0, infinite_grid=True)
        self.path = scene.add_line_segments("/world/path", np.zeros((1, 2, 3)),
                                            (120, 120, 200), thickness=0.01)
        self.trail = scene.add_line_segments("/world/trail", np.zeros((1, 2, 3)), GREEN,
                                             thickness=0.008)
        self.base = scene.add_frame("/base", show_axes=False)
        self._target = target
        self.chassis = chassis()
        self.root = scene.add_frame("/base/robot", show_axes=False,
                                    position=(0.0, 0.0, self.chassis.height_m))
        self.robot = ViserUrdf(target, yourdfpy.URDF.load(io.StringIO(_urdf_text())),
                               root_node_name="/base/robot")
        self._spans = np.zeros(2)  # drawn from each run's plant (set_run)
        self.polygon = scene.add_line_segments("/base/polygon", polygon_segments(self._spans),
                                               (240, 140, 0), thickness=0.012)
        self.rod = scene.add_line_segments("/base/robot/pendulum_rod", np.zeros((1, 2, 3)),
                                           (150, 150, 230), thickness=0.008)
        self.bob = scene.add_icosphere("/base/robot/pendulum_bob", radius=0.05,
                                       color=(130, 130, 230), opacity=0.35)
        self.ee_des = scene.add_icosphere("/base/robot/ee_desired", radius=0.02,
                                          color=(20, 200, 200), opacity=0.8)
        self.zmp = scene.add_icosphere("/base/zmp", radius=0.03, color=GREEN,
                                       position=(0.0, 0.0, 0.01))
        self.zmp_linear = scene.add_icosphere("/base/zmp_linear", radius=0.04,
                                              color=(90, 90, 90), opacity=0.3,
                                              position=(0.0, 0.0, 0.008))
        self.zmp_pivot = scene.add_icosphere("/base/zmp_pivot_plane", radius=0.02,
                                             color=(70, 140, 230), opacity=0.5,
                                             position=(0.0, 0.0, self.chassis.height_m))
        self.wheels: dict[str, viser.SceneNodeHandle] = {}  # traction markers
        self.wheel_shapes: dict[str, viser.SceneNodeHandle] = {}  # the wheels themselves
        self._wheel_colors: dict[str, tuple[int, int, int] | None] = {}
        self._add_platform()
        self.label = scene.add_label("/base/time", "t = 0.00 s",
                                     position=(0.0, 0.0, self.chassis.height_m + 0.9))
        self.frames: Frames | None = None

    def _add_platform(self) -> None:
        """The platform under S for :attr:`chassis`.

        The see-through body (the ZMP below shows), the wheels, and the traction markers
        around them (hidden at first). Re-adding a node of the same name replaces it
        (viser): a new pivot height redraws these few primitives (~3 ms), not the URDF
        (~100 ms).
        """
        scene, ch = self._target.scene, self.chassis
        self.body = scene.add_box("/base/robot/body", color=(64, 69, 77),
                                  dimensions=ch.body_size_m, position=ch.body_centre_m,
                                  opacity=0.45)
        for name, (x, y), driven in WHEELS:
            if driven:
                self.wheel_shapes[name] = scene.add_cylinder(
                    f"/base/robot/wheel_{name}", radius=ch.wheel_radius_m,
                    height=WHEEL_WIDTH_M, color=WHEEL_COLOR, wxyz=_WHEEL_AXLE_WXYZ,
                    position=(x, y, ch.wheel_z_m))
                self.wheels[name] = scene.add_cylinder(
                    f"/base/robot/slip_{name}", radius=ch.wheel_radius_m * 1.08, height=0.07,
                    color=RED, opacity=0.85, wxyz=_WHEEL_AXLE_WXYZ,
                    position=(x, y, ch.wheel_z_m), visible=False)
            else:
                self.wheel_shapes[name] = scene.add_icosphere(
                    f"/base/robot/wheel_{name}", radius=ch.caster_radius_m, color=WHEEL_COLOR,
                    position=(x, y, ch.caster_z_m))
                self.wheels[name] = scene.add_icosphere(
                    f"/base/robot/slip_{name}", radius=ch.caster_radius_m * 1.15, color=RED,
                    opacity=0.85, position=(x, y, ch.caster_z_m), visible=False)
        self._wheel_colors = dict.fromkeys(self.wheels)

    def _set_pivot_height(self, pivot_height_m: float) -> None:
        """Redraw the platform for a run's pivot height (its wheels on the ground)."""
        ch = chassis(pivot_height_m)
        if ch == self.chassis:
            return
        self.chassis = ch
        self.root.position = (0.0, 0.0, ch.height_m)
        self._add_platform()
        self.label.position = (0.0, 0.0, ch.height_m + 0.9)

    def set_run(self, frames: Frames) -> None:
        """Use a new run's frames; redraw its path (and its polygon, if its spans differ)."""
        self.frames = frames
        self._set_pivot_height(frames.pivot_height_m)
        if not np.array_equal(frames.half_spans_m, self._spans):
            self._spans = np.array(frames.half_spans_m)
            self.polygon.points = polygon_segments(self._spans)
        n = len(frames.t_s)
        idx = np.unique(np.linspace(0, n - 1, min(n, PATH_SEGMENTS + 1)).round().astype(int))
        xy = frames.base_xy_m[idx]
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
        self.robot.update_cfg(f.q_rad[k])
        self.rod.points = np.array([[np.zeros(3), f.bob_m[k]]])
        self.bob.position = tuple(f.bob_m[k])
        self.ee_des.position = tuple(f.ee_des_m[k])
        color = margin_color(float(f.zmp_norm_peak[k]))
        self.zmp.position = (float(f.zmp_xy_m[k, 0]), float(f.zmp_xy_m[k, 1]), 0.01)
        self.zmp.color = color
        self.zmp_linear.position = (float(f.linear_zmp_xy_m[k, 0]),
                                    float(f.linear_zmp_xy_m[k, 1]), 0.008)
        self.zmp_pivot.position = (float(f.pivot_zmp_xy_m[k, 0]),
                                   float(f.pivot_zmp_xy_m[k, 1]), self.chassis.height_m)
        self.show_traction(float(f.traction[k, 0]), float(f.traction[k, 1]))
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

    def show_traction(self, pitch_ratio: float, roll_ratio: float) -> None:
        """Colour the wheels whose traction runs out; send only what changed."""
        for name, ratio in wheel_ratios(pitch_ratio, roll_ratio).items():
            color = traction_color(ratio)
            if color == self._wheel_colors[name]:
                continue
            handle = self.wheels[name]
            if color is not None:
                handle.color = color  # type: ignore[attr-defined]
            handle.visible = color is not None
            self._wheel_colors[name] = color
