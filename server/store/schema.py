"""The store's schema: its tables, and the migrations that lead an older file up to them.

``PRAGMA user_version`` holds the schema version; ``PRAGMA application_id`` marks the file as
ours ("KDMR" in ASCII). ``MIGRATIONS[v]`` takes the schema from version v to v + 1 inside one
transaction; a new schema appends a step (CREATE / ALTER TABLE / copy) and its table's
columns below.

Table ``runs`` (version 1):

============== ======= ===============================================================
column         type    content
============== ======= ===============================================================
seq            INTEGER insertion order (newest = largest); the pagination order
id             TEXT    content-addressed run id (:func:`kdmr_core.scenario.run_id`)
created_at     TEXT    when it was first stored, ISO 8601 UTC
model_version  TEXT    :data:`kdmr_core.run.MODEL_VERSION` that produced it
preset         TEXT    the scenario's preset label (or NULL), for listings
scenario_json  TEXT    the full scenario
designs_json   TEXT    controller designs by kind, e.g. ``{"lqr": {"pitch": ..., ...}}``
metrics_json   TEXT    metrics by group (``pitch``, ``roll``, ...), any JSON object
series_names   TEXT    JSON list of the series names, in order
series_lengths TEXT    JSON list of their lengths [samples]
series_codec   TEXT    how ``series_blob`` is encoded (:mod:`server.store.codec`)
series_blob    BLOB    the series, compressed
============== ======= ===============================================================
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable

#: ``PRAGMA application_id`` of a KDMR Tuner store: "KDMR" in ASCII.
APPLICATION_ID = 0x4B444D52


def _create_v1(db: sqlite3.Connection) -> None:
    db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
    db.execute("""
        CREATE TABLE runs (
            seq            INTEGER PRIMARY KEY AUTOINCREMENT,
            id             TEXT    NOT NULL UNIQUE,
            created_at     TEXT    NOT NULL,
            model_version  TEXT    NOT NULL,
            preset         TEXT,
            scenario_json  TEXT    NOT NULL,
            designs_json   TEXT    NOT NULL,
            metrics_json   TEXT    NOT NULL,
            series_names   TEXT    NOT NULL,
            series_lengths TEXT    NOT NULL,
            series_codec   TEXT    NOT NULL,
            series_blob    BLOB    NOT NULL
        )""")


#: ``MIGRATIONS[v]`` takes the schema from version v to v + 1.
MIGRATIONS: tuple[Callable[[sqlite3.Connection], None], ...] = (_create_v1,)
#: The current ``PRAGMA user_version``.
SCHEMA_VERSION = len(MIGRATIONS)

#: Every table of the current schema and its columns, in order (checked when a file opens).
TABLES: dict[str, tuple[str, ...]] = {
    "runs": ("seq", "id", "created_at", "model_version", "preset", "scenario_json",
             "designs_json", "metrics_json", "series_names", "series_lengths", "series_codec",
             "series_blob"),
}
