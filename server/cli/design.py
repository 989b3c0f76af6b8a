"""``kdmr lqr``: an axis' LQR gains, poles and zeros, as text or the REST body."""

from __future__ import annotations

import argparse
import json
from typing import Any

from server.cli.exits import OK


def add_design(sub: Any) -> None:
    """The ``lqr`` command."""
    lqr = sub.add_parser("lqr", help="LQR gains, poles and zeros of one axis")
    lqr.add_argument("--axis", choices=["pitch", "roll"], default="pitch")
    lqr.add_argument("--preset", default=None, help="take Q, R from this preset")
    lqr.add_argument("--json", action="store_true", help="print the REST body")
    lqr.set_defaults(func=_lqr)


def _lqr(args: argparse.Namespace) -> int:
    from server.schemas import LqrRequest
    from server.service import TunerService

    body = TunerService(None, None).design(LqrRequest(axis=args.axis, preset=args.preset))
    if args.json:
        print(json.dumps(body.model_dump(mode="json"), indent=1))
        return OK

    def fmt(rows: list[list[float]]) -> str:
        return "\n".join("  [" + ", ".join(f"{x: .6g}" for x in r) + "]" for r in rows)

    def pairs(zs: list[tuple[float, float]]) -> str:
        return ", ".join(f"{re:.4g}{im:+.4g}j" if im else f"{re:.4g}" for re, im in zs)

    print(f"{args.axis} axis, preset {args.preset or '(defaults)'}: u = K (x_d - x), "
          "x = [v, phi, phi_dot], u = [f, tau]")
    print(f"K =\n{fmt(body.K)}")
    print(f"closed-loop poles: {pairs(body.closed_loop_poles)}")
    print(f"zeros of v/f:      {pairs(body.zeros)}")
    return OK
