"""uPlot charts of a run, with an optional pinned reference run overlaid (A/B)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser

from kdmr_core import RunResult

#: Most points sent per series (a chart is ~420 px wide); extremes of every series are always
#: kept (the 0.7 g jolt of Model 1 lasts one sample at the step, and a plot that drops it
#: would lie).
MAX_POINTS = 500
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2")
REF_COLOR = "#999999"

Extract = Callable[[RunResult], np.ndarray]


@dataclass(frozen=True)
class Curve:
    """One curve of a chart: a label and how to read it from a run."""

    label: str
    extract: Extract
    dash: bool = False
    color: str | None = None  # default: by position in the chart


@dataclass(frozen=True)
class Chart:
    """A chart: title, y label, curves and optional fixed bounds drawn as lines."""

    title: str
    y_label: str
    curves: tuple[Curve, ...]
    bounds: tuple[float, ...] = ()


def display_indices(n: int, series: list[np.ndarray], max_points: int = MAX_POINTS) -> np.ndarray:
    """Evenly strided sample indices plus every series' argmin and argmax, sorted."""
    if n <= max_points:
        return np.arange(n)
    stride = int(np.ceil(n / max_points))
    keep = [np.arange(0, n, stride), np.array([n - 1])]
    for y in series:
        finite = np.where(np.isfinite(y), y, 0.0)
        keep.append(np.array([int(np.argmin(finite)), int(np.argmax(finite))]))
    return np.unique(np.concatenate(keep))


def _series(r: RunResult, name: str) -> np.ndarray:
    return r.series()[name]


def _axis_charts(axis: str) -> tuple[Chart, ...]:
    def s(name: str, scale: float = 1.0) -> Extract:
        return lambda r: _series(r, f"{axis}.{name}") * scale

    return (
        Chart(f"{axis}: velocity", "m/s", (Curve("v", s("v_mps")),
                                           Curve("v_des", s("v_des_mps"), dash=True))),
        Chart(f"{axis}: acceleration", "g", (Curve("a", lambda r: _series(
            r, f"{axis}.accel_mps2") / r.scenario.plant.g_mps2),)),
        Chart(f"{axis}: pendulum angle", "deg", (Curve("φ", s("phi_rad", 180 / np.pi)),)),
        Chart(f"{axis}: inputs", "N, N·m", (Curve("f", s("f_n")), Curve("τ", s("tau_nm")))),
    )


def zmp_charts() -> tuple[Chart, ...]:
    """ZMP in the support polygon's normalized units, whole system and linear model, ±1 edges.

    The whole-system ZMP comes from every body's motion (platform, links, payload); the
    linear model's from eq. (3). They differ where the arm spins about its own CoM.
    """
    def s(name: str) -> Extract:
        return lambda r: _series(r, name)

    return (
        Chart("ZMP x, normalized", "-", (Curve("whole system", s("zmp.x_norm")),
                                         Curve("linear model", s("pitch.zmp_norm"), dash=True)),
              bounds=(-1.0, 1.0)),
        Chart("ZMP y, normalized", "-", (Curve("whole system", s("zmp.y_norm")),
                                         Curve("linear model", s("roll.zmp_norm"), dash=True)),
              bounds=(-1.0, 1.0)),
    )


def arm_charts() -> tuple[Chart, ...]:
    """End-effector tracking per Cartesian axis and the motor voltages of eq. (17)."""
    def s(name: str, scale: float = 1.0) -> Extract:
        return lambda r: _series(r, name) * scale

    def supply(sign: float) -> Extract:
        return lambda r: np.full(len(r.t_s), sign * r.scenario.arm.supply_v)

    def moved(name: str) -> Extract:  # displacement from the nominal posture [mm]
        return lambda r: 1000.0 * (_series(r, name) - _series(r, name)[0])

    def error(c: str) -> Extract:
        return lambda r: 1000.0 * (_series(r, f"ee.{c}_des_m") - _series(r, f"ee.{c}_m"))

    position = Chart("end-effector: desired (dashed) and actual, from nominal", "mm", (
        *(Curve(c, moved(f"ee.{c}_m")) for c in "xyz"),
        *(Curve(f"{c} desired", moved(f"ee.{c}_des_m"), dash=True, color=COLORS[i])
          for i, c in enumerate("xyz"))))
    tracking = (position, Chart("end-effector tracking error X_d - X", "mm",
                                tuple(Curve(c, error(c)) for c in "xyz")))
    volts = Chart("motor voltages, eq. (17)", "V",
                  (*(Curve(f"V{j}", s(f"motor.{j}_v")) for j in range(1, 6)),
                   Curve("+supply", supply(1.0), dash=True, color="#e8590c"),
                   Curve("-supply", supply(-1.0), dash=True, color="#e8590c")))
    return (*tracking, volts)


