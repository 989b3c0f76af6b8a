"""uPlot charts of a run, with an optional pinned reference run overlaid (A/B).

A curve may be present only in some runs (the nonlinear pendulum, the actuator limits); a
chart then sends its series list again whenever the curves it shows change.
"""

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

NONLINEAR_COLOR = "#9467bd"
LIMIT_COLOR = "#e8590c"

Extract = Callable[[RunResult], np.ndarray]
Present = Callable[[RunResult], bool]


def _always(_run: RunResult) -> bool:
    return True


@dataclass(frozen=True)
class Curve:
    """One curve of a chart: a label, how to read it from a run, and in which runs it exists."""

    label: str
    extract: Extract
    dash: bool = False
    color: str | None = None  # default: by position in the chart
    present: Present = _always
    width: float = 1.5


@dataclass(frozen=True)
class Chart:
    """A chart: title, y label, curves and optional fixed bounds drawn as lines."""

    title: str
    y_label: str
    curves: tuple[Curve, ...]
    bounds: tuple[float, ...] = ()
    bound_label: str = "edge"

    def shown(self, run: RunResult) -> tuple[Curve, ...]:
        """The curves ``run`` has."""
        return tuple(c for c in self.curves if c.present(run))


#: A chart's padding (top, right, bottom, left) [px]: viser's default top of 0 cut the top
#: tick label in half (seen in screenshots: the acceleration chart's 0.5).
CHART_PADDING = (10, 24, 0, 0)


def _time_scales(x_range: tuple[float, float]) -> dict:
    """A time chart's scales: x over the run's span, y automatic.

    The x range is sent, not left to uPlot: viser's client rebuilds a chart whose series
    change and would take an automatic x range from the rebuild's empty data.
    """
    return {"x": {"time": False, "auto": False, "range": x_range}, "y": {"auto": True}}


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


def _nonlinear(axis: str) -> Present:
    return lambda r: r.axis(axis).nonlinear is not None  # type: ignore[arg-type]


def _limit_lines(axis: str, field: str, symbol: str) -> tuple[Curve, Curve]:
    """±limit of an input as two dashed lines, present when the limit is set."""
    def line(sign: float) -> Extract:
        return lambda r: np.full(len(r.t_s), sign * getattr(getattr(r.scenario, axis), field))

    def present(r: RunResult) -> bool:
        return getattr(getattr(r.scenario, axis), field) is not None

    return tuple(Curve(f"{'+' if sign > 0 else '-'}{symbol} limit", line(sign), dash=True,
                       color=LIMIT_COLOR, present=present, width=1.0)
                 for sign in (1.0, -1.0))  # type: ignore[return-value]


def _axis_charts(axis: str) -> tuple[Chart, ...]:
    """Velocity, acceleration, angle, force and torque, the nonlinear pendulum overlaid."""
    def s(name: str, scale: float = 1.0) -> Extract:
        return lambda r: _series(r, f"{axis}.{name}") * scale

    def g(name: str) -> Extract:
        return lambda r: _series(r, f"{axis}.{name}") / r.scenario.plant.g_mps2

    nl = _nonlinear(axis)

    def nonlinear(label: str, extract: Extract) -> Curve:
        return Curve(label, extract, color=NONLINEAR_COLOR, present=nl, width=1.2)

    return (
        Chart(f"{axis}: velocity", "m/s", (Curve("v", s("v_mps")),
                                           Curve("v_des", s("v_des_mps"), dash=True),
                                           nonlinear("v nonlinear", s("nonlinear.v_mps")))),
        Chart(f"{axis}: acceleration", "g", (Curve("a", g("accel_mps2")),
                                             nonlinear("a nonlinear", g("nonlinear.accel_mps2")))),
        Chart(f"{axis}: pendulum angle", "deg", (
            Curve("φ", s("phi_rad", 180 / np.pi)),
            nonlinear("φ nonlinear", s("nonlinear.phi_rad", 180 / np.pi)))),
        Chart(f"{axis}: cart force f", "N", (
            Curve("f", s("f_n")), nonlinear("f nonlinear", s("nonlinear.f_n")),
            *_limit_lines(axis, "f_max_n", "f"))),
        Chart(f"{axis}: pivot torque τ", "N·m", (
            Curve("τ", s("tau_nm")), nonlinear("τ nonlinear", s("nonlinear.tau_nm")),
            *_limit_lines(axis, "tau_max_nm", "τ"))),
    )


