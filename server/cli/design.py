"""``kdmr lqr``: one axis' LQR design and its insight, as text or the REST body.

The weights come from a preset, from ``--Q`` / ``--R`` (a diagonal, a full row-major list or a
JSON matrix) or from Bryson's rule (``--bryson v=1,f=182.6,tau=0.1``); the text shows K, the
discrete K_d, the poles with their damping and natural frequency, the zeros of v/f (the
right-half-plane one), the margins of each broken loop and the 1 m/s step's timing.
"""

from __future__ import annotations

import argparse
import json
import re
from typing import Any

from server.cli.exits import OK, CliError

#: Short spellings of Bryson's limits (``--bryson v=1,f=200,tau=10``).
BRYSON_ALIASES = {"v": "v_error_max_mps", "phi": "phi_max_rad", "phi_dot": "phi_dot_max_radps",
                  "f": "f_max_n", "tau": "tau_max_nm"}


def parse_matrix(text: str, n: int, option: str) -> list[list[float]]:
    """An n x n matrix from text.

    ``n`` numbers are its diagonal, ``n * n`` numbers its rows, or a JSON matrix ``[[...]]``.

    Raises:
        CliError: naming ``option`` and what it must be (exit status 2).
    """
    try:
        if text.strip().startswith("["):
            rows = json.loads(text)
            return [[float(v) for v in row] for row in rows]
        values = [float(v) for v in re.split(r"[,;\s]+", text.strip()) if v]
    except (ValueError, TypeError) as exc:
        raise CliError(f"{option}: not numbers ({exc})") from None
    if len(values) == n:
        return [[values[i] if i == j else 0.0 for j in range(n)] for i in range(n)]
    if len(values) == n * n:
        return [values[i * n:(i + 1) * n] for i in range(n)]
    raise CliError(f"{option}: give {n} numbers (the diagonal), {n * n} (row-major) or a JSON "
                   f"matrix, got {len(values)} numbers")


def parse_bryson(text: str) -> dict[str, float]:
    """``name=value`` pairs (comma- or space-separated; short names v, phi, phi_dot, f, tau).

    Raises:
        CliError: an unknown name or a value that is not a number (exit status 2).
    """
    out: dict[str, float] = {}
    for item in re.split(r"[,\s]+", text.strip()):
        if not item:
            continue
        name, sep, value = item.partition("=")
        key = BRYSON_ALIASES.get(name, name)
        if not sep or key not in BRYSON_ALIASES.values():
            raise CliError(f"--bryson: {item!r} is not name=value with a name of "
                           f"{', '.join(BRYSON_ALIASES)} (or {', '.join(BRYSON_ALIASES.values())})")
        try:
            out[key] = float(value)
        except ValueError:
            raise CliError(f"--bryson: {name} = {value!r} is not a number") from None
    return out


def _pairs(zs: list[tuple[float, float]]) -> str:
    return ", ".join(f"{re:.4g}{im:+.4g}j" if im else f"{re:.4g}" for re, im in zs) or "none"


def _matrix(rows: list[list[float]]) -> str:
    return "\n".join("  [" + ", ".join(f"{x: .6g}" for x in r) + "]" for r in rows)


def _g(value: float | None, unit: str = "") -> str:
    return "inf" if value is None else f"{value:.4g}{unit}"


