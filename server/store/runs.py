"""The run store: every run a client was told about, in the store's SQLite file.

A run's content is written once under its content-addressed id and never changed (saving the
same id again returns the stored run); its series are compressed by
:mod:`server.store.codec`. What a team edits is its metadata (:class:`RunMeta`: name, notes,
tags), kept beside the content; a deleted run leaves a tombstone, so its id answers
"deleted at ..." (:class:`RunGoneError`), until the same run is stored again. The listing's
filters and orders are :mod:`server.store.listing`'s; the file itself, its schema and its
failure modes are :mod:`server.store.database`'s.
"""

from __future__ import annotations

import enum
import sqlite3
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from kdmr_core.arrays import frozen
from server.store.codec import SERIES_CODEC, decode_series, dumps, encode_series, loads
from server.store.database import Database, transaction
from server.store.errors import RunConflictError, RunGoneError, RunNotFoundError, StoreError
from server.store.listing import COLUMNS, RunFilter, page_query, position_query


class Keep(enum.Enum):
    """The marker "leave this field as it is" of :meth:`RunStore.update_meta` (None clears)."""

    KEEP = "keep"


#: Leave a metadata field unchanged.
KEEP = Keep.KEEP


@dataclass(frozen=True)
class RunMeta:
    """What a team edits of a run; its content (and so its id) never changes.

    Attributes:
        name: a short name, or None.
        notes: free notes, or None.
        tags: tags in the order given, no duplicates.
        updated_at: when the metadata last changed (UTC); None: never.
    """

    name: str | None = None
    notes: str | None = None
    tags: tuple[str, ...] = ()
    updated_at: datetime | None = None

    @classmethod
    def from_row(cls, name: str | None, notes: str | None, tags_json: str,
                 updated_at: str | None) -> RunMeta:
        """The metadata from its columns (``name, notes, tags_json, updated_at``)."""
        return cls(name, notes, tuple(loads(tags_json)),
                   None if updated_at is None else datetime.fromisoformat(updated_at))


@dataclass(frozen=True)
class StoredRun:
    """A run as stored: JSON parts as decoded dicts, series as read-only float64 arrays.

    Attributes:
        id: content-addressed run id.
        model_version: model version that produced it.
        created_at: when it was first stored (UTC).
        scenario: the full scenario (JSON object).
        designs: controller designs by kind, e.g. ``{"lqr": {...}}`` (JSON object).
        metrics: metrics by group, e.g. ``{"pitch": {...}, "roll": {...}}`` (JSON object).
        series: name -> read-only 1-D float64 array, in stored order.
        meta: its name, notes and tags (none for a run not stored).
    """

    id: str
    model_version: str
    created_at: datetime
    scenario: dict[str, Any]
    designs: dict[str, Any]
    metrics: dict[str, Any]
    series: Mapping[str, np.ndarray]
    meta: RunMeta = field(default_factory=RunMeta)

    @property
    def preset(self) -> str | None:
        """The scenario's preset label, if any."""
        preset = self.scenario.get("preset")
        return preset if isinstance(preset, str) else None


@dataclass(frozen=True)
class RunSummary:
    """What a listing shows of a run (no series)."""

    id: str
    model_version: str
    created_at: datetime
    preset: str | None
    metrics: dict[str, Any]
    meta: RunMeta = field(default_factory=RunMeta)

    @classmethod
    def from_row(cls, row: Sequence[Any]) -> RunSummary:
        """The summary from a row of :data:`server.store.listing.COLUMNS`."""
        return cls(row[0], row[1], datetime.fromisoformat(row[2]), row[3], loads(row[4]),
                   RunMeta.from_row(*row[5:9]))


