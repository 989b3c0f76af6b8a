"""``kdmr gains``: the controller of a stored run or of a scenario file, as a file to use.

Formats: yaml, json (both carry the scenario, so ``kdmr run`` reads them back), c (a C99
header), matlab, ros2 (a parameters file); see :mod:`server.gains_export`.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Any

from server.cli.exits import OK, UNAVAILABLE, CliError


def run_gains(args: argparse.Namespace) -> int:
    """``kdmr gains RUN_ID_OR_SCENARIO``: the controller as yaml, json, c, matlab or ros2.

    Raises:
        CliError: neither a file nor a run id (2), no store where the id is looked up (3).
    """
    from kdmr_core.scenario import RUN_ID_PATTERN, resolve
    from server.cli.common import settings_from_args
    from server.gains_export import gains_file, scenario_gains_document
    from server.scenario_files import read_scenario
    from server.service import TunerService
    from server.store import FILENAME, RunStore

    source: str = args.source
    if Path(source).is_file():
        exported = gains_file(scenario_gains_document(resolve(read_scenario(Path(source)))),
                              args.format, f"kdmr-gains-{Path(source).stem}")
    elif re.fullmatch(RUN_ID_PATTERN, source):
        data_dir = settings_from_args(args).data_dir
        if not (data_dir / FILENAME).exists():
            raise CliError(f"no run store in {data_dir} (--data-dir)", UNAVAILABLE)
        store = RunStore(data_dir / FILENAME)
        try:
            exported = TunerService(store, None).gains(source, args.format)
        finally:
            store.close()
    else:
        raise CliError(f"{source!r} is neither a scenario file nor a run id")
    if args.output is None:
        sys.stdout.write(exported.text)
        return OK
    out = args.output / exported.filename if args.output.is_dir() else args.output
    out.write_text(exported.text, encoding="utf-8")
    print(f"wrote {out}", file=sys.stderr)
    return OK


def add_gains(sub: Any) -> None:
    """The ``gains`` command."""
    from server.gains_export import EXPORT_FORMATS

    gains = sub.add_parser("gains", help="export the controller of a stored run or a "
                                         "scenario file (K continuous and discrete, ...)")
    gains.add_argument("source", metavar="RUN_ID_OR_SCENARIO",
                       help="a run id in the store, or a scenario file (.yaml, .json)")
    gains.add_argument("--format", choices=list(EXPORT_FORMATS), default="yaml")
    gains.add_argument("-o", "--output", type=Path, default=None,
                       help="write to this file (or into this folder, named after the run); "
                            "default stdout")
    gains.add_argument("--data-dir", type=Path, default=None,
                       help="run store to look the id up in (default $KDMR_DATA_DIR, else "
                            "./data)")
    gains.set_defaults(func=run_gains)
