"""The ``kdmr`` command line: serve, runs and checks, run listing and export, studies, gains.

Exit statuses: :mod:`server.cli.exits`.
"""

from server.cli.app import build_parser, main
from server.cli.common import numba_cache_dir, settings_from_args
from server.cli.table import metrics_table

__all__ = ["build_parser", "main", "metrics_table", "numba_cache_dir", "settings_from_args"]
