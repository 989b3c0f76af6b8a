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

Tables ``studies`` and ``study_members`` (version 2, :mod:`server.store.studies`): a study's
spec, status, progress (members ``total``, ``done``, ``failed``), time spent running, and its
result (best / Pareto members, summary) as JSON; one row per finished member with its
parameter values (in the spec's path order), status, reason and scalar metrics by dotted
name. A tune's optimizer is rebuilt on resume from its stored members (the spec and seed
are in ``spec_json``), so nothing else needs keeping.

Version 3 (runs as team records, :mod:`server.store.runs`): ``runs`` gains the metadata a team
edits while the content stays as stored (the id still names the content):

============== ======= ===============================================================
name           TEXT    a short name, or NULL
notes          TEXT    free notes, or NULL
tags_json      TEXT    JSON list of tags, in the order given (``[]`` when none)
updated_at     TEXT    when the metadata last changed, ISO 8601 UTC; NULL: never
============== ======= ===============================================================

and table ``deleted_runs`` (``id``, ``deleted_at``) keeps a tombstone of every deleted run, so
its id answers "gone since ..." rather than "unknown"; storing the same run again removes it.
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


def _studies_v2(db: sqlite3.Connection) -> None:
    """Design studies (issue 12): one row a study, one row a member."""
    db.execute("""
        CREATE TABLE studies (
            seq          INTEGER PRIMARY KEY AUTOINCREMENT,
            id           TEXT    NOT NULL UNIQUE,
            created_at   TEXT    NOT NULL,
            updated_at   TEXT    NOT NULL,
            kind         TEXT    NOT NULL,
            spec_json    TEXT    NOT NULL,
            status       TEXT    NOT NULL,
            total        INTEGER NOT NULL,
            done         INTEGER NOT NULL,
            failed       INTEGER NOT NULL,
            elapsed_s    REAL    NOT NULL,
            result_json  TEXT    NOT NULL,
            error        TEXT
        )""")
    db.execute("""
        CREATE TABLE study_members (
            study_id     TEXT    NOT NULL,
            idx          INTEGER NOT NULL,
            trial        INTEGER,
            status       TEXT    NOT NULL,
            reason       TEXT,
            values_json  TEXT    NOT NULL,
            metrics_json TEXT    NOT NULL,
            PRIMARY KEY (study_id, idx)
        ) WITHOUT ROWID""")


def _run_records_v3(db: sqlite3.Connection) -> None:
    """Runs as team records (issue 15): name, notes, tags, their change time; tombstones."""
    db.execute("ALTER TABLE runs ADD COLUMN name TEXT")
    db.execute("ALTER TABLE runs ADD COLUMN notes TEXT")
    db.execute("ALTER TABLE runs ADD COLUMN tags_json TEXT NOT NULL DEFAULT '[]'")
    db.execute("ALTER TABLE runs ADD COLUMN updated_at TEXT")
    db.execute("""
        CREATE TABLE deleted_runs (
            id         TEXT PRIMARY KEY,
            deleted_at TEXT NOT NULL
        ) WITHOUT ROWID""")


#: ``MIGRATIONS[v]`` takes the schema from version v to v + 1.
MIGRATIONS: tuple[Callable[[sqlite3.Connection], None], ...] = (_create_v1, _studies_v2,
                                                                 _run_records_v3)
#: The current ``PRAGMA user_version``.
SCHEMA_VERSION = len(MIGRATIONS)

#: Every table of the current schema and its columns, in order (checked when a file opens).
TABLES: dict[str, tuple[str, ...]] = {
    "runs": ("seq", "id", "created_at", "model_version", "preset", "scenario_json",
             "designs_json", "metrics_json", "series_names", "series_lengths", "series_codec",
             "series_blob", "name", "notes", "tags_json", "updated_at"),
    "deleted_runs": ("id", "deleted_at"),
    "studies": ("seq", "id", "created_at", "updated_at", "kind", "spec_json", "status",
                "total", "done", "failed", "elapsed_s", "result_json", "error"),
    "study_members": ("study_id", "idx", "trial", "status", "reason", "values_json",
                      "metrics_json"),
}