def charts_by_tab() -> dict[str, tuple[Chart, ...]]:
    """Every chart of the dashboard, grouped by tab."""
    return {"Pitch": _axis_charts("pitch"), "Roll": _axis_charts("roll"), "ZMP": zmp_charts(),
            "Arm": arm_charts()}


class Plots:
    """The charts of one client; ``show`` redraws them all from a run (and a reference)."""

    def __init__(self, gui: viser.GuiApi, width_px: float = 470) -> None:
        self._charts: list[tuple[Chart, viser.GuiUplotHandle]] = []
        self._with_reference = False
        self.panel = gui.add_panel()  # its own window, docked left: curves beside the sliders
        self.tabs: dict[str, viser.GuiTabHandle] = {}  # by name: others add charts to them
        for name, charts in charts_by_tab().items():
            self.tabs[name] = self.panel.add_tab(name)
            with self.tabs[name]:
                for chart in charts:
                    self._charts.append((chart, self._add(gui, chart)))
        self.panel.dock_left()
        self.panel.set_width(width_px)

    @staticmethod
    def _series_config(chart: Chart, with_reference: bool = False) -> tuple[dict, ...]:
        cfg: list[dict] = [{"label": "t [s]"}]
        for i, curve in enumerate(chart.curves):
            color = curve.color or COLORS[i % len(COLORS)]
            cfg.append({"label": curve.label, "stroke": color, "width": 1.5,
                        **({"dash": (6, 4)} if curve.dash else {})})
        for b in chart.bounds:
            cfg.append({"label": f"edge {b:+g}", "stroke": "#e8590c", "width": 1.0,
                        "dash": (2, 6)})
        if with_reference:
            for curve in chart.curves:
                cfg.append({"label": f"ref {curve.label}", "stroke": REF_COLOR, "width": 1.0,
                            "dash": (3, 3)})
        return tuple(cfg)

    def _add(self, gui: viser.GuiApi, chart: Chart) -> viser.GuiUplotHandle:
        n = 1 + len(chart.curves) + len(chart.bounds)
        empty = tuple(np.zeros(2) for _ in range(n))
        return gui.add_uplot(
            data=empty, series=self._series_config(chart), title=chart.title,
            scales={"x": {"time": False, "auto": True}, "y": {"auto": True}},
            axes=({"label": "t [s]"}, {"label": chart.y_label}),
            legend={"show": True}, aspect=2.0,
        )

    def show(self, run: RunResult, reference: RunResult | None) -> None:
        """Redraw every chart from ``run``, overlaying ``reference`` when pinned."""
        t = run.t_s
        toggle = (reference is not None) != self._with_reference
        self._with_reference = reference is not None
        for chart, handle in self._charts:
            ys = [np.asarray(c.extract(run), dtype=float) for c in chart.curves]
            idx = display_indices(len(t), ys)
            data = [t[idx], *(y[idx] for y in ys)]
            data.extend(np.full(len(idx), b) for b in chart.bounds)
            if reference is not None:  # reference series follow the bounds in the config
                data.extend(np.interp(t[idx], reference.t_s, c.extract(reference))
                            for c in chart.curves)
            # float32: 7 significant digits are more than a 450 px chart shows, at half the
            # bytes to send, hand over and copy into uPlot
            payload = tuple(np.asarray(d, dtype=np.float32) for d in data)
            if toggle:  # series and data must change together: their counts must agree
                handle.series = self._series_config(chart, self._with_reference)
            handle.data = payload