def zmp_charts() -> tuple[Chart, ...]:
    """ZMP in the support polygon's normalized units, ±1 edges; the wheels' traction.

    On the floor (where the robot tips, docs/model.md 13) and in the pivot plane of eq. (3)
    (the paper's figure), each for the whole system (every body's motion) and the linear
    model; the nonlinear pendulum's floor ZMP when it runs. Traction: the friction the wheels
    need over what they have; above 1 they slip.
    """
    def s(name: str) -> Extract:
        return lambda r: _series(r, name)

    def zmp(c: str, axis: str) -> Chart:
        return Chart(f"ZMP {c}, normalized", "-", (
            Curve("whole system, floor", s(f"zmp.{c}_floor_norm")),
            Curve("linear model, floor", s(f"{axis}.zmp_floor_norm"), dash=True),
            Curve("whole system, pivot plane", s(f"zmp.{c}_norm"), color="#74c0fc",
                  width=1.0),
            Curve("linear model, eq. (3)", s(f"{axis}.zmp_norm"), dash=True, color="#adb5bd",
                  width=1.0),
            Curve("nonlinear, floor", s(f"{axis}.nonlinear.zmp_floor_norm"),
                  color=NONLINEAR_COLOR, present=_nonlinear(axis), width=1.2)),
            bounds=(-1.0, 1.0))

    traction = Chart("traction: required / available friction", "-", (
        Curve("pitch: driven rear axle", s("pitch.traction_ratio")),
        Curve("roll: all wheels sideways", s("roll.traction_ratio"))),
        bounds=(1.0,), bound_label="slip above")
    return (zmp("x", "pitch"), zmp("y", "roll"), traction)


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
        #: per chart, the labels of the curves it shows and of the reference's (its series)
        self._shown: dict[int, tuple[tuple[str, ...], tuple[str, ...]]] = {}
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
    def _series_config(chart: Chart, curves: tuple[Curve, ...],
                       reference: tuple[Curve, ...] = ()) -> tuple[dict, ...]:
        cfg: list[dict] = [{"label": "t [s]"}]
        for curve in curves:
            color = curve.color or COLORS[chart.curves.index(curve) % len(COLORS)]
            cfg.append({"label": curve.label, "stroke": color, "width": curve.width,
                        **({"dash": (6, 4)} if curve.dash else {})})
        for b in chart.bounds:
            cfg.append({"label": f"{chart.bound_label} {b:+g}", "stroke": LIMIT_COLOR,
                        "width": 1.0, "dash": (2, 6)})
        for curve in reference:
            cfg.append({"label": f"ref {curve.label}", "stroke": REF_COLOR, "width": 1.0,
                        "dash": (3, 3)})
        return tuple(cfg)

    def _add(self, gui: viser.GuiApi, chart: Chart) -> viser.GuiUplotHandle:
        always = tuple(c for c in chart.curves if c.present is _always)
        n = 1 + len(always) + len(chart.bounds)
        empty = tuple(np.zeros(2) for _ in range(n))
        self._shown[len(self._charts)] = (tuple(c.label for c in always), ())
        return gui.add_uplot(
            data=empty, series=self._series_config(chart, always), title=chart.title,
            scales=_time_scales((0.0, 1.0)),  # the first run sets its own span
            axes=({"label": "t [s]"}, {"label": chart.y_label}),
            legend={"show": True}, aspect=2.0, padding=CHART_PADDING,
        )

    def show(self, run: RunResult, reference: RunResult | None) -> None:
        """Redraw every chart from ``run``, overlaying ``reference`` when pinned.

        The reference overlays the curves both runs have that are not limit lines.
        """
        t = run.t_s
        for i, (chart, handle) in enumerate(self._charts):
            curves = chart.shown(run)
            refs = () if reference is None else tuple(
                c for c in curves if c.present(reference) and c.color != LIMIT_COLOR)
            ys = [np.asarray(c.extract(run), dtype=float) for c in curves]
            idx = display_indices(len(t), ys)
            data = [t[idx], *(y[idx] for y in ys)]
            data.extend(np.full(len(idx), b) for b in chart.bounds)
            # reference series follow the bounds in the config
            data.extend(np.interp(t[idx], reference.t_s, c.extract(reference))
                        for c in refs if reference is not None)
            # float32: 7 significant digits are more than a 450 px chart shows, at half the
            # bytes to send, hand over and copy into uPlot
            payload = tuple(np.asarray(d, dtype=np.float32) for d in data)
            shown = (tuple(c.label for c in curves), tuple(c.label for c in refs))
            if shown != self._shown[i]:  # series and data change together: counts agree
                handle.series = self._series_config(chart, curves, refs)
                self._shown[i] = shown
            x_range = (float(t[0]), float(t[-1]))
            if (handle.scales or {}).get("x", {}).get("range") != x_range:
                handle.scales = _time_scales(x_range)
            handle.data = payload
