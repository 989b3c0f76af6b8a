"""The run store: every run a client was told about, in the store's SQLite file.

A run is written once under its content-addressed id and never changed (saving the same id
again returns the stored run); its series are compressed by :mod:`server.store.codec`. The
file itself, its schema and its failure modes are :mod:`server.store.database`'s.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from kdmr_core.arrays import frozen
from server.store.codec import SERIES_CODEC, decode_series, dumps, encode_series
from server.store.database import Database, cursor_seq, transaction
from server.store.errors import RunConflictError, RunNotFoundError, StoreError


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
    """

    id: str
    model_version: str
    created_at: datetime
    scenario: dict[str, Any]
    designs: dict[str, Any]
    metrics: dict[str, Any]
    series: Mapping[str, np.ndarray]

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
        with self.database.errors(writing="the run"):
            db = self.database.connection()
            with transaction(db):
                inserted = db.execute(
                    "INSERT OR IGNORE INTO runs (id, created_at, model_version, preset, "
                    "scenario_json, designs_json, metrics_json, series_names, series_lengths, "
                    "series_codec, series_blob) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    row).rowcount == 1
        if inserted:
            return StoredRun(run_id, model_version, created_at, json.loads(row[4]),
                             json.loads(row[5]), json.loads(row[6]),
                             _read_only_copies(series)), True
        stored = self.get(run_id)
        assert stored is not None, "runs are never deleted"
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
                "series_names, series_lengths, series_codec, series_blob FROM runs WHERE id = ?",
                (run_id,)).fetchone()
        if row is None:
            return None
        try:
            series = decode_series(*row[5:9])
        except (ValueError, zlib.error) as exc:
            raise StoreError(self.path, f"run {run_id!r} has unreadable series: {exc}") from exc
        return StoredRun(run_id, row[0], datetime.fromisoformat(row[1]), json.loads(row[2]),
                         json.loads(row[3]), json.loads(row[4]), series)

    def recent(self, limit: int, before: str | None = None) -> list[RunSummary]:
        """Up to ``limit`` runs, newest first, stored before run ``before`` (if given).

        Raises:
            RunNotFoundError: ``before`` is not a stored run (field ``before``).
            StoreError: the database failed.
        """
        with self.database.errors():
            db = self.database.connection()
            seq = cursor_seq(db, "runs", before)
            if seq is None:
                raise RunNotFoundError(str(before), field="before")
            rows = db.execute(
                "SELECT id, model_version, created_at, preset, metrics_json FROM runs "
                "WHERE seq < ? ORDER BY seq DESC LIMIT ?", (seq, limit)).fetchall()
        return [RunSummary(r[0], r[1], datetime.fromisoformat(r[2]), r[3], json.loads(r[4]))
                for r in rows]




def _read_only_copies(series: Mapping[str, np.ndarray]) -> Mapping[str, np.ndarray]:
    """The series as stored (float64, read-only), without decoding the blob just written."""
    return MappingProxyType({name: frozen(values) for name, values in series.items()})


def _physics(scenario: dict[str, Any]) -> dict[str, Any]:
    """A scenario without its preset label (the id ignores the label too)."""
    return {k: v for k, v in scenario.items() if k != "preset"}
