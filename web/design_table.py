"""The Design tab's table: K and K_d, poles with damping and natural frequency, margins."""

from __future__ import annotations

from kdmr_core import AXES, RunResult
from kdmr_core.design_insight import AxisInsight
from web.design_data import RunInsight

_PAD = "padding:1px 4px"
_RHP = "#e8590c"


def _num(x: float | None, digits: int = 4) -> str:
    return "∞" if x is None else f"{x:.{digits}g}"


def _complex(re: float, im: float) -> str:
    if im == 0:
        return _num(re)
    return f"{_num(re)} {'+' if im > 0 else '−'} {_num(abs(im))}j"


def _row(cells: list[str], head: bool = False) -> str:
    tag = "th" if head else "td"
    return "<tr>" + "".join(f'<{tag} style="text-align:right;{_PAD}">{c}</{tag}>'
                            for c in cells) + "</tr>"


def _gains(rows: list[str], label: str, gain: object) -> None:
    for i, name in enumerate(("f", "τ")):
        rows.append(_row([f"{label} {name}", *(_num(float(v)) for v in gain[i])]))  # type: ignore[index]


def _margins(rows: list[str], a: AxisInsight) -> None:
    rows.append(_row(["loop at", "GM", "PM [°]", "disk α"], head=True))
    for m in a.margins:
        gm = _num(m.gain_margin, 3) + (" ↓" if m.gain_margin is not None
                                       and m.gain_margin < 1 else "")
        pm = "–" if m.phase_margin_deg is None else f"{m.phase_margin_deg:.1f}"
        rows.append(_row(["f" if m.input == "f" else "τ", gm, pm, _num(m.disk_margin, 3)]))


def axis_table(run: RunResult, a: AxisInsight) -> str:
    """One axis: gains, poles (and their discrete |z|), margins and the zeros of v/f."""
    rows = [_row([f"<b>{a.axis}</b>", "v", "φ", "φ̇"], head=True)]
    given = getattr(run.scenario, a.axis).K is not None
    _gains(rows, "K given" if given else "K", run.axis(a.axis).design.K)
    _gains(rows, "K<sub>d</sub>", a.discrete.K)
    rows.append(_row(["pole", "ζ", "ω<sub>n</sub> [rad/s]", "|z|"], head=True))
    for p, z in zip(a.poles, a.discrete_poles, strict=True):
        rows.append(_row([_complex(p.re, p.im), f"{p.damping:.3f}",
                          _num(p.natural_frequency_radps), f"{z.magnitude:.5f}"]))
    _margins(rows, a)
    zeros = a.channel_zeros[0].zeros
    text = ", ".join(_complex(float(z.real), float(z.imag)) for z in zeros) or "none"
    rhp = ", ".join(_num(float(z.real)) for z in a.rhp_zeros)
    note = (f' <span style="color:{_RHP}">(RHP {rhp}: reverse action)</span>' if rhp else "")
    period = f"{1000 * a.discrete.dt_s:g} ms"
    return ('<table style="border-collapse:collapse;width:98%;margin-bottom:4px">'
            + "".join(rows) + "</table>"
            + f'<div style="{_PAD}">zeros of v/f: {text}{note} · K<sub>d</sub>: lqrd'
              f"{' of Q, R (not of the given K)' if given else ''} at {period}</div>")


def design_table(run: RunResult, insight: RunInsight) -> str:
    """Both axes' tables (HTML), pitch then roll."""
    body = "".join(axis_table(run, insight.axis(axis)) for axis in AXES)
    return f'<div style="font-size:0.75em">{body}</div>'
