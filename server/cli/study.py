"""``kdmr study SPEC``: a design study on the local store (:mod:`server.studies.cli`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from server.cli.common import settings_from_args, use_numba_cache
from server.cli.exits import UNAVAILABLE, CliError
from server.cli.serve import cluster_options


def add_study(sub: Any) -> None:
    """The ``study`` command."""
    study = sub.add_parser("study", help="run a design study (sweep, robustness, tune) from "
                                         "a YAML or JSON spec; exit 0 feasible, 1 none, "
                                         "2 bad spec")
    study.add_argument("spec", type=Path, help="study.yaml | study.json")
    study.add_argument("-o", "--output", type=Path, default=None,
                       help="write the member table as CSV")
    study.add_argument("--data-dir", type=Path, default=None,
                       help="store to keep the study and its runs in (default "
                            "$KDMR_DATA_DIR, else ./data)")
    study.add_argument("--public-url", default=None, help="base URL of the printed links")
    cluster_options(study)
    study.set_defaults(func=_study)


def _study(args: argparse.Namespace) -> int:
    settings = settings_from_args(args)
    use_numba_cache(settings.data_dir)

    from server.main import study_service
    from server.service import TunerService
    from server.store import FILENAME, RunStore, StoreError
    from server.studies.cli import run_study

    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = RunStore(settings.data_dir / FILENAME)
    except (StoreError, OSError) as exc:
        raise CliError(str(exc), UNAVAILABLE) from exc
    service = TunerService(store, settings.public_url, fallback_url=settings.base_url)
    studies = study_service(store, service, settings)
    where = None if settings.public_url else (
        f"(the links open where this store is served: `kdmr serve --data-dir "
        f"{settings.data_dir}` at {settings.base_url}; --public-url names another address)")
    try:
        return run_study(studies, args.spec, args.output, where)
    finally:
        studies.runner.shutdown()
        studies.runner.cluster.close()
        store.close()
