"""What every ``kdmr`` command shares: settings from options, the numba cache, progress."""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from server.cli.exits import BAD_INPUT, CliError

#: Options that are :class:`server.config.Settings` fields (same names), when given.
SETTING_OPTIONS = ("host", "port", "data_dir", "public_url", "cors_origins", "max_running",
                   "max_queued", "scheduler", "workers", "forwarded_allow_ips", "root_path",
                   "auth_token", "auth_token_file", "share_keys")


def settings_from_args(args: argparse.Namespace) -> Any:
    """Settings from the options given, the rest from KDMR_* variables and defaults.

    Raises:
        CliError: a setting breaks its rule (named).
    """
    from pydantic import ValidationError

    from server.config import Settings

    given = {n: getattr(args, n) for n in SETTING_OPTIONS if getattr(args, n, None) is not None}
    try:
        return Settings(**given)
    except ValidationError as exc:
        raise CliError("; ".join(f"{e['loc'][0]}: {e['msg']}" for e in exc.errors()),
                       BAD_INPUT) from exc


def numba_cache_dir(data_dir: Path) -> Path | None:
    """Where numba should cache compiled kernels, or None to keep its own choice.

    ``NUMBA_CACHE_DIR`` set by the user wins. Otherwise numba caches next to the sources;
    when that folder is not writable (a read-only install) the cache goes under the data
    folder, which the server must be able to write anyway.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    package = Path(__file__).resolve().parents[2] / "kdmr_core"
    if os.access(package, os.W_OK):
        return None
    return data_dir / "numba-cache"


def use_numba_cache(data_dir: Path) -> None:
    """Point numba at a writable cache if it needs one; before numba is first imported."""
    cache = numba_cache_dir(data_dir)
    if cache is not None:
        os.environ["NUMBA_CACHE_DIR"] = str(cache)


@contextmanager
def progress(label: str, after_s: float = 1.0) -> Iterator[None]:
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


def store_options(parser: argparse.ArgumentParser, what: str = "run store") -> None:
    """``--data-dir`` and ``--public-url`` of a command that uses the local store."""
    parser.add_argument("--data-dir", type=Path, default=None,
                        help=f"{what} folder (default $KDMR_DATA_DIR, else ./data)")
    parser.add_argument("--public-url", default=None,
                        help="where that store is served (e.g. https://kdmr.example.org): "
                             "links are printed only when it is known ($KDMR_PUBLIC_URL)")


def server_options(parser: argparse.ArgumentParser) -> None:
    """``--server`` and ``--token``: work on a running server instead of the local store."""
    parser.add_argument("--server", default=os.environ.get("KDMR_SERVER"), metavar="URL",
                        help="a running KDMR Tuner server to use instead of the local store, "
                             "e.g. http://10.0.0.5:8000 ($KDMR_SERVER)")
    parser.add_argument("--token", default=None,
                        help="its access token (default $KDMR_TOKEN)")
