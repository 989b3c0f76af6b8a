"""Per-browser inputs: preset, LQR weights on log10 sliders, velocity commands, plant, limits.

The controls hold the complete scenario being edited. Each slider edits one entry of it; a
value loaded from a preset or a shared run is kept exactly until its slider is moved, so a
restored link reproduces the run bit for bit even where a slider's step cannot.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any

import viser

from kdmr_core import AXES, PRESETS, Scenario, ScenarioIn, resolve
from web.weights_entry import BrysonPanel, ExactWeights, Matrix, format_matrix

#: log10 slider ranges; the leftmost position of a Q slider means "0" (state not weighted).
Q_LOG_RANGE = (-6.0, 6.0)
R_LOG_RANGE = (-8.0, 4.0)
LOG_STEP = 0.01
Q_LABELS = ("Q v", "Q φ", "Q φ̇")
R_LABELS = ("R f", "R τ")
CUSTOM_PRESET = "(custom)"
CONTROLLERS = ("continuous", "discrete")
#: Rates of an axis controller the dropdown offers [Hz]: whole multiples or fractions of the
#: dashboard's 1 kHz simulation (so the discrete controller always fits the grid).
CONTROL_RATES_HZ = (10, 20, 50, 100, 200, 250, 500, 1000, 2000, 5000, 10000)
#: log10 ranges of the actuator-limit sliders [N], [N m]; the right end means unlimited.
LIMIT_LOG_RANGES = {"f_max_n": (1.0, 5.0), "tau_max_nm": (-1.0, 4.0)}
LIMIT_LABELS = {"f_max_n": "log10 f max [N]", "tau_max_nm": "log10 τ max [N·m]"}
PENDULUMS = ("point_mass", "inertia_equivalent")


def limit_slider_value(limit: float | None, low: float, high: float) -> float:
    """Slider position of an actuator limit: log10 of it, the right end for None (unlimited).

    A finite limit never shows at the right end (one step short of it at most), and 0 shows at
    the left end; either is kept exact until its slider moves.
    """
    if limit is None:
        return high
    return min(log_slider_value(limit, low, high), high - LOG_STEP)


def limit_from_slider(position: float, high: float) -> float | None:
    """The limit a slider position stands for: None (unlimited) at the right end."""
    return None if position >= high else float(10.0**position)


def log_slider_value(value: float, low: float, high: float) -> float:
    """Slider position of a weight: log10 of it, 0 at the left end, clipped to the range."""
    if value <= 0:
        return low
    return min(max(math.log10(value), low), high)


def weight_from_slider(position: float, low: float, zero_at_low: bool) -> float:
    """The weight a slider position stands for (``0`` at the left end of a Q slider)."""
    if zero_at_low and position <= low:
        return 0.0
    return float(10.0**position)


def command_from_sliders(target_mps: float, start_s: float, stop_s: float,
                         duration_s: float) -> list[list[float]]:
    """Breakpoints of a step to ``target_mps`` at ``start_s``, back to 0 at ``stop_s``."""
    if target_mps == 0:
        return []
    points = [[start_s, target_mps]]
    if start_s < stop_s < duration_s:
        points.append([stop_s, 0.0])
    return points


def sliders_from_command(points: list[Any], duration_s: float) -> tuple[float, float, float] | None:
    """(target, start, stop) of a step-and-stop command, or None if it is another shape."""
    if not points:
        return 0.0, 1.0, duration_s
    if len(points) == 1:
        return float(points[0][1]), float(points[0][0]), duration_s
    if len(points) == 2 and float(points[1][1]) == 0.0:
        return float(points[0][1]), float(points[0][0]), float(points[1][0])
    return None


class Controls:
    """The GUI inputs of one client, editing one :class:`Scenario`."""

    def __init__(self, gui: viser.GuiApi, scenario: Scenario,
                 on_change: Callable[[], None],
                 on_error: Callable[[Exception], None] = lambda _: None) -> None:
        self._gui = gui
        self._on_change = on_change
        self._on_error = on_error
        self._state: dict[str, Any] = scenario.model_dump(mode="json")
        self._loading = False
        self.preset = gui.add_dropdown("Preset", options=[CUSTOM_PRESET, *PRESETS],
                                       initial_value=scenario.preset or CUSTOM_PRESET)
        self.reset = gui.add_button("Reset to preset", hint="Load the preset's values")
        self.duration = gui.add_slider("Duration [s]", 1.0, 20.0, 0.5, 6.0)
        self.duration.on_update(self._edit(lambda v: self._set(("duration_s",), float(v))))
        self.axes: dict[str, dict[str, Any]] = {}
        for axis in AXES:
            with gui.add_folder(f"{axis.capitalize()} LQR and command"):
                self.axes[axis] = self._axis_controls(axis)
        with gui.add_folder("Bryson's rule (a starting point)", expand_by_default=False):
            self.bryson = BrysonPanel(gui, self.scenario, self.set_weights, on_error)
        #: (section, field) -> slider, for every plain number the scenario holds
        self.scalars: dict[tuple[str, str], viser.GuiSliderHandle] = {}
        self.log_scalars: set[tuple[str, str]] = set()
        with gui.add_folder("Arm: CCT gains (eq. 10), log10"):
            for c in "xyz":
                self._scalar(f"log10 Kp {c.upper()} [1/s²]", ("arm", f"kp_{c}"), 0.0, 5.0,
                             LOG_STEP, log=True)
                self._scalar(f"log10 Kv {c.upper()} [1/s]", ("arm", f"kv_{c}"), -1.0, 4.0,
                             LOG_STEP, log=True)
        with gui.add_folder("Plant", expand_by_default=False):
            self._scalar("m_c [kg]", ("plant", "m_c_kg"), 5.0, 400.0, 0.01)
            self._scalar("m_p [kg]", ("plant", "m_p_kg"), 1.0, 150.0, 0.01)
            self._scalar("l [m]", ("plant", "l_m"), 0.05, 2.0, 0.001)
            self.pendulum = gui.add_dropdown("pendulum", options=PENDULUMS,
                                             initial_value=PENDULUMS[0])
            self.pendulum.on_update(self._edit(lambda v: self._set(("plant", "pendulum"), v)))
        with gui.add_folder("Floor and wheels", expand_by_default=False):
            self._scalar("pivot height [m]", ("plant", "pivot_height_m"), 0.0, 1.0, 0.005)
            self._scalar("cart CoM height [m]", ("plant", "cart_com_height_m"), 0.0, 1.0,
                         0.005)
            self._scalar("wheel friction μ [-]", ("plant", "wheel_friction"), 0.05, 2.0, 0.01)
        with gui.add_folder("Motors, wrist and model", expand_by_default=False):
            self._scalar("Rm [Ω]", ("arm", "motor_resistance_ohm"), 0.05, 20.0, 0.01)
            self._scalar("K_T [N·m/A]", ("arm", "motor_torque_constant_nmpa"), 0.005, 1.0,
                         0.0001)
            self._scalar("supply [V]", ("arm", "supply_v"), 1.0, 200.0, 0.5)
            for joint in ("pitch", "roll"):
                self._scalar(f"wrist {joint} Kp [1/s²]", ("arm", f"kp_wrist_{joint}"), 0.0,
                             2000.0, 1.0)
                self._scalar(f"wrist {joint} Kv [1/s]", ("arm", f"kv_wrist_{joint}"), 0.0,
                             200.0, 0.5)
            self._scalar("M^ / M [-]", ("arm", "mismatch_m"), 0.05, 3.0, 0.01)
            self._scalar("V^ / V [-]", ("arm", "mismatch_v"), 0.0, 3.0, 0.01)
            self._scalar("G^ / G [-]", ("arm", "mismatch_g"), 0.0, 3.0, 0.01)
        self.load(scenario)

    def _scalar(self, label: str, path: tuple[str, str], low: float, high: float,
                step: float, log: bool = False) -> None:
        """A slider over one number of the scenario (over its log10 when ``log``)."""
        handle = self._gui.add_slider(label, low, high, step, low)
        if log:
            handle.on_update(self._edit(
                lambda v, p=path: self._set(p, weight_from_slider(v, low, False))))
            self.log_scalars.add(path)
        else:
            handle.on_update(self._edit(lambda v, p=path: self._set(p, float(v))))
        self.scalars[path] = handle

    def _axis_controls(self, axis: str) -> dict[str, Any]:
        gui = self._gui
        out: dict[str, Any] = {"q": [], "r": []}
        low, high = Q_LOG_RANGE
        for i, label in enumerate(Q_LABELS):
            h = gui.add_slider(f"log10 {label}", low, high, LOG_STEP, 0.0,
                               marks=((low, "0"), (0.0, "1"), (high, f"1e{high:g}")))
            h.on_update(self._edit(lambda v, i=i: self._set_design((axis, "Q", i, i),
                                                                   weight_from_slider(v, low,
                                                                                      True))))
            out["q"].append(h)
        low_r, high_r = R_LOG_RANGE
        for i, label in enumerate(R_LABELS):
            marks = ((low_r, f"1e{low_r:g}"), (0.0, "1"), (high_r, f"1e{high_r:g}"))
            h = gui.add_slider(f"log10 {label}", low_r, high_r, LOG_STEP, 0.0, marks=marks)
            h.on_update(self._edit(lambda v, i=i: self._set_design(
                (axis, "R", i, i), weight_from_slider(v, low_r, False))))
            out["r"].append(h)
        out["controller"] = gui.add_dropdown("controller", CONTROLLERS,
                                             initial_value=CONTROLLERS[0])
        out["rate"] = gui.add_dropdown("control rate [Hz]", tuple(map(str, CONTROL_RATES_HZ)),
                                       initial_value="1000")
        out["controller"].on_update(self._edit(
            lambda v, a=axis: self._set_design((a, "controller"), v)))  # type: ignore[arg-type]
        out["gain"] = gui.add_markdown("")
        out["rate"].on_update(self._edit(
            lambda v, a=axis: self._set((a, "control_rate_hz"), float(v))))
        with gui.add_folder("exact Q, R; given K", expand_by_default=False):
            out["exact"] = ExactWeights(gui, axis, self.set_weights, self._on_error,
                                        self.set_gain)
        out["target"] = gui.add_slider("v target [m/s]", -5.0, 5.0, 0.05, 0.0)
        out["start"] = gui.add_slider("step at [s]", 0.0, 20.0, 0.05, 1.0)
        out["stop"] = gui.add_slider("stop at [s]", 0.0, 20.0, 0.05, 6.0)
        out["shape"] = gui.add_markdown("")
        for key in ("target", "start", "stop"):
            out[key].on_update(self._edit(lambda _v, a=axis: self._set_command(a)))
        for field, (low, high) in LIMIT_LOG_RANGES.items():
            marks = ((low, f"1e{low:g}"), (high, "∞"))
            h = gui.add_slider(LIMIT_LABELS[field], low, high, LOG_STEP, high, marks=marks)
            h.on_update(self._edit(lambda v, f=field, hi=high: self._set(
                (axis, f), limit_from_slider(v, hi))))
            out[field] = h
        out["nonlinear"] = gui.add_checkbox("nonlinear pendulum too", False)
        out["nonlinear"].on_update(self._edit(lambda v: self._set((axis, "nonlinear"), v)))
        return out

    # -- editing ---------------------------------------------------------------------------
    def _edit(self, apply: Callable[[Any], None]) -> Callable[[viser.GuiEvent], None]:
        """Wrap a slider callback: user edits change the scenario, programmatic sets do not."""

        def callback(event: viser.GuiEvent) -> None:
            if self._loading or event.client is None:
                return
            apply(event.target.value)
            self._mark_custom()
            self._show_exact()
            self._on_change()

        return callback

    def _show_exact(self) -> None:
        for axis in AXES:
            state = self._state[axis]
            self.axes[axis]["exact"].show(state["Q"], state["R"], state.get("K"))

    def set_gain(self, axis: str, K: Matrix | None) -> None:  # noqa: N803
        """Run the given gain ``K`` on ``axis`` (None: design it from Q, R again)."""
        self._state[axis]["K"] = K
        self._show_gain(axis)
        self._mark_custom()
        self._show_exact()
        self._on_change()

    def set_weights(self, axis: str, Q: Matrix, R: Matrix) -> None:  # noqa: N803
        """Make ``Q``, ``R`` (exact) the weights of ``axis``, show them and run."""
        self._state[axis]["Q"], self._state[axis]["R"] = Q, R
        self._design_again(axis)
        self._loading = True
        try:
            self._show_weights(axis, Q, R)
        finally:
            self._loading = False
        self._mark_custom()
        self._show_exact()
        self._on_change()

    def _show_weights(self, axis: str, Q: Any, R: Any) -> None:  # noqa: N803
        c = self.axes[axis]
        for i, h in enumerate(c["q"]):
            h.value = log_slider_value(Q[i][i], *Q_LOG_RANGE)
        for i, h in enumerate(c["r"]):
            h.value = log_slider_value(R[i][i], *R_LOG_RANGE)

    def scenario(self) -> Scenario:
        """The scenario being edited, resolved (e.g. for its plant)."""
        return resolve(self.request())

    def _set(self, path: tuple[Any, ...], value: Any) -> None:
        node = self._state
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    def _set_design(self, path: tuple[Any, ...], value: Any) -> None:
        """Set a field of an axis' design (a weight, the controller): it designs again."""
        self._set(path, value)
        self._design_again(path[0])

    def _design_again(self, axis: str) -> None:
        """Drop a given gain (``<axis>.K``, a study member's nominal design): design again."""
        self._state[axis]["K"] = None
        self._show_gain(axis)

    def _show_gain(self, axis: str) -> None:
        gain = self._state[axis].get("K")
        self.axes[axis]["gain"].content = "" if gain is None else (
            f"*runs a given gain K = [{format_matrix(gain, digits=4)}] instead of the design "
            "of Q, R (a study member's nominal gain, or one set by hand): moving a weight or "
            "the controller designs from the weights again*")

    def _set_command(self, axis: str) -> None:
        c = self.axes[axis]
        self._state[axis]["v_des"] = command_from_sliders(
            float(c["target"].value), float(c["start"].value), float(c["stop"].value),
            float(self._state["duration_s"]))
        c["shape"].content = ""

    def _mark_custom(self) -> None:
        self._state["preset"] = None
        self._loading = True
        try:
            self.preset.value = CUSTOM_PRESET
        finally:
            self._loading = False

    # -- reading and loading -----------------------------------------------------------------
    def request(self) -> ScenarioIn:
        """The scenario being edited, complete, as a run request."""
        return ScenarioIn.model_validate(copy.deepcopy(self._state))

    def load(self, scenario: Scenario) -> None:
        """Show ``scenario`` in every control and make it the one being edited."""
        self._state = scenario.model_dump(mode="json")
        self._loading = True
        try:
            self.preset.value = scenario.preset if scenario.preset in PRESETS else CUSTOM_PRESET
            self.duration.value = min(max(scenario.duration_s, 1.0), 20.0)
            for axis in AXES:
                spec, c = getattr(scenario, axis), self.axes[axis]
                self._show_weights(axis, spec.Q, spec.R)
                c["controller"].value = spec.controller
                rate = f"{spec.control_rate_hz:g}"
                if rate not in c["rate"].options:
                    c["rate"].options = (*c["rate"].options, rate)
                c["rate"].value = rate
                shape = sliders_from_command([list(p) for p in spec.v_des], scenario.duration_s)
                if shape is None:
                    c["shape"].content = f"*custom command: {len(spec.v_des)} breakpoints*"
                else:
                    c["target"].value = min(max(shape[0], -5.0), 5.0)
                    c["start"].value = min(max(shape[1], 0.0), 20.0)
                    c["stop"].value = min(max(shape[2], 0.0), 20.0)
                    c["shape"].content = ""
                for field, (low, high) in LIMIT_LOG_RANGES.items():
                    c[field].value = limit_slider_value(getattr(spec, field), low, high)
                c["nonlinear"].value = spec.nonlinear
                self._show_gain(axis)
            self.pendulum.value = scenario.plant.pendulum
            for (section, name), h in self.scalars.items():
                value = getattr(getattr(scenario, section), name)
                if (section, name) == ("plant", "cart_com_height_m") and value is None:
                    value = scenario.plant.floor_heights_m[1]  # derived: shown, not set
                if (section, name) in self.log_scalars:
                    value = log_slider_value(value, h.min, h.max)
                h.value = min(max(value, h.min), h.max)
        finally:
            self._loading = False
        self._show_exact()
