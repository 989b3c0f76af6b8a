"""The store: one SQLite file under ``--data-dir`` (``runs.sqlite3``) holding every run.

:mod:`~server.store.database` opens, checks and migrates the file, :mod:`~server.store.schema`
holds its tables, :mod:`~server.store.codec` the series encoding and
:mod:`~server.store.runs` the run store.
"""

from server.store.codec import SERIES_CODEC, decode_series, encode_series
from server.store.database import Database
from server.store.errors import RunConflictError, RunNotFoundError, StoreError
from server.store.runs import RunStore, RunSummary, StoredRun
from server.store.schema import APPLICATION_ID, SCHEMA_VERSION

#: Name of the database file inside the data folder.
FILENAME = "runs.sqlite3"

__all__ = [
    "APPLICATION_ID", "FILENAME", "SCHEMA_VERSION", "SERIES_CODEC", "Database",
    "RunConflictError", "RunNotFoundError", "RunStore", "RunSummary", "StoreError",
    "StoredRun", "decode_series", "encode_series",
]
