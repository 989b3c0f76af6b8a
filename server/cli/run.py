"""``kdmr run``: run a scenario (a file, or stdin), print its metrics, gate on checks."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from server.cli.backends import EXPORTS, export_suffix, open_runs
from server.cli.checks import DEFAULT_CHECKS, evaluate, parse_check
from server.cli.common import progress, server_options, store_options
from server.cli.exits import BAD_INPUT, CHECK_FAILED, OK, CliError
from server.cli.table import metrics_table


def add_run(sub: Any) -> None:
    """The ``run`` command."""
    run = sub.add_parser(
        "run", help="run a scenario file (YAML or JSON, the REST schema) and check it",
        description="Run a scenario, store it, print its metrics. Exit status: 0 every check "
                    "passed, 1 a check failed (by default: the arm diverged, a tip-over, a "
                    "motor voltage over the supply), 2 bad input, 3 the store or server failed.")
    run.add_argument("scenario", help="scenario.yaml | scenario.json | - (stdin)")
    run.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                     dest="assignments", help="change a field on top of the file, e.g. "
                                              "pitch.R[0][0]=1e-4 or arm.payload_kg=8; repeat")
    run.add_argument("--check", action="append", default=[], metavar="EXPR", dest="checks",
                     help="fail (exit 1) unless METRIC OP VALUE holds, e.g. "
                          "'pitch.zmp_margin_min_norm>=0.3'; any registry metric; repeat")
    run.add_argument("--no-default-checks", action="store_true",
                     help=f"do not check {', '.join(DEFAULT_CHECKS)}")
    run.add_argument("--json", action="store_true",
                     help="print the id, link, metrics and checks as JSON instead of a table")
    run.add_argument("-o", "--output", type=Path, default=None,
                     help="also write the run: " + "; ".join(f"{s} {w}"
                                                             for s, w in EXPORTS.items()))
    store_options(run)
    server_options(run)
    run.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """Run, write, print, check; the exit status."""
    from kdmr_core.errors import ParameterError
    from server.cli.overrides import apply_overrides

    suffix = export_suffix(args.output) if args.output is not None else None
    try:
        checks = [parse_check(c) for c in args.checks] + (
            [] if args.no_default_checks else [parse_check(c) for c in DEFAULT_CHECKS])
        request = apply_overrides(_read_request(args.scenario), args.assignments)
    except ParameterError as exc:
        raise CliError(str(exc), BAD_INPUT) from exc
    runs = open_runs(args)
    try:
        with progress("running"):
            body = runs.run(request)
        if suffix is not None:
            args.output.write_bytes(runs.export(body.id, suffix))
        link = runs.link(body)
    finally:
        runs.close()
    metrics = body.metrics.model_dump(mode="json")
    results = evaluate(checks, metrics)
    failed = [(c, got) for c, ok, got in results if not ok]
    if args.json:
        print(json.dumps({"id": body.id, "share_url": link, "metrics": metrics,
                          "checks": [{"check": c.text, "passed": ok, "value": got}
                                     for c, ok, got in results],
                          "passed": not failed}, indent=2))
    else:
        print(metrics_table(metrics))
        print(f"\nrun {body.id}" + (f"  {link}" if link else "  (stored; no link: where the "
                                                               "store is served is unknown, "
                                                               "--public-url)"))
        if args.output:
            print(f"wrote {args.output}")
    for check, got in failed:
        print(f"kdmr run: check failed: {check.text} (got {json.dumps(got)})", file=sys.stderr)
    return CHECK_FAILED if failed else OK


def _read_request(source: str) -> Any:
    """The run request of a scenario file, or of stdin for ``-``."""
    from kdmr_core.errors import ParameterError
    from server.scenario_files import parse_scenario, read_scenario

    if source != "-":
        return read_scenario(Path(source))
    text = sys.stdin.read()
    if not text.strip():
        raise ParameterError("file", "stdin is empty (pipe a scenario, or {} for the defaults)")
    return parse_scenario(text, ".json" if text.lstrip().startswith("{") else ".yaml")
