"""The Design tab's chart data: the s-plane map and the Bode plot, as uPlot series.

uPlot's aligned mode (the only one viser's data tuple can express: mode 2 takes one x array
per series) needs one ascending x array shared by every series. A scatter is made of it by
giving every point its own x entry and the other series NaN there; NaN is not drawn, but it
defeats uPlot's auto-ranging, so every range is computed here and set on the chart. The
functions are pure: the tests check them without a browser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kdmr_core import AXES, RunResult
from kdmr_core.design_insight import AxisInsight, run_axis_insight
from kdmr_core.margins import INPUTS, LoopMargins, LoopResponse

#: The loops the Bode plot can show: (axis, input index) by label.
LOOPS = {f"{axis} · {'f' if i == 0 else 'τ'}": (axis, i) for axis in AXES for i in range(2)}


@dataclass(frozen=True)
class RunInsight:
    """Both axes' design insight of one run (what the Design tab shows)."""

    pitch: AxisInsight
    roll: AxisInsight

    def axis(self, axis: str) -> AxisInsight:
        """The insight of ``axis``."""
        return self.pitch if axis == "pitch" else self.roll


def run_insight(run: RunResult) -> RunInsight:
    """Both axes' insight (:func:`kdmr_core.design_insight.run_axis_insight`, as REST's)."""
    return RunInsight(run_axis_insight(run, "pitch"), run_axis_insight(run, "roll"))


@dataclass(frozen=True)
class ChartData:
    """One chart's data tuple (x first), its x and y ranges and a title."""

    data: tuple[np.ndarray, ...]
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    title: str


#: Half length of the imaginary axis' line [rad/s]: beyond any range, the chart clips it.
JW_EXTENT = 1e9
#: Series of the s-plane map after x, in order (the dashboard's series config follows it).
PZ_SERIES = ("pitch poles", "roll poles", "zeros of v/f", "RHP zero (reverse action)",
             "ref pitch poles", "ref roll poles", "jω axis")


def _points(values: object) -> list[tuple[float, float]]:
    z = np.asarray(values, dtype=complex).ravel()
    return [(float(p.real), float(p.imag)) for p in z]