class RunStore:
    """Runs in one SQLite file; safe to share between threads and processes.

    Args:
        path: the database file; created if missing or empty.
        busy_timeout_s: how long a writer waits for another writer's lock [s].

    Raises:
        StoreError: the file is unusable (see :class:`~server.store.database.Database`).
    """

    def __init__(self, path: Path, busy_timeout_s: float = 30.0) -> None:
        self.database = Database(path, busy_timeout_s)
        self.path = self.database.path

    @property
    def read_only(self) -> bool:
        """True when the data folder or the file cannot be written: reads only."""
        return self.database.read_only

    def close(self) -> None:
        """Close every connection (call when no other thread uses the store any more)."""
        self.database.close()

    def check_writable(self) -> None:
        """Raise at once if saves cannot work (a read-only store), before a run is computed.

        Raises:
            StoreError: the store was opened read-only.
        """
        self.database.check_writable()

    def save(self, run_id: str, model_version: str, scenario: dict[str, Any],
             designs: dict[str, Any], metrics: dict[str, Any],
             series: Mapping[str, np.ndarray]) -> StoredRun:
        """Store a run once; saving an id again returns the stored run (:meth:`insert`)."""
        return self.insert(run_id, model_version, scenario, designs, metrics, series)[0]

    def insert(self, run_id: str, model_version: str, scenario: dict[str, Any],
               designs: dict[str, Any], metrics: dict[str, Any],
               series: Mapping[str, np.ndarray]) -> tuple[StoredRun, bool]:
        """Store a run once; the stored run, and True if this call stored it.

        The commit is durable (on disk) when this returns.

        Returns:
            The stored run: the new one, or the one already stored under ``run_id``.

        Raises:
            RunConflictError: ``run_id`` is stored with another model version or scenario.
            StoreError: the database failed (e.g. disk full, lock wait timed out) or the
                store is read-only.
        """
        created_at = datetime.now(UTC)
        names, lengths, blob = encode_series(series)
        row = (run_id, created_at.isoformat(), model_version, scenario.get("preset"),
               dumps(scenario), dumps(designs), dumps(metrics), names, lengths,
               SERIES_CODEC, blob)
        self.database.check_writable()
        while True:
            with self.database.errors(writing="the run"):
                db = self.database.connection()
                with transaction(db):
                    inserted = db.execute(
                        "INSERT OR IGNORE INTO runs (id, created_at, model_version, preset, "
                        "scenario_json, designs_json, metrics_json, series_names, "
                        "series_lengths, series_codec, series_blob) "
                        "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", row).rowcount == 1
                    if inserted:  # stored again after a deletion: no longer gone
                        db.execute("DELETE FROM deleted_runs WHERE id = ?", (run_id,))
            if inserted:
                return StoredRun(run_id, model_version, created_at, loads(row[4]),
                                 loads(row[5]), loads(row[6]),
                                 _read_only_copies(series)), True
            stored = self.get(run_id)
            if stored is not None:
                break  # else deleted since the INSERT found it: store it again
        if stored.model_version != model_version or _physics(stored.scenario) != _physics(
                scenario):
            raise RunConflictError(f"run {run_id!r} is stored with another model version or "
                                   "scenario; keeping the stored one")
        return stored, False

    def exists(self, run_id: str) -> bool:
        """Whether a run is stored under ``run_id`` (without reading it).

        Raises:
            StoreError: the database failed.
        """
        with self.database.errors():
            return self.database.connection().execute(
                "SELECT 1 FROM runs WHERE id = ?", (run_id,)).fetchone() is not None

    def get(self, run_id: str) -> StoredRun | None:
        """The run stored under ``run_id``, or None.

        Raises:
            StoreError: the database failed, or the stored series cannot be decoded.
        """
        with self.database.errors():
            row = self.database.connection().execute(
                "SELECT model_version, created_at, scenario_json, designs_json, metrics_json, "
                "series_names, series_lengths, series_codec, series_blob, name, notes, "
                "tags_json, updated_at FROM runs WHERE id = ?", (run_id,)).fetchone()
        if row is None:
            return None
        try:
            series = decode_series(*row[5:9])
        except (ValueError, zlib.error) as exc:
            raise StoreError(self.path, f"run {run_id!r} has unreadable series: {exc}") from exc
        return StoredRun(run_id, row[0], datetime.fromisoformat(row[1]), loads(row[2]),
                         loads(row[3]), loads(row[4]), series,
                         RunMeta.from_row(*row[9:13]))

    def recent(self, limit: int, before: str | None = None,
               listing: RunFilter | None = None) -> list[RunSummary]:
        """Up to ``limit`` runs of ``listing`` (default: all, newest first) after run ``before``.

        Raises:
            RunNotFoundError: ``before`` is not in this listing (field ``before``).
            StoreError: the database failed.
        """
        listing = listing or RunFilter()
        with self.database.errors():
            db = self.database.connection()
            rows = db.execute(*page_query(listing, before, limit)).fetchall()
            if not rows and before is not None and db.execute(
                    *position_query(listing, before)).fetchone() is None:
                raise RunNotFoundError(before, field="before", message=(
                    f"no run with id {before!r} in this listing (not stored, deleted, or "
                    "left out by its filters); pass the next_before of a page of the same "
                    "listing"))
        return [RunSummary.from_row(r) for r in rows]

    def summary(self, run_id: str) -> RunSummary:
        """What a listing shows of run ``run_id``.

        Raises:
            RunNotFoundError: no run has this id.
            RunGoneError: it was deleted.
            StoreError: the database failed.
        """
        return RunSummary.from_row(self._row(", ".join(COLUMNS), run_id))

    def meta(self, run_id: str) -> RunMeta:
        """The metadata of run ``run_id`` (without reading its content); raises as summary."""
        return RunMeta.from_row(*self._row("name, notes, tags_json, updated_at", run_id))

    def _row(self, columns: str, run_id: str) -> tuple[Any, ...]:
        """``columns`` of run ``run_id``'s row; not found or gone if it has none."""
        with self.database.errors():
            db = self.database.connection()
            row = db.execute(f"SELECT {columns} FROM runs WHERE id = ?", (run_id,)).fetchone()
            if row is None:
                raise _missing(db, run_id)
        return tuple(row)

    def missing(self, run_id: str) -> RunNotFoundError | RunGoneError:
        """The error for an id with no stored run: gone if it was deleted, else not found.

        Raises:
            StoreError: the database failed.
        """
        with self.database.errors():
            return _missing(self.database.connection(), run_id)

    def update_meta(self, run_id: str, *, name: str | None | Keep = KEEP,
                    notes: str | None | Keep = KEEP,
                    tags: Sequence[str] | Keep = KEEP) -> RunSummary:
        """Change the metadata of run ``run_id``: only the fields given; None (or "") clears.

        ``updated_at`` moves only when a value changes. The content is never touched. The
        commit is durable when this returns. The values' rules (lengths, tag pattern) are the
        request model's (:class:`server.schemas.RunPatch`).

        Returns:
            The run's summary, with its metadata as stored now.

        Raises:
            RunNotFoundError: no run has this id.
            RunGoneError: it was deleted.
            StoreError: the store is read-only or the database failed (nothing changed).
        """
        self.database.check_writable(refused="their names, notes and tags cannot be changed")
        with self.database.writing("the run's name, notes and tags") as db:
            row = db.execute("SELECT name, notes, tags_json FROM runs WHERE id = ?",
                             (run_id,)).fetchone()
            if row is None:
                raise _missing(db, run_id)
            old = (row[0], row[1], tuple(loads(row[2])))
            new = (old[0] if isinstance(name, Keep) else name or None,  # "" clears too
                   old[1] if isinstance(notes, Keep) else notes or None,
                   old[2] if isinstance(tags, Keep) else tuple(dict.fromkeys(tags)))
            if new != old:
                db.execute("UPDATE runs SET name = ?, notes = ?, tags_json = ?, updated_at = ? "
                           "WHERE id = ?", (new[0], new[1], dumps(list(new[2])),
                                            datetime.now(UTC).isoformat(), run_id))
        return self.summary(run_id)

    def delete(self, run_id: str) -> datetime:
        """Delete run ``run_id`` and keep its tombstone, in one durable transaction.

        Returns:
            When it was deleted (UTC).

        Raises:
            RunNotFoundError: no run has this id (and none was deleted).
            RunGoneError: it was deleted already.
            StoreError: the store is read-only or the database failed (nothing changed).
        """
        self.database.check_writable(refused="not deleted")
        deleted_at = datetime.now(UTC)
        with self.database.writing("the deletion") as db:
            if db.execute("DELETE FROM runs WHERE id = ?", (run_id,)).rowcount == 0:
                raise _missing(db, run_id)
            db.execute("INSERT OR REPLACE INTO deleted_runs (id, deleted_at) VALUES (?, ?)",
                       (run_id, deleted_at.isoformat()))
        return deleted_at


def _missing(db: sqlite3.Connection, run_id: str) -> RunNotFoundError | RunGoneError:
    """Gone (with its deletion time) if ``run_id`` has a tombstone, else not found."""
    found = db.execute("SELECT deleted_at FROM deleted_runs WHERE id = ?",
                       (run_id,)).fetchone()
    if found is None:
        return RunNotFoundError(run_id)
    return RunGoneError(run_id, datetime.fromisoformat(found[0]))


def _read_only_copies(series: Mapping[str, np.ndarray]) -> Mapping[str, np.ndarray]:
    """The series as stored (float64, read-only), without decoding the blob just written."""
    return MappingProxyType({name: frozen(values) for name, values in series.items()})


def _physics(scenario: dict[str, Any]) -> dict[str, Any]:
    """A scenario without its preset label (the id ignores the label too)."""
    return {k: v for k, v in scenario.items() if k != "preset"}
