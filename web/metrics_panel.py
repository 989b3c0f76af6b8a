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


def _arm_rows(run: RunResult, reference: RunResult | None) -> str:
    """Rows of the arm in the loop: one value each, spanning the axis columns."""
    span = 4 if reference is not None else 2

    def row(label: str, text: str, color: str) -> str:
        return (f'<tr><td style="padding:1px 3px">{html.escape(label)}</td>'
                f'<td colspan="{span}" style="color:{color};text-align:right;padding:1px 3px">'
                f"{html.escape(text)}</td></tr>")

    a = run.arm.metrics
    ref = reference.arm.metrics if reference is not None else None

    def both(fmt: str, get) -> str:  # type: ignore[no-untyped-def]
        text = fmt.format(get(a))
        return text if ref is None else f"{text}  (ref {fmt.format(get(ref))})"

    err = max(a.ee_error_peak_x_m, a.ee_error_peak_y_m, a.ee_error_peak_z_m)
    zmp = max(a.zmp_peak_x_norm, a.zmp_peak_y_norm)
    out = [
        '<tr><th colspan="5" style="text-align:left;padding:4px 3px 1px">arm (CCT) and '
        "whole-system ZMP</th></tr>",
        row("status", a.status, OK if a.status == "ok" else FAIL),
        row("EE error x / y / z [mm]", both(
            "{}", lambda m: f"{1000 * m.ee_error_peak_x_m:.2f} / {1000 * m.ee_error_peak_y_m:.2f}"
                            f" / {1000 * m.ee_error_peak_z_m:.2f}"),
            OK if err <= 0.002 else WARN),
        row("ZMP x / y peak [-]", both(
            "{}", lambda m: f"{m.zmp_peak_x_norm:.3f} / {m.zmp_peak_y_norm:.3f}"),
            FAIL if a.tipover else (WARN if zmp >= 0.8 else OK)),
        row("ZMP margin [mm]", both("{:.0f}", lambda m: 1000 * m.zmp_margin_min_m),
            FAIL if a.tipover else (WARN if a.zmp_margin_min_norm < 0.2 else OK)),
        row("peak voltage [V]", both(
            "{}", lambda m: f"{m.voltage_peak_v:.1f} (joint {m.voltage_peak_joint}) of "
                            f"{m.supply_v:g}"),
            FAIL if a.voltage_limit_exceeded else OK),
    ]
    return "".join(out)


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
    rows.append(_arm_rows(run, reference))
    head = "".join(
        f'<th style="text-align:right;padding:1px 3px">{a}</th>'
        + ('<th style="text-align:right;color:#adb5bd;padding:1px 3px">ref</th>'
           if reference is not None else "")
        for a in axes)
    return ('<table style="font-size:0.75em;border-collapse:collapse;width:96%">'
            f'<tr><th></th>{head}</tr>{"".join(rows)}</table>')
