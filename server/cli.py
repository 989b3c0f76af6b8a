"""The ``kdmr`` command line."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path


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


def _serve(args: argparse.Namespace) -> None:
    cache = numba_cache_dir(args.data_dir)
    if cache is not None:  # must be set before numba is first imported
        os.environ["NUMBA_CACHE_DIR"] = str(cache)

    import uvicorn
    from pydantic import ValidationError

    from server.config import Settings
    from server.main import create_app
    from server.store import StoreError

    options = {"public_url": args.public_url, "cors_origins": args.cors_origin or None,
               "max_running": args.max_running, "max_queued": args.max_queued}
    given = {k: v for k, v in options.items() if v is not None}  # else env, else default
    try:
        settings = Settings(host=args.host, port=args.port, data_dir=args.data_dir, **given)
        app = create_app(settings)
    except ValidationError as exc:
        problems = "; ".join(f"{e['loc'][0]}: {e['msg']}" for e in exc.errors())
        sys.exit(f"kdmr serve: {problems}")
    except StoreError as exc:
        sys.exit(f"kdmr serve: {exc}")
    # calibrate m_c and load the compiled kernels before the first request pays for them
    app.state.service.warm_up()
    # simulations hold the GIL in short numpy steps; handing it over every 1 ms instead of
    # 5 ms halves /healthz's latency under load at no cost in throughput (bench_load.py)
    sys.setswitchinterval(0.001)
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=args.log_level)


def build_parser() -> argparse.ArgumentParser:
    """Argument parser of ``kdmr``."""
    parser = argparse.ArgumentParser(prog="kdmr", description="KDMR Tuner")
    sub = parser.add_subparsers(dest="command", required=True)
    serve = sub.add_parser("serve", help="start the REST API (and, later, the dashboard)")
    serve.add_argument("--host", default="127.0.0.1", help="interface (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    serve.add_argument("--data-dir", type=Path, default=Path("data"),
                       help="folder of the run store (default ./data)")
    serve.add_argument("--public-url", default=None,
                       help="base URL of share links, e.g. https://kdmr.example.org "
                            "(default $KDMR_PUBLIC_URL, else http://HOST:PORT)")
    serve.add_argument("--cors-origin", action="append", metavar="ORIGIN",
                       help="let pages of ORIGIN (e.g. https://tools.example.org) call the "
                            "API from a browser; repeat for more; default none "
                            "($KDMR_CORS_ORIGINS)")
    serve.add_argument("--max-running", type=int, default=None,
                       help="simulations at once (default one a core, $KDMR_MAX_RUNNING)")
    serve.add_argument("--max-queued", type=int, default=None,
                       help="requests that may wait for a slot before new runs are refused "
                            "with 503 (default 4, $KDMR_MAX_QUEUED)")
    serve.add_argument("--log-level", default="info",
                       choices=["critical", "error", "warning", "info", "debug"])
    serve.set_defaults(func=_serve)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of the ``kdmr`` console script."""
    args = build_parser().parse_args(argv)
    args.func(args)
