"""The run store: every run a client was told about, in one SQLite file under ``--data-dir``.

One table, ``runs`` (schema version 1 in ``PRAGMA user_version``; ``PRAGMA application_id``
marks the file as ours):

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
series_codec   TEXT    how ``series_blob`` is encoded (:data:`SERIES_CODEC`)
series_blob    BLOB    the series, compressed
============== ======= ===============================================================

Series codec ``f8le-shuffle-zlib``: every array as little-endian float64, concatenated in name
order, byte-shuffled (all first bytes, then all second bytes, ...) and zlib-compressed. The
shuffle groups the slowly varying sign and exponent bytes, which makes smooth series about 30 %
smaller than zlib alone; decoding gives the stored floats back bit for bit.

Durability and concurrency: WAL journal with ``synchronous=FULL``, so a commit is on disk
before :meth:`RunStore.save` returns; a process killed at any instant leaves every committed
run intact. Each thread uses its own connection; writes run in ``BEGIN IMMEDIATE``
transactions and wait up to a busy timeout for other writers (threads or processes).

A file that is not ours (another program's SQLite database, a corrupt file, a newer schema) is
refused at start-up with :class:`StoreError` and never written to.

A data folder that cannot be written (a read-only mount, a backup copy) opens the store read
only: every read works, every save raises :class:`StoreError` saying so. A save that fails
for lack of space (disk full) raises :class:`StoreError` too and leaves the stored runs as
they were; reads go on working.
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
import zlib
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType
from typing import Any
from urllib.parse import quote

import numpy as np

#: ``PRAGMA application_id`` of a KDMR Tuner store: "KDMR" in ASCII.
APPLICATION_ID = 0x4B444D52
#: Current ``PRAGMA user_version``; :data:`_MIGRATIONS` leads from 0 (empty file) up to it.
SCHEMA_VERSION = 1
#: Name of the database file inside the data folder.
FILENAME = "runs.sqlite3"
#: Encoding of ``series_blob`` (see the module docstring).
SERIES_CODEC = "f8le-shuffle-zlib"

_SQLITE_MAGIC = b"SQLite format 3\x00"
_RUN_COLUMNS = ("seq", "id", "created_at", "model_version", "preset", "scenario_json",
                "designs_json", "metrics_json", "series_names", "series_lengths",
                "series_codec", "series_blob")


class StoreError(RuntimeError):
    """The run store cannot be used: corrupt, foreign, newer or unreachable database file.

    Attributes:
        path: the database file.
        problem: what is wrong with it, in words.
    """

    def __init__(self, path: Path, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"run store {path}: {problem}")


class RunNotFoundError(LookupError):
    """No run with this id is stored.

    Attributes:
        run_id: the id asked for.
        field: the request field that carried it (``run_id`` or ``before``).
    """

    def __init__(self, run_id: str, field: str = "run_id") -> None:
        self.run_id = run_id
        self.field = field
        super().__init__(f"no run with id {run_id!r}")


class RunConflictError(RuntimeError):
    """A run with this id is stored with a different model version or scenario.

    Ids are content-addressed, so this means a hash collision or a model change that did not
    bump ``MODEL_VERSION``; the stored run is kept as it is.
    """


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


def _dumps(value: object) -> str:
    return json.dumps(value, allow_nan=False, separators=(",", ":"))


def encode_series(series: Mapping[str, np.ndarray]) -> tuple[str, str, bytes]:
    """Names (JSON), lengths (JSON) and the compressed blob of ``series``.

    Raises:
        ValueError: a series is not one-dimensional.
    """
    arrays = []
    for name, values in series.items():
        array = np.asarray(values, dtype="<f8")
        if array.ndim != 1:
            raise ValueError(f"series {name!r}: must be one-dimensional, got shape "
                             f"{array.shape}")
        arrays.append(array)
    flat = np.concatenate(arrays) if arrays else np.empty(0, dtype="<f8")
    shuffled = flat.view(np.uint8).reshape(-1, 8).T.tobytes()
    return (_dumps(list(series)), _dumps([int(a.size) for a in arrays]),
            zlib.compress(shuffled, 6))


def decode_series(names_json: str, lengths_json: str, codec: str,
                  blob: bytes) -> Mapping[str, np.ndarray]:
    """Inverse of :func:`encode_series`: name -> read-only float64 array.

    Raises:
        ValueError: unknown codec, or a blob that does not match its names and lengths.
    """
    if codec != SERIES_CODEC:
        raise ValueError(f"unknown series codec {codec!r}")
    names, lengths = json.loads(names_json), json.loads(lengths_json)
    total = sum(lengths)
    data = zlib.decompress(blob)
    if len(names) != len(lengths) or len(data) != 8 * total:
        raise ValueError(f"series blob of {len(data)} bytes does not hold {total} floats")
    shuffled = np.frombuffer(data, dtype=np.uint8).reshape(8, total)
    flat = shuffled.T.copy().view("<f8").reshape(total).astype(np.float64, copy=False)
    flat.setflags(write=False)
    arrays = np.split(flat, np.cumsum(lengths)[:-1]) if names else []
    return MappingProxyType(dict(zip(names, arrays, strict=True)))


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


#: ``_MIGRATIONS[v]`` takes the schema from version v to v + 1 inside one transaction. A new
#: schema appends a step here (ALTER TABLE / copy) and bumps :data:`SCHEMA_VERSION`.
_MIGRATIONS: tuple[Callable[[sqlite3.Connection], None], ...] = (_create_v1,)
assert len(_MIGRATIONS) == SCHEMA_VERSION


@contextmanager
def _transaction(db: sqlite3.Connection) -> Iterator[None]:
    """A write transaction that takes the write lock up front (waits the busy timeout)."""
    db.execute("BEGIN IMMEDIATE")
    try:
        yield
        db.execute("COMMIT")
    except BaseException:
        if db.in_transaction:
            db.execute("ROLLBACK")
        raise


class RunStore:
    """Runs in one SQLite file; safe to share between threads and processes.

    Opening checks the file and migrates its schema; see the module docstring.

    Args:
        path: the database file; created if missing or empty.
        busy_timeout_s: how long a writer waits for another writer's lock [s].

    Raises:
        StoreError: the file is corrupt, belongs to another program, has a newer schema, or
            cannot be opened. The file is left as it was.
    """

    def __init__(self, path: Path, busy_timeout_s: float = 30.0) -> None:
        self.path = Path(path)
        self._busy_timeout_s = busy_timeout_s
        self._local = threading.local()
        self._lock = threading.Lock()
        self._connections: list[sqlite3.Connection] = []
        #: True when the data folder or the file cannot be written: reads only.
        self.read_only = not _writable(self.path)
        _check_header(self.path)
        if self.read_only and not _nonempty(self.path):
            raise StoreError(self.path, "does not exist and its folder cannot be written "
                                        "(read-only); choose a writable --data-dir")
        try:
            self._open()
        except sqlite3.Error as exc:
            self.close()
            raise StoreError(self.path, f"is corrupt or cannot be opened ({exc}); refusing to "
                                        "touch it") from exc
        except StoreError:
            self.close()
            raise

    def _open(self) -> None:
        db = self._connection()
        app_id = db.execute("PRAGMA application_id").fetchone()[0]
        version = db.execute("PRAGMA user_version").fetchone()[0]
        tables = [r[0] for r in db.execute("SELECT name FROM sqlite_master")]
        if app_id != APPLICATION_ID and (app_id != 0 or tables or version != 0):
            raise StoreError(self.path, f"is a SQLite database of another program "
                                        f"(application_id {app_id:#x}, tables {tables}); "
                                        "refusing to touch it")
        if version > SCHEMA_VERSION:
            raise StoreError(self.path, f"has schema version {version}, newer than this "
                                        f"KDMR Tuner's {SCHEMA_VERSION}; upgrade KDMR Tuner")
        check = [r[0] for r in db.execute("PRAGMA quick_check")]
        if check != ["ok"]:
            raise StoreError(self.path, f"is corrupt (quick_check: {'; '.join(check[:5])})")
        if version < SCHEMA_VERSION:
            if self.read_only:
                raise StoreError(self.path, f"has schema version {version} and must be "
                                            "migrated, but its folder is read-only")
            self._migrate(db)
        columns = tuple(r[1] for r in db.execute("PRAGMA table_info(runs)"))
        if columns != _RUN_COLUMNS:
            raise StoreError(self.path, f"table runs has columns {columns}, expected "
                                        f"{_RUN_COLUMNS}")
        if self.read_only:
            return
        mode = db.execute("PRAGMA journal_mode = WAL").fetchone()[0]
        if mode != "wal":
            raise StoreError(self.path, f"cannot switch to WAL journal (still {mode!r})")

    @staticmethod
    def _migrate(db: sqlite3.Connection) -> None:
        """Apply the missing migrations, each step in its own transaction.

        Another process may be migrating the same file at the same time: each step re-reads
        the version under the write lock.
        """
        while True:
            with _transaction(db):
                version = db.execute("PRAGMA user_version").fetchone()[0]
                if version >= SCHEMA_VERSION:
                    return
                _MIGRATIONS[version](db)
                db.execute(f"PRAGMA user_version = {version + 1}")

    def _connection(self) -> sqlite3.Connection:
        """This thread's connection (opened on first use)."""
        db: sqlite3.Connection | None = getattr(self._local, "db", None)
        if db is None:
            if self.read_only:
                db = sqlite3.connect(_read_only_uri(self.path), uri=True,
                                     timeout=self._busy_timeout_s, isolation_level=None,
                                     check_same_thread=False)
            else:
                db = sqlite3.connect(self.path, timeout=self._busy_timeout_s,
                                     isolation_level=None, check_same_thread=False)
                db.execute("PRAGMA synchronous = FULL")
            self._local.db = db
            with self._lock:
                self._connections.append(db)
        return db

    def close(self) -> None:
        """Close every connection (call when no other thread uses the store any more)."""
        with self._lock:
            for db in self._connections:
                db.close()
            self._connections.clear()
        self._local = threading.local()

    @contextmanager
    def _errors(self, writing: bool = False) -> Iterator[None]:
        try:
            yield
        except sqlite3.Error as exc:
            problem = str(exc)
            if writing:
                code = getattr(exc, "sqlite_errorcode", 0) & 0xFF  # primary result code
                if code == sqlite3.SQLITE_FULL:
                    problem = (f"cannot store the run: the disk is full ({exc}); stored runs "
                               "can still be read")
                elif code == sqlite3.SQLITE_READONLY:
                    problem = (f"cannot store the run: the store is read-only ({exc}); "
                               "stored runs can still be read")
                else:
                    problem = f"cannot store the run ({exc}); stored runs are kept as they were"
            raise StoreError(self.path, problem) from exc

    def check_writable(self) -> None:
        """Raise at once if saves cannot work (a read-only store), before a run is computed.

        Raises:
            StoreError: the store was opened read-only.
        """
        if self.read_only:
            raise StoreError(self.path, "is read-only (its data folder cannot be written): "
                                        "stored runs can be read, new ones cannot be stored")

    def save(self, run_id: str, model_version: str, scenario: dict[str, Any],
             designs: dict[str, Any], metrics: dict[str, Any],
             series: Mapping[str, np.ndarray]) -> StoredRun:
        """Store a run once; saving an id again returns the stored run unchanged.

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
               _dumps(scenario), _dumps(designs), _dumps(metrics), names, lengths,
               SERIES_CODEC, blob)
        self.check_writable()
        with self._errors(writing=True):
            db = self._connection()
            with _transaction(db):
                inserted = db.execute(
                    "INSERT OR IGNORE INTO runs (id, created_at, model_version, preset, "
                    "scenario_json, designs_json, metrics_json, series_names, series_lengths, "
                    "series_codec, series_blob) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    row).rowcount == 1
        if inserted:
            return StoredRun(run_id, model_version, created_at, json.loads(row[4]),
                             json.loads(row[5]), json.loads(row[6]),
                             decode_series(names, lengths, SERIES_CODEC, blob))
        stored = self.get(run_id)
        assert stored is not None, "runs are never deleted"
        if stored.model_version != model_version or _physics(stored.scenario) != _physics(
                scenario):
            raise RunConflictError(f"run {run_id!r} is stored with another model version or "
                                   "scenario; keeping the stored one")
        return stored

    def get(self, run_id: str) -> StoredRun | None:
        """The run stored under ``run_id``, or None.

        Raises:
            StoreError: the database failed, or the stored series cannot be decoded.
        """
        with self._errors():
            row = self._connection().execute(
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
        with self._errors():
            db = self._connection()
            seq = 2**63 - 1
            if before is not None:
                found = db.execute("SELECT seq FROM runs WHERE id = ?", (before,)).fetchone()
                if found is None:
                    raise RunNotFoundError(before, field="before")
                seq = found[0]
            rows = db.execute(
                "SELECT id, model_version, created_at, preset, metrics_json FROM runs "
                "WHERE seq < ? ORDER BY seq DESC LIMIT ?", (seq, limit)).fetchall()
        return [RunSummary(r[0], r[1], datetime.fromisoformat(r[2]), r[3], json.loads(r[4]))
                for r in rows]


def _writable(path: Path) -> bool:
    """Whether this process may create and write the store file (and its WAL beside it)."""
    if not os.access(path.parent, os.W_OK):
        return False
    return not path.exists() or os.access(path, os.W_OK)


def _nonempty(path: Path) -> bool:
    try:
        return path.stat().st_size > 0
    except OSError:
        return False


def _read_only_uri(path: Path) -> str:
    """The URI that opens a store read-only in a folder nobody can write.

    With a ``-wal`` file beside it (left by a killed writer) SQLite reads the committed runs
    in it through its ``-shm`` index; without one the file is complete, and ``immutable=1``
    lets SQLite read it without the ``-shm`` file it could not create.
    """
    uri = f"file:{quote(str(path.resolve()))}?mode=ro"
    wal = path.with_name(path.name + "-wal")
    return uri if _nonempty(wal) else uri + "&immutable=1"


def _physics(scenario: dict[str, Any]) -> dict[str, Any]:
    """A scenario without its preset label (the id ignores the label too)."""
    return {k: v for k, v in scenario.items() if k != "preset"}


def _check_header(path: Path) -> None:
    """Refuse, without opening it as a database, a file that is not an SQLite database of ours.

    Only the first 100 bytes are read. An empty or missing file is fine (a new store). The
    ``application_id`` in the file header is reliable because the schema is created before
    the WAL journal is switched on.
    """
    try:
        with path.open("rb") as f:
            head = f.read(100)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise StoreError(path, f"cannot be read: {exc}") from exc
    if not head:
        return
    if len(head) < 100 or not head.startswith(_SQLITE_MAGIC):
        raise StoreError(path, "is not a SQLite database (corrupt, or another kind of file); "
                               "refusing to touch it: move it away or choose another "
                               "--data-dir")
    app_id = int.from_bytes(head[68:72], "big")
    if app_id not in (0, APPLICATION_ID):
        raise StoreError(path, f"is a SQLite database of another program (application_id "
                               f"{app_id:#x}); refusing to touch it")
