"""The metrics panel: one HTML table of both axes with pass / warn / fail colours."""

from __future__ import annotations

import html

from kdmr_core.metrics import AxisMetrics
from kdmr_core.run import RunResult

OK, WARN, FAIL, INFO = "#2f9e44", "#f08c00", "#e03131", "#495057"


def _zmp_color(m: AxisMetrics) -> str:
    if m.tipover:
        return FAIL
    return WARN if m.zmp_margin_min_norm < 0.2 else OK


def _cell(text: str, color: str) -> str:
    return f'<td style="color:{color};text-align:right;padding:1px 3px">{html.escape(text)}</td>'


def _row(label: str, cells: list[str]) -> str:
    return f'<tr><td style="padding:1px 3px">{html.escape(label)}</td>{"".join(cells)}</tr>'


def metrics_html(run: RunResult, reference: RunResult | None = None) -> str:
    """Metrics of ``run`` (and of the pinned reference, in grey) as an HTML table."""
    rows = []
    axes = ("pitch", "roll")

    def fmt(fn, color_fn=lambda _m: INFO) -> list[str]:  # type: ignore[no-untyped-def]
        out = []
        for axis in axes:
            m = run.axis(axis).metrics
            out.append(_cell(fn(m), color_fn(m)))
            if reference is not None:
                out.append(_cell(fn(reference.axis(axis).metrics), "#adb5bd"))
        return out

    rows.append(_row("peak |a| [g]", fmt(lambda m: f"{m.peak_accel_g:.3f}")))
    rows.append(_row("undershoot [m/s]", fmt(lambda m: f"{m.undershoot_mps:.3f}")))
    rows.append(_row("reverse for [s]", fmt(lambda m: f"{m.undershoot_duration_s:.3f}")))
    rows.append(_row("overshoot [%]", fmt(lambda m: f"{m.overshoot_pct:.1f}")))
    rows.append(_row("settling 2 % [s]", fmt(
        lambda m: "—" if m.settling_time_s is None else f"{m.settling_time_s:.2f}",
        lambda m: WARN if m.settling_time_s is None else OK)))
    rows.append(_row("peak |ZMP| [-]", fmt(lambda m: f"{m.zmp_peak_norm:.3f}", _zmp_color)))
    rows.append(_row("ZMP margin [mm]", fmt(lambda m: f"{1000 * m.zmp_margin_min_m:.0f}",
                                            _zmp_color)))
    rows.append(_row("tip-over", fmt(
        lambda m: f"at {m.tipover_time_s:.2f} s" if m.tipover else "no",
        lambda m: FAIL if m.tipover else OK)))
    head = "".join(
        f'<th style="text-align:right;padding:1px 3px">{a}</th>'
        + ('<th style="text-align:right;color:#adb5bd;padding:1px 3px">ref</th>'
           if reference is not None else "")
        for a in axes)
    return ('<table style="font-size:0.8em;border-collapse:collapse;width:100%">'
            f'<tr><th></th>{head}</tr>{"".join(rows)}</table>')
