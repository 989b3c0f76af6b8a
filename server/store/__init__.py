"""The store: one SQLite file under ``--data-dir`` (``runs.sqlite3``) holding every run.

:mod:`~server.store.database` opens, checks and migrates the file, :mod:`~server.store.schema`
holds its tables, :mod:`~server.store.codec` the series encoding and
:mod:`~server.store.runs` the run store (content, metadata, tombstones) and
:mod:`~server.store.listing` its listing's filters and orders.
"""

from server.store.codec import SERIES_CODEC, decode_series, encode_series
from server.store.database import Database
from server.store.errors import RunConflictError, RunGoneError, RunNotFoundError, StoreError
from server.store.listing import SORT_DEFAULT, RunFilter, check_sort, sort_keys
from server.store.runs import KEEP, Keep, RunMeta, RunStore, RunSummary, StoredRun
from server.store.schema import APPLICATION_ID, SCHEMA_VERSION

#: Name of the database file inside the data folder.
FILENAME = "runs.sqlite3"

__all__ = [
    "APPLICATION_ID", "FILENAME", "KEEP", "SCHEMA_VERSION", "SERIES_CODEC", "SORT_DEFAULT",
    "Database", "Keep", "RunConflictError", "RunFilter", "RunGoneError", "RunMeta",
    "RunNotFoundError", "RunStore", "RunSummary", "StoreError", "StoredRun", "check_sort",
    "decode_series", "encode_series", "sort_keys",
]
