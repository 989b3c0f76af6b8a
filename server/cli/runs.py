"""``kdmr runs ls | show ID | export ID -o FILE`` and ``kdmr export``: stored runs.

On the local store, or on a server with ``--server URL``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from server.cli.backends import EXPORTS, export_suffix, open_runs
from server.cli.common import server_options, store_options
from server.cli.exits import OK
from server.cli.table import metrics_table


def add_runs(sub: Any) -> None:
    """The ``runs`` command group and the ``export`` shortcut."""
    runs = sub.add_parser("runs", help="stored runs: ls, show ID, export ID -o FILE")
    verbs = runs.add_subparsers(dest="verb", required=True)
    ls = verbs.add_parser("ls", help="list stored runs, newest first")
    ls.add_argument("--limit", type=int, default=20, help="runs to list (default 20)")
    ls.add_argument("--before", default=None, metavar="ID", help="older than this run")
    ls.add_argument("--json", action="store_true", help="print the REST page as JSON")
    ls.set_defaults(func=_ls)
    show = verbs.add_parser("show", help="a stored run's metrics and link")
    show.add_argument("run_id", metavar="ID")
    show.add_argument("--json", action="store_true", help="print the REST body without "
                                                          "its series, as JSON")
    show.set_defaults(func=_show)
    for parser in (ls, show, _export_parser(verbs, "export")):
        store_options(parser)
        server_options(parser)
    export = _export_parser(sub, "export")
    store_options(export)
    server_options(export)


def _export_parser(sub: Any, name: str) -> argparse.ArgumentParser:
    export = sub.add_parser(name, help="write a stored run to a file: "
                                       "run.html (offline copy), .csv, .json, .npz, .yaml")
    export.add_argument("run_id", metavar="ID")
    export.add_argument("-o", "--output", type=Path, required=True,
                        help="; ".join(f"{s} {w}" for s, w in EXPORTS.items()))
    export.set_defaults(func=_export)
    return export


def _ls(args: argparse.Namespace) -> int:
    runs = open_runs(args)
    try:
        page = runs.page(args.limit, args.before)
    finally:
        runs.close()
    if args.json:
        print(page.model_dump_json(indent=2))
        return OK
    for item in page.items:
        keys = " ".join(f"{group}.{k}={v:.4g}" if isinstance(v, float) else f"{group}.{k}={v}"
                        for group, values in item.metrics.items() for k, v in values.items())
        print(f"{item.id}  {item.created_at:%Y-%m-%d %H:%M:%S}  {item.preset or '-':<16} {keys}")
    if page.next_before:
        print(f"(more: --before {page.next_before})")
    return OK


def _show(args: argparse.Namespace) -> int:
    runs = open_runs(args)
    try:
        body = runs.get(args.run_id)
        link = runs.link(body)
    finally:
        runs.close()
    if args.json:
        print(json.dumps(body.model_dump(mode="json", exclude={"series"}), indent=2))
        return OK
    print(metrics_table(body.metrics.model_dump(mode="json")))
    print(f"\nrun {body.id}  stored {body.created_at:%Y-%m-%d %H:%M:%S} UTC"
          + (f"  {link}" if link else ""))
    return OK


def _export(args: argparse.Namespace) -> int:
    suffix = export_suffix(args.output)
    runs = open_runs(args)
    try:
        args.output.write_bytes(runs.export(args.run_id, suffix))
    finally:
        runs.close()
    print(f"wrote {args.output}")
    return OK