def _unique(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for p in points:
        if all(abs(p[0] - q[0]) + abs(p[1] - q[1]) > 1e-9 * (1 + abs(p[0])) for q in out):
            out.append(p)
    return out


def pole_zero_data(shown: RunInsight, reference: RunInsight | None = None) -> ChartData:
    """The s-plane map of both axes, with the pinned reference's poles.

    Series: the closed-loop poles, the zeros of v/f (the right-half-plane one on its own
    series), the reference's poles and the imaginary axis (:data:`PZ_SERIES`).
    """
    zeros = _unique([z for a in AXES for z in _points(shown.axis(a).channel_zeros[0].zeros)])
    groups: list[list[tuple[float, float]]] = [
        [(p.re, p.im) for p in shown.pitch.poles], [(p.re, p.im) for p in shown.roll.poles],
        [z for z in zeros if z[0] <= 0], [z for z in zeros if z[0] > 0],
        [(p.re, p.im) for p in reference.pitch.poles] if reference else [],
        [(p.re, p.im) for p in reference.roll.poles] if reference else []]
    everything = [p for g in groups for p in g]
    re = np.array([p[0] for p in everything] or [0.0])
    im = np.abs(np.array([p[1] for p in everything] or [0.0]))
    lo, hi = float(min(re.min(), 0.0)), float(max(re.max(), 0.0))
    pad = 0.12 * max(hi - lo, 1e-3)
    x_range = (lo - pad, hi + pad)
    half = max(1.3 * float(im.max()), 0.35 * (x_range[1] - x_range[0]))
    groups.append([(0.0, -JW_EXTENT), (0.0, JW_EXTENT)])  # the stability boundary (clipped)
    rows = sorted(((x, k, y) for k, g in enumerate(groups) for x, y in g),
                  key=lambda r: (r[0], r[1]))
    x = np.array([r[0] for r in rows])
    ys = [np.full(len(rows), np.nan) for _ in groups]
    for i, (_, k, y) in enumerate(rows):
        ys[k][i] = y
    rhp = ", ".join(f"+{z[0]:.4g}" for z in groups[3])
    title = (f"RHP zero of v/f at {rhp} 1/s (= +√(g/l)): the reverse action" if rhp
             else "no right-half-plane zero")
    return ChartData((x, *ys), x_range, (-half, half), title)


def _grid_and_markers(r: LoopResponse) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """The curve's frequencies with the markers' inserted, and its values there.

    A marker at w = 0 goes to the left edge. Returns (w, dB, phase, the markers' indices).
    """
    w0 = float(r.omega_radps[0])
    marks = [(max(m.omega_radps, w0), m) for m in r.markers]
    w = np.concatenate([r.omega_radps, [mw for mw, _ in marks]])
    db = np.concatenate([r.magnitude_db, [m.magnitude_db for _, m in marks]])
    ph = np.concatenate([r.phase_deg, [m.phase_deg for _, m in marks]])
    order = np.argsort(w, kind="stable")
    where = np.empty_like(order)
    where[order] = np.arange(order.size)
    n = r.omega_radps.size
    return w[order], db[order], ph[order], [int(where[n + k]) for k in range(len(marks))]


def _nice(values: np.ndarray, step: float, minimum_span: float) -> tuple[float, float]:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return (-step, step)
    lo, hi = np.floor(finite.min() / step) * step, np.ceil(finite.max() / step) * step
    if hi - lo < minimum_span:
        mid = (hi + lo) / 2
        lo, hi = mid - minimum_span / 2, mid + minimum_span / 2
    return float(lo), float(hi)


def _interp_log(w: np.ndarray, ref: LoopResponse | None, values: str) -> np.ndarray:
    if ref is None:
        return np.full(w.size, np.nan)
    y = getattr(ref, values)
    out = np.interp(np.log(w), np.log(ref.omega_radps), y)
    out[(w < ref.omega_radps[0]) | (w > ref.omega_radps[-1])] = np.nan
    return out


def held_range(current: tuple[float, float] | None, needed: tuple[float, float],
               grow: float = 0.15, fill: float = 0.3) -> tuple[float, float]:
    """A chart's range that moves only when it must.

    ``current`` while it holds ``needed`` and ``needed`` fills at least ``fill`` of it; else
    ``needed`` widened by ``grow`` of its span on each side. A range change makes viser's
    client rebuild the chart (its options change), a data change only redraws it; so while a
    slider drags the poles a little, the axes stay put.
    """
    lo, hi = needed
    if current is not None:
        c_lo, c_hi = current
        if c_lo <= lo and hi <= c_hi and (hi - lo) >= fill * (c_hi - c_lo):
            return current
    pad = grow * (hi - lo)
    return (lo - pad, hi + pad)


def held_decades(current: tuple[float, float] | None, needed: tuple[float, float],
                 fill: float = 0.5) -> tuple[float, float]:
    """:func:`held_range` of a log axis in whole decades (a Bode chart's frequencies).

    ``current`` while it holds ``needed`` and ``needed`` spans at least ``fill`` of its
    decades; else ``needed`` itself. Two designs a slider toggles between often need one
    decade more or less at the low end; without this both Bode charts were rebuilt on every
    change.
    """
    if current is not None:
        (c_lo, c_hi), (lo, hi) = np.log10(current), np.log10(needed)
        if c_lo <= lo and hi <= c_hi and hi - lo >= fill * (c_hi - c_lo):
            return current
    return needed


def _fmt(value: float | None, unit: str = "", digits: int = 3) -> str:
    return "∞" if value is None else f"{value:.{digits}g}{unit}"


def margins_title(label: str, m: LoopMargins) -> str:
    """A Bode chart's title: the loop and its margins."""
    pm = "PM none" if m.phase_margin_deg is None else (
        f"PM {m.phase_margin_deg:.1f}° at {m.gain_crossover_radps:.3g} rad/s")
    gm = "GM ∞" if m.gain_margin is None else (
        f"GM {m.gain_margin:.3g} at {m.phase_crossover_radps:.3g} rad/s")
    return f"loop broken at {label}: {pm}, {gm}, disk α {_fmt(m.disk_margin)}"


#: Series after x of the two Bode charts (magnitude, phase).
BODE_SERIES = (("|L|", "ref |L|", "0 dB", "gain crossover", "worst disk"),
               ("∠L", "ref ∠L", "-180°", "phase crossover", "worst disk"))


def bode_data(shown: RunInsight, loop: str,
              reference: RunInsight | None = None) -> tuple[ChartData, ChartData]:
    """Magnitude [dB] and phase [deg] against w [rad/s] of the loop ``loop``.

    ``loop`` is a key of :data:`LOOPS`; the pinned reference's same loop is interpolated onto
    the same frequencies, and the margins' points are series of their own.
    """
    axis, i = LOOPS[loop]
    r, m = shown.axis(axis).loop_responses[i], shown.axis(axis).margins[i]
    ref = reference.axis(axis).loop_responses[i] if reference else None
    w, db, ph, idx = _grid_and_markers(r)
    points = {kind: np.full(w.size, np.nan) for kind in
              ("gain_crossover", "phase_crossover", "disk_db", "disk_ph")}
    for k, mk in zip(idx, r.markers, strict=True):
        if mk.kind == "disk_margin":
            points["disk_db"][k], points["disk_ph"][k] = db[k], ph[k]
        else:
            points[mk.kind][k] = db[k] if mk.kind == "gain_crossover" else ph[k]
    ref_db, ref_ph = _interp_log(w, ref, "magnitude_db"), _interp_log(w, ref, "phase_deg")
    x_range = (float(w[0]), float(w[-1]))
    title = margins_title(f"{INPUTS[i]} ({axis})", m)
    mag = ChartData((w, db, ref_db, np.zeros(w.size), points["gain_crossover"],
                     points["disk_db"]), x_range,
                    _nice(np.concatenate([db, ref_db, [0.0]]), 20.0, 40.0), title)
    phase = ChartData((w, ph, ref_ph, np.full(w.size, -180.0), points["phase_crossover"],
                       points["disk_ph"]), x_range,
                      _nice(np.concatenate([ph, ref_ph, [-180.0]]), 45.0, 90.0), "phase of L")
    return mag, phase
