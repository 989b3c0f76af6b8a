"""The ``kdmr`` command line: serve, run a scenario file, design gains, export them."""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from server.cli_design import add_commands


def settings_from_args(args: argparse.Namespace) -> Any:
    """Settings from the options given, the rest from KDMR_* variables and defaults."""
    from pydantic import ValidationError

    from server.config import Settings

    names = ("host", "port", "data_dir", "public_url", "cors_origins", "max_running",
             "max_queued", "scheduler", "workers")
    given = {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
    try:
        return Settings(**given)
    except ValidationError as exc:
        problems = "; ".join(f"{e['loc'][0]}: {e['msg']}" for e in exc.errors())
        sys.exit(f"kdmr {args.command}: {problems}")


def numba_cache_dir(data_dir: Path) -> Path | None:
    """Where numba should cache compiled kernels, or None to keep its own choice.

    ``NUMBA_CACHE_DIR`` set by the user wins. Otherwise numba caches next to the sources;
    when that folder is not writable (a read-only install) the cache goes under the data
    folder, which the server must be able to write anyway.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    package = Path(__file__).resolve().parents[1] / "kdmr_core"
    if os.access(package, os.W_OK):
        return None
    return data_dir / "numba-cache"


def _use_numba_cache(data_dir: Path) -> None:
    """Point numba at a writable cache if it needs one; before numba is first imported."""
    cache = numba_cache_dir(data_dir)
    if cache is not None:
        os.environ["NUMBA_CACHE_DIR"] = str(cache)


def _serve(args: argparse.Namespace) -> None:
    settings = settings_from_args(args)
    _use_numba_cache(settings.data_dir)

    import uvicorn

    from server.main import create_app
    from server.store import StoreError

    try:
        app = create_app(settings)
    except StoreError as exc:
        sys.exit(f"kdmr serve: {exc}")
    # calibrate m_c and load the compiled kernels before the first request pays for them
    app.state.service.warm_up()
    # simulations hold the GIL in short numpy steps; handing it over more often keeps
    # /healthz answering under load at no cost in throughput (README, "Load")
    sys.setswitchinterval(0.001)
    # the only websocket is the dashboard's relay, whose frames viser already compressed
    # (zstd) or that are raw float buffers: deflating them again costs the GIL for nothing
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=args.log_level,
                ws_per_message_deflate=False)


@contextmanager
def _progress(label: str, after_s: float = 1.0) -> Iterator[None]:
    """Show elapsed time on stderr while a long step runs (nothing for short ones)."""
    done = threading.Event()
    start = time.monotonic()

    def tick() -> None:
        if done.wait(after_s) or not sys.stderr.isatty():
            return
        while not done.wait(0.2):
            print(f"\r{label}… {time.monotonic() - start:.1f} s", end="", file=sys.stderr)
        print("\r" + " " * (len(label) + 12) + "\r", end="", file=sys.stderr)

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()


def metrics_table(metrics: dict[str, dict[str, Any]]) -> str:
    """A run's metrics as aligned text: the axes side by side, then the arm.

    The rows are the registry's (:func:`kdmr_core.registry.table_rows`).
    """
    from kdmr_core.metric_catalog import METRIC_GROUPS
    from kdmr_core.registry import table_rows

    blocks = []
    for group in METRIC_GROUPS:
        columns = [p for p in group.prefixes if p in metrics]
        if not columns:
            continue
        title = "" if len(columns) > 1 else columns[0]
        rows = [[title, *columns]] if len(columns) > 1 else []
        for row in table_rows(group):
            label = row.label if len(columns) > 1 else f"{columns[0]} {row.label}"
            rows.append([label, *(row.cell(metrics[c])[0] for c in columns)])
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        blocks.append("\n".join(
            "  ".join(c.ljust(w) if i == 0 or len(columns) == 1 else c.rjust(w)
                      for i, (c, w) in enumerate(zip(r, widths, strict=True))).rstrip()
            for r in rows))
    return "\n\n".join(blocks)


def _run(args: argparse.Namespace) -> None:
    settings = settings_from_args(args)
    _use_numba_cache(settings.data_dir)

    from kdmr_core.errors import KdmrError
    from server.api.encoding import encode
    from server.scenario_files import read_scenario
    from server.service import TunerService
    from server.store import FILENAME, RunStore, StoreError

    try:
        request = read_scenario(args.scenario)
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = RunStore(settings.data_dir / FILENAME)
    except (KdmrError, StoreError, OSError) as exc:
        sys.exit(f"kdmr run: {exc}")
    try:
        service = TunerService(store, settings.public_url, fallback_url=settings.base_url)
        with _progress("running"):
            stored = service.create_run(request)
        out: Path | None = args.output
        if out is not None:
            if out.suffix.lower() == ".csv":
                with out.open("w", newline="", encoding="utf-8") as f:
                    for chunk in service.series_csv(stored.id):
                        f.write(chunk)
            else:
                out.write_bytes(encode(service.stored_body(stored)))
    except KdmrError as exc:
        sys.exit(f"kdmr run: {exc}")
    finally:
        store.close()
    print(metrics_table(stored.metrics))
    print(f"\nrun {stored.id}  {service.share_url(stored.id)}"
          + (f"\nwrote {args.output}" if args.output else ""))


def _study(args: argparse.Namespace) -> None:
    settings = settings_from_args(args)
    _use_numba_cache(settings.data_dir)

    from server.main import study_service
    from server.service import TunerService
    from server.store import FILENAME, RunStore, StoreError
    from server.studies.cli import run_study

    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = RunStore(settings.data_dir / FILENAME)
    except (StoreError, OSError) as exc:
        sys.exit(f"kdmr study: {exc}")
    service = TunerService(store, settings.public_url, fallback_url=settings.base_url)
    studies = study_service(store, service, settings)
    try:
        code = run_study(studies, args.spec, args.output)
    finally:
        studies.runner.shutdown()
        studies.runner.cluster.close()
        store.close()
    sys.exit(code)


def _urdf(_: argparse.Namespace) -> None:
    from server.service import TunerService

    sys.stdout.write(TunerService.robot_urdf())  # the same text GET /api/v1/robot.urdf serves


def _warm_up(args: argparse.Namespace) -> None:
    settings = settings_from_args(args)
    _use_numba_cache(settings.data_dir)
    from server.service import TunerService

    start = time.monotonic()
    TunerService(None, None).warm_up()
    print(f"kernels ready in {time.monotonic() - start:.1f} s "
          f"(numba cache: {os.environ.get('NUMBA_CACHE_DIR') or 'beside the sources'})")


def _cluster_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="run studies on this Dask scheduler, e.g. tcp://host:8786 "
                             "(default $KDMR_SCHEDULER, else an embedded LocalCluster)")
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster worker processes (default $KDMR_WORKERS, else one "
                             "a core)")


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of ``kdmr``."""
    parser = argparse.ArgumentParser(prog="kdmr", description="KDMR Tuner")
    sub = parser.add_subparsers(dest="command", required=True)

    serve = sub.add_parser("serve", help="start the REST API and the dashboard")
    serve.add_argument("--host", default=None,
                       help="interface (default $KDMR_HOST, else 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None,
                       help="port (default $KDMR_PORT, else 8000)")
    serve.add_argument("--data-dir", type=Path, default=None,
                       help="folder of the run store (default $KDMR_DATA_DIR, else ./data)")
    serve.add_argument("--public-url", default=None,
                       help="base URL of share links, e.g. https://kdmr.example.org "
                            "(default $KDMR_PUBLIC_URL, else http://HOST:PORT)")
    serve.add_argument("--cors-origin", action="append", metavar="ORIGIN", dest="cors_origins",
                       help="let pages of ORIGIN (e.g. https://tools.example.org) call the "
                            "API from a browser; repeat for more; default none "
                            "($KDMR_CORS_ORIGINS)")
    serve.add_argument("--max-running", type=int, default=None,
                       help="simulations at once (default one a core, $KDMR_MAX_RUNNING)")
    serve.add_argument("--max-queued", type=int, default=None,
                       help="requests that may wait for a slot before new runs are refused "
                            "with 503 (default 16, $KDMR_MAX_QUEUED)")
    _cluster_options(serve)
    serve.add_argument("--log-level", default="info",
                       choices=["critical", "error", "warning", "info", "debug"])
    serve.set_defaults(func=_serve)

    run = sub.add_parser("run", help="run a scenario file (YAML or JSON, the REST schema)")
    run.add_argument("scenario", type=Path, help="scenario.yaml | scenario.json")
    run.add_argument("-o", "--output", type=Path, default=None,
                     help="write the run: out.csv (series) or out.json (the REST body)")
    run.add_argument("--data-dir", type=Path, default=None,
                     help="run store to keep it in (default $KDMR_DATA_DIR, else ./data)")
    run.add_argument("--public-url", default=None, help="base URL of the printed share link")
    run.set_defaults(func=_run)

    study = sub.add_parser("study", help="run a design study (sweep, robustness, tune) from "
                                         "a YAML or JSON spec")
    study.add_argument("spec", type=Path, help="study.yaml | study.json")
    study.add_argument("-o", "--output", type=Path, default=None,
                       help="write the member table as CSV")
    study.add_argument("--data-dir", type=Path, default=None,
                       help="store to keep the study and its runs in (default "
                            "$KDMR_DATA_DIR, else ./data)")
    study.add_argument("--public-url", default=None, help="base URL of the printed links")
    _cluster_options(study)
    study.set_defaults(func=_study)

    add_commands(sub)  # lqr, gains

    urdf = sub.add_parser("urdf", help="print the URDF of KDMR-1 (kdmr urdf > kdmr1.urdf)")
    urdf.set_defaults(func=_urdf)

    warm = sub.add_parser("warm-up", help="compile (or load) the numba kernels and calibrate, "
                                          "e.g. while building an image")
    warm.add_argument("--data-dir", type=Path, default=None,
                      help="fallback numba cache under DATA_DIR when the install is read-only")
    warm.set_defaults(func=_warm_up)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``kdmr`` console script."""
    args = build_parser().parse_args(argv)
    args.func(args)
