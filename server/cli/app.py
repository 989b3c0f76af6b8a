"""The ``kdmr`` parser and entry point.

Each command's module adds its parser; an error becomes one line on stderr and an exit
status (:mod:`server.cli.exits`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from server.cli.design import add_design
from server.cli.exits import BAD_INPUT, UNAVAILABLE, CliError
from server.cli.gains import add_gains
from server.cli.run import add_run
from server.cli.runs import add_runs
from server.cli.serve import add_serve
from server.cli.study import add_study


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of ``kdmr``."""
    from server.config import package_version

    parser = argparse.ArgumentParser(
        prog="kdmr", description="KDMR Tuner",
        epilog="exit status: 0 done and every check passed, 1 a check failed, 2 bad input, "
               "3 the store or the server failed")
    parser.add_argument("--version", action="version", version=f"kdmr {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (add_serve, add_run, add_runs, add_study, add_design, add_gains):
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``kdmr`` console script: run the command, exit with its status."""
    from kdmr_core.errors import KdmrError
    from server.store import RunNotFoundError, StoreError

    args = build_parser().parse_args(argv)
    try:
        code = args.func(args)
    except CliError as exc:
        print(f"kdmr {args.command}: {exc}", file=sys.stderr)
        code = exc.code
    except KdmrError as exc:  # a field the core refuses (named)
        print(f"kdmr {args.command}: {exc}", file=sys.stderr)
        code = BAD_INPUT
    except (StoreError, RunNotFoundError, OSError) as exc:
        print(f"kdmr {args.command}: {exc}", file=sys.stderr)
        code = UNAVAILABLE
    sys.exit(code)