def design_text(body: Any, label: str) -> str:
    """An ``LqrResponse`` as the text ``kdmr lqr`` prints."""
    lines = [f"{body.axis} axis, {label}: u = K (x_d - x), x = [v, phi, phi_dot], u = [f, tau]",
             f"Q =\n{_matrix(body.Q)}", f"R =\n{_matrix(body.R)}", f"K =\n{_matrix(body.K)}"]
    if body.K_discrete is not None:
        lines.append(f"K_discrete (lqrd, held for dt = {body.dt_s:g} s) =\n"
                     f"{_matrix(body.K_discrete)}")
    lines.append(f"closed-loop poles: {_pairs(body.closed_loop_poles)}")
    for p in body.poles or []:
        lines.append(f"  {p.re:.4g}{p.im:+.4g}j  zeta {p.damping:.3f}  "
                     f"wn {p.natural_frequency_radps:.4g} rad/s")
    for p in body.discrete_poles or []:
        lines.append(f"  discrete z {p.re:.6g}{p.im:+.4g}j  |z| {p.magnitude:.6f}  "
                     f"zeta {p.damping:.3f}  wn {p.natural_frequency_radps:.4g} rad/s")
    rhp = body.channel_zeros[0].rhp_zeros if body.channel_zeros else []
    lines.append(f"zeros of v/f:      {_pairs(body.zeros)}"
                 + (f"  (right half plane: {_pairs(rhp)}: the reverse action)" if rhp else ""))
    if body.margins:
        lines.append("margins, the loop broken at one input (the other closed):")
    for m in body.margins or []:
        gm = ("inf" if m.gain_margin is None else
              f"{m.gain_margin:.4g}{' (reduction)' if m.gain_margin < 1 else ''} at "
              f"{m.phase_crossover_radps:.4g} rad/s")
        pm = ("none" if m.phase_margin_deg is None else
              f"{m.phase_margin_deg:.1f} deg at {m.gain_crossover_radps:.4g} rad/s")
        at = "w -> inf" if m.disk_margin_radps is None else f"{m.disk_margin_radps:.4g} rad/s"
        lines.append(f"  {m.input:<4} GM {gm}; PM {pm}; disk {m.disk_margin:.4g} (gain "
                     f"{_g(m.disk_gain_margin)}, phase {m.disk_phase_margin_deg:.1f} deg) "
                     f"at {at}")
    if body.step is not None:
        s = body.step
        lines.append(f"1 m/s step: rise {_g(s.rise_time_s, ' s')}, settling "
                     f"({100 * s.settling_band:g} %) {_g(s.settling_time_s, ' s')}, undershoot "
                     f"{s.undershoot_mps:.4g} m/s, overshoot {s.overshoot_pct:.3g} %")
    return "\n".join(lines)


def run_lqr(args: argparse.Namespace) -> int:
    """``kdmr lqr``: a preset, ``--Q``/``--R`` or ``--bryson``; text or ``--json``."""
    from pydantic import ValidationError

    from server.schemas import BrysonRequest, LqrRequest
    from server.service import TunerService

    service = TunerService(None, None)
    common = {"axis": args.axis, "control_rate_hz": args.control_rate_hz,
              "settling_band": args.settling_band}
    try:
        if args.bryson is not None:
            if args.preset or args.Q or args.R:
                raise CliError("--bryson gives Q and R itself: leave out --preset, --Q, --R")
            limits = parse_bryson(args.bryson)
            body = service.design_bryson(BrysonRequest.model_validate({**common, **limits}))
            label = "Bryson's rule of " + ", ".join(f"{k} {v:g}" for k, v in limits.items())
        else:
            Q = parse_matrix(args.Q, 3, "--Q") if args.Q else None  # noqa: N806
            R = parse_matrix(args.R, 2, "--R") if args.R else None  # noqa: N806
            body = service.design(LqrRequest(**common, preset=args.preset, Q=Q, R=R))
            label = f"preset {args.preset or '(defaults)'}" + (
                " with --Q/--R" if Q is not None or R is not None else "")
    except ValidationError as exc:  # a request field out of its limits (named)
        err = exc.errors()[0]
        raise CliError(f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}") from None
    if args.json:
        print(json.dumps(body.model_dump(mode="json"), indent=1))
        return OK
    print(design_text(body, label))
    return OK


def add_design(sub: Any) -> None:
    """The ``lqr`` command."""
    lqr = sub.add_parser("lqr", help="LQR gains of one axis with poles, zeros, margins and "
                                     "the discrete gain")
    lqr.add_argument("--axis", choices=["pitch", "roll"], default="pitch")
    lqr.add_argument("--preset", default=None, help="take Q, R from this preset")
    weights = (("--Q", "Q", "state weight: 3 numbers (diagonal), 9 (row-major) or a JSON "
                            "matrix"),
               ("--R", "R", "input weight: 2 numbers (diagonal), 4 (row-major) or a JSON "
                            "matrix"),
               ("--bryson", "LIMITS", "Bryson's rule from the largest acceptable excursions, "
                                      "e.g. 'v=1,f=182.6,tau=0.1' (names v, phi, phi_dot, f, "
                                      "tau; a state left out is not weighted)"))
    for flag, metavar, text in weights:
        lqr.add_argument(flag, default=None, metavar=metavar, help=text)
    for flag, text in (("--control-rate-hz", "rate of the discrete gain (default 1000)"),
                       ("--settling-band", "settling band of the step, a fraction (default "
                                           "0.02)")):
        lqr.add_argument(flag, type=float, default=None, help=text)
    lqr.add_argument("--json", action="store_true", help="print the REST body")
    lqr.set_defaults(func=run_lqr)
