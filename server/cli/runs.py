"""``kdmr runs ls | show ID | export ID -o FILE`` and ``kdmr export``: stored runs.

On the local store, or on a server with ``--server URL``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from server.cli.backends import EXPORTS, Listing, export_suffix, open_runs
from server.cli.common import server_options, store_options
from server.cli.exits import OK
from server.cli.table import metrics_table


def add_runs(sub: Any) -> None:
    """The ``runs`` command group and the ``export`` shortcut."""
    runs = sub.add_parser("runs", help="stored runs: ls, show ID, edit ID, rm ID, "
                                       "export ID -o FILE")
    verbs = runs.add_subparsers(dest="verb", required=True)
    ls = verbs.add_parser("ls", help="list stored runs, newest first")
    ls.add_argument("--limit", type=int, default=20, help="runs to list (default 20)")
    ls.add_argument("--before", default=None, metavar="ID", help="older than this run")
    ls.add_argument("--tag", action="append", default=[], dest="tags",
                    help="only runs with this tag (repeat: all of them)")
    ls.add_argument("--preset", default=None, help="only runs of this preset")
    ls.add_argument("-q", "--query", default=None, dest="q",
                    help="only runs whose name or notes contain this text (any case)")
    ls.add_argument("--sort", default="-created_at",
                    help="created_at, -created_at (default, newest first) or a metric name, "
                         "e.g. pitch.settling_time_s (descending: --sort=-NAME)")
    ls.add_argument("--json", action="store_true", help="print the REST page as JSON")
    ls.set_defaults(func=_ls)
    show = verbs.add_parser("show", help="a stored run's metrics and link")
    show.add_argument("run_id", metavar="ID")
    show.add_argument("--json", action="store_true", help="print the REST body without "
                                                          "its series, as JSON")
    show.set_defaults(func=_show)
    edit = verbs.add_parser("edit", help="name a run, write its notes, tag it")
    edit.add_argument("run_id", metavar="ID")
    edit.add_argument("--name", default=None, help="its name ('' clears it)")
    edit.add_argument("--notes", default=None, help="its notes ('' clears them)")
    edit.add_argument("--tag", action="append", default=None, dest="tags",
                      help="its tags, replacing the old ones (repeat; --tag '' clears them)")
    edit.set_defaults(func=_edit)
    rm = verbs.add_parser("rm", help="delete a run (its links answer 410 Gone after)")
    rm.add_argument("run_id", metavar="ID")
    rm.set_defaults(func=_rm)
    for parser in (ls, show, edit, rm, _export_parser(verbs, "export")):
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
        page = runs.page(args.limit, args.before,
                         Listing(tuple(args.tags), args.preset, args.q, args.sort))
    finally:
        runs.close()
    if args.json:
        print(page.model_dump_json(indent=2))
        return OK
    for item in page.items:
        keys = " ".join(f"{group}.{k}={v:.4g}" if isinstance(v, float) else f"{group}.{k}={v}"
                        for group, values in item.metrics.items() for k, v in values.items())
        title = item.name or item.preset or "-"
        tags = f" [{', '.join(item.tags)}]" if item.tags else ""
        print(f"{item.id}  {item.created_at:%Y-%m-%d %H:%M:%S}  {title:<20}{tags}  {keys}")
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
    if body.name or body.notes or body.tags:
        print("\n".join(line for line in (
            body.name and f"name:  {body.name}", body.tags and f"tags:  {', '.join(body.tags)}",
            body.notes and f"notes: {body.notes}") if line) + "\n")
    print(metrics_table(body.metrics.model_dump(mode="json")))
    print(f"\nrun {body.id}  stored {body.created_at:%Y-%m-%d %H:%M:%S} UTC"
          + (f"  {link}" if link else ""))
    return OK


def _edit(args: argparse.Namespace) -> int:
    changes: dict[str, Any] = {k: (v or None) for k, v in
                               (("name", args.name), ("notes", args.notes)) if v is not None}
    if args.tags is not None:
        changes["tags"] = [t for t in args.tags if t]
    runs = open_runs(args)
    try:
        item = runs.edit(args.run_id, changes)
    finally:
        runs.close()
    print(f"{item.id}  name: {item.name or '-'}  tags: {', '.join(item.tags) or '-'}")
    return OK


def _rm(args: argparse.Namespace) -> int:
    runs = open_runs(args)
    try:
        runs.delete(args.run_id)
    finally:
        runs.close()
    print(f"deleted {args.run_id}")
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
