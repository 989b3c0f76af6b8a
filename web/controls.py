"""Per-browser inputs: preset, LQR weights on log10 sliders, velocity commands, plant.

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

from kdmr_core.plant import AXES
from kdmr_core.scenario import PRESETS, Scenario, ScenarioIn

#: log10 slider ranges; the leftmost position of a Q slider means "0" (state not weighted).
Q_LOG_RANGE = (-6.0, 6.0)
R_LOG_RANGE = (-8.0, 4.0)
LOG_STEP = 0.01
Q_LABELS = ("Q v", "Q φ", "Q φ̇")
R_LABELS = ("R f", "R τ")
CUSTOM_PRESET = "(custom)"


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
                 on_change: Callable[[], None]) -> None:
        self._gui = gui
        self._on_change = on_change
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
        with gui.add_folder("Plant", expand_by_default=False):
            self.plant = {
                "m_c_kg": gui.add_slider("m_c [kg]", 5.0, 400.0, 0.01, 93.0),
                "m_p_kg": gui.add_slider("m_p [kg]", 1.0, 150.0, 0.01, 35.8),
                "l_m": gui.add_slider("l [m]", 0.05, 2.0, 0.001, 0.39),
            }
            for name, handle in self.plant.items():
                handle.on_update(self._edit(lambda v, n=name: self._set(("plant", n), float(v))))
        self.load(scenario)

    def _axis_controls(self, axis: str) -> dict[str, Any]:
        gui = self._gui
        out: dict[str, Any] = {"q": [], "r": []}
        low, high = Q_LOG_RANGE
        for i, label in enumerate(Q_LABELS):
            h = gui.add_slider(f"log10 {label}", low, high, LOG_STEP, 0.0,
                               marks=((low, "0"), (0.0, "1"), (high, f"1e{high:g}")))
            h.on_update(self._edit(lambda v, i=i: self._set((axis, "Q", i, i),
                                                            weight_from_slider(v, low, True))))
            out["q"].append(h)
        low_r, high_r = R_LOG_RANGE
        for i, label in enumerate(R_LABELS):
            marks = ((low_r, f"1e{low_r:g}"), (0.0, "1"), (high_r, f"1e{high_r:g}"))
            h = gui.add_slider(f"log10 {label}", low_r, high_r, LOG_STEP, 0.0, marks=marks)
            h.on_update(self._edit(lambda v, i=i: self._set((axis, "R", i, i),
                                                            weight_from_slider(v, low_r, False))))
            out["r"].append(h)
        out["target"] = gui.add_slider("v target [m/s]", -5.0, 5.0, 0.05, 0.0)
        out["start"] = gui.add_slider("step at [s]", 0.0, 20.0, 0.05, 1.0)
        out["stop"] = gui.add_slider("stop at [s]", 0.0, 20.0, 0.05, 6.0)
        out["shape"] = gui.add_markdown("")
        for key in ("target", "start", "stop"):
            out[key].on_update(self._edit(lambda _v, a=axis: self._set_command(a)))
        return out

    # -- editing ---------------------------------------------------------------------------
    def _edit(self, apply: Callable[[Any], None]) -> Callable[[viser.GuiEvent], None]:
        """Wrap a slider callback: user edits change the scenario, programmatic sets do not."""

        def callback(event: viser.GuiEvent) -> None:
            if self._loading or event.client is None:
                return
            apply(event.target.value)
            self._mark_custom()
            self._on_change()

        return callback

    def _set(self, path: tuple[Any, ...], value: float) -> None:
        node = self._state
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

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
                for i, h in enumerate(c["q"]):
                    h.value = log_slider_value(spec.Q[i][i], *Q_LOG_RANGE)
                for i, h in enumerate(c["r"]):
                    h.value = log_slider_value(spec.R[i][i], *R_LOG_RANGE)
                shape = sliders_from_command([list(p) for p in spec.v_des], scenario.duration_s)
                if shape is None:
                    c["shape"].content = f"*custom command: {len(spec.v_des)} breakpoints*"
                else:
                    c["target"].value = min(max(shape[0], -5.0), 5.0)
                    c["start"].value = min(max(shape[1], 0.0), 20.0)
                    c["stop"].value = min(max(shape[2], 0.0), 20.0)
                    c["shape"].content = ""
            for name, h in self.plant.items():
                lo, hi = h.min, h.max
                h.value = min(max(getattr(scenario.plant, name), lo), hi)
        finally:
            self._loading = False
