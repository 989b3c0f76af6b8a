"""``kdmr serve`` (the API and the dashboard), ``kdmr warm-up`` and ``kdmr urdf``."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from server.cli.common import settings_from_args, use_numba_cache
from server.cli.exits import OK, UNAVAILABLE, CliError


def add_serve(sub: Any) -> None:
    """The ``serve``, ``warm-up`` and ``urdf`` commands."""
    serve = sub.add_parser("serve", help="start the REST API and the dashboard")
    serve.add_argument("--host", default=None,
                       help="interface (default $KDMR_HOST, else 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None,
                       help="port (default $KDMR_PORT, else 8000)")
    serve.add_argument("--data-dir", type=Path, default=None,
                       help="folder of the run store (default $KDMR_DATA_DIR, else ./data)")
    serve.add_argument("--public-url", default=None,
                       help="base URL of share links, e.g. https://kdmr.example.org "
                            "(default $KDMR_PUBLIC_URL, else the address each reader used)")
    serve.add_argument("--cors-origin", action="append", metavar="ORIGIN", dest="cors_origins",
                       help="let pages of ORIGIN (e.g. https://tools.example.org) call the "
                            "API from a browser; repeat for more; default none "
                            "($KDMR_CORS_ORIGINS)")
    serve.add_argument("--max-running", type=int, default=None,
                       help="simulations at once (default one a core, $KDMR_MAX_RUNNING)")
    serve.add_argument("--max-queued", type=int, default=None,
                       help="requests that may wait for a slot before new runs are refused "
                            "with 503 (default 16, $KDMR_MAX_QUEUED)")
    cluster_options(serve)
    _access_options(serve)
    serve.add_argument("--log-level", default="info",
                       choices=["critical", "error", "warning", "info", "debug"])
    serve.set_defaults(func=_serve)

    urdf = sub.add_parser("urdf", help="print the URDF of KDMR-1 (kdmr urdf > kdmr1.urdf)")
    urdf.set_defaults(func=_urdf)

    warm = sub.add_parser("warm-up", help="compile (or load) the numba kernels and calibrate, "
                                          "e.g. while building an image")
    warm.add_argument("--data-dir", type=Path, default=None,
                      help="fallback numba cache under DATA_DIR when the install is read-only")
    warm.set_defaults(func=_warm_up)


def cluster_options(parser: argparse.ArgumentParser) -> None:
    """``--scheduler`` and ``--workers``: where studies run."""
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="run studies on this Dask scheduler, e.g. tcp://host:8786 "
                             "(default $KDMR_SCHEDULER, else an embedded LocalCluster)")
    parser.add_argument("--workers", type=int, default=None,
                        help="LocalCluster worker processes (default $KDMR_WORKERS, else one "
                             "a core)")


def _access_options(serve: argparse.ArgumentParser) -> None:
    serve.add_argument("--forwarded-allow-ips", action="append", default=None,
                       metavar="ADDR", help="a proxy (address, CIDR network or *) whose "
                                            "X-Forwarded-* headers count; repeat for more "
                                            "(default 127.0.0.1, $KDMR_FORWARDED_ALLOW_IPS)")
    serve.add_argument("--root-path", default=None, metavar="PATH",
                       help="serve under this path behind a proxy, e.g. /kdmr "
                            "($KDMR_ROOT_PATH)")
    serve.add_argument("--auth-token", action="append", default=None, metavar="TOKEN",
                       help="want this access token (16+ characters) on every route and the "
                            "dashboard; repeat for more ($KDMR_AUTH_TOKEN)")
    serve.add_argument("--auth-token-file", type=Path, default=None, metavar="FILE",
                       help="a file of access tokens, one a line ($KDMR_AUTH_TOKEN_FILE)")
    serve.add_argument("--share-keys", action="store_true", default=None,
                       help="read-only share links that open one run without a token "
                            "($KDMR_SHARE_KEYS)")


def _serve(args: argparse.Namespace) -> int:
    settings = settings_from_args(args)
    use_numba_cache(settings.data_dir)

    import uvicorn

    from server.heap import freeze_heap
    from server.main import create_app
    from server.malloc import keep_freed_memory
    from server.store import StoreError

    try:
        app = create_app(settings)
    except (StoreError, ValueError) as exc:
        raise CliError(str(exc), UNAVAILABLE) from exc
    if not settings.loopback and not app.state.auth.on:
        print(f"kdmr serve: WARNING: {settings.host} is reachable from other machines and no "
              "access token is set: anyone who reaches the port can run, read and store runs "
              "(set --auth-token or KDMR_AUTH_TOKEN)", file=sys.stderr)
    keep_freed_memory()  # a run's arrays reused, not fresh pages (server/malloc.py)
    # calibrate m_c and load the compiled kernels before the first request pays for them
    app.state.service.warm_up()
    # what start-up made lives as long as the server: out of the full collections' way
    # (server/heap.py); its garbage is ~20 objects, not worth a 0.14 s collection first
    freeze_heap(collect=False)
    # simulations hold the GIL in short numpy steps; handing it over more often keeps
    # /healthz answering under load at no cost in throughput (README, "Load")
    sys.setswitchinterval(0.001)
    # the only websocket is the dashboard's relay, whose frames viser already compressed
    # (zstd) or that are raw float buffers: deflating them again costs the GIL for nothing.
    # Forwarded headers are applied by the app itself, from trusted proxies only
    # (server/forwarded.py), so uvicorn's own handling is off.
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=args.log_level,
                ws_per_message_deflate=False, proxy_headers=False)
    return OK


def _urdf(_: argparse.Namespace) -> int:
    from server.service import TunerService

    sys.stdout.write(TunerService.robot_urdf())  # the same text GET /api/v1/robot.urdf serves
    return OK


def _warm_up(args: argparse.Namespace) -> int:
    settings = settings_from_args(args)
    use_numba_cache(settings.data_dir)
    from server.service import TunerService

    start = time.monotonic()
    TunerService(None, None).warm_up()
    print(f"kernels ready in {time.monotonic() - start:.1f} s "
          f"(numba cache: {os.environ.get('NUMBA_CACHE_DIR') or 'beside the sources'})")
    return OK
