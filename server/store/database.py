"""One SQLite file under ``--data-dir``: opened, checked, migrated, shared by threads.

Durability and concurrency: WAL journal with ``synchronous=FULL``, so a commit is on disk
before a write returns; a process killed at any instant leaves every committed row intact.
Each thread uses its own connection, closed once the thread has ended (when the next thread
opens one); writes run in ``BEGIN IMMEDIATE`` transactions and wait up to a busy timeout for
other writers (threads or processes).

A file that is not ours (another program's SQLite database, a corrupt file, a newer schema) is
refused with :class:`StoreError` and never written to. A data folder that cannot be written
(a read-only mount, a backup copy) opens the file read-only: every read works, every write
raises :class:`StoreError` saying so. A write that fails for lack of space raises
:class:`StoreError` too and leaves the stored rows as they were.
"""

from __future__ import annotations

import os
import sqlite3
import threading
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from urllib.parse import quote

from server.store.errors import StoreError
from server.store.schema import APPLICATION_ID, MIGRATIONS, SCHEMA_VERSION, TABLES

_SQLITE_MAGIC = b"SQLite format 3\x00"


class Database:
    """The store's SQLite file (see the module docstring).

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
        #: Every open connection, with the thread it belongs to.
        self._connections: list[tuple[weakref.ref[threading.Thread], sqlite3.Connection]] = []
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
        db = self.connection()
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
        for table, expected in TABLES.items():
            columns = tuple(r[1] for r in db.execute(f"PRAGMA table_info({table})"))
            if columns != expected:
                raise StoreError(self.path, f"table {table} has columns {columns}, expected "
                                            f"{expected}")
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
            with transaction(db):
                version = db.execute("PRAGMA user_version").fetchone()[0]
                if version >= SCHEMA_VERSION:
                    return
                MIGRATIONS[version](db)
                db.execute(f"PRAGMA user_version = {version + 1}")

    def connection(self) -> sqlite3.Connection:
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
            # the listing's case-insensitive search (server.store.listing): Unicode folding
            db.create_function("casefold", 1, _casefold, deterministic=True)
            self._local.db = db
            with self._lock:
                self._close_ended()
                self._connections.append((weakref.ref(threading.current_thread()), db))
        return db

    def _close_ended(self) -> None:
        """Close the connections of threads that have ended (holding ``_lock``).

        A study runs in a thread of its own, and so does each dashboard session's worker:
        without this, each left its connection open (two file descriptors and SQLite's page
        cache) until the store closed, and a long-lived server ran out of descriptors.
        Called when a thread opens its connection, so the open ones are at most the live
        threads' and those that ended since.
        """
        live = []
        for owner, db in self._connections:
            thread = owner()
            if thread is not None and thread.is_alive():
                live.append((owner, db))
            else:
                db.close()
        self._connections = live

    def close(self) -> None:
        """Close every connection (call when no other thread uses the store any more)."""
        with self._lock:
            for _, db in self._connections:
                db.close()
            self._connections.clear()
        self._local = threading.local()

    @contextmanager
    def errors(self, writing: str | None = None) -> Iterator[None]:
        """Turn database failures into :class:`StoreError`.

        Args:
            writing: what a write stores (``"the run"``), for its messages; None for reads.
        """
        try:
            yield
        except sqlite3.Error as exc:
            problem = str(exc)
            if writing is not None:
                code = getattr(exc, "sqlite_errorcode", 0) & 0xFF  # primary result code
                if code == sqlite3.SQLITE_FULL:
                    problem = (f"cannot store {writing}: the disk is full ({exc}); stored runs "
                               "can still be read")
                elif code == sqlite3.SQLITE_READONLY:
                    problem = (f"cannot store {writing}: the store is read-only ({exc}); "
                               "stored runs can still be read")
                else:
                    problem = (f"cannot store {writing} ({exc}); stored runs are kept as they "
                               "were")
            raise StoreError(self.path, problem) from exc

    @contextmanager
    def writing(self, what: str) -> Iterator[sqlite3.Connection]:
        """A write transaction on this thread's connection, failures as StoreError.

        Args:
            what: what the write stores, for the messages (``"the study"``).
        """
        self.check_writable()
        with self.errors(writing=what):
            db = self.connection()
            with transaction(db):
                yield db

    def check_writable(self, refused: str = "new ones cannot be stored") -> None:
        """Raise at once if writes cannot work (a read-only store), before work is done.

        Args:
            refused: what cannot be done, for the message ("new ones cannot be stored").

        Raises:
            StoreError: the store was opened read-only.
        """
        if self.read_only:
            raise StoreError(self.path, "is read-only (its data folder cannot be written): "
                                        f"stored runs can be read, {refused}")


def cursor_seq(db: sqlite3.Connection, table: str, before: str | None) -> int | None:
    """The ``seq`` of row ``before`` of ``table``: a listing's cursor.

    The largest seq when ``before`` is None; None when no row has that id.
    """
    if before is None:
        return 2**63 - 1
    found = db.execute(f"SELECT seq FROM {table} WHERE id = ?", (before,)).fetchone()
    return None if found is None else int(found[0])


@contextmanager
def transaction(db: sqlite3.Connection) -> Iterator[None]:
    """A write transaction that takes the write lock up front (waits the busy timeout)."""
    db.execute("BEGIN IMMEDIATE")
    try:
        yield
        db.execute("COMMIT")
    except BaseException:
        if db.in_transaction:
            db.execute("ROLLBACK")
        raise


def _casefold(text: str | None) -> str | None:
    return None if text is None else text.casefold()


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

    With a ``-wal`` file beside it (left by a killed writer) SQLite reads the committed rows
    in it through its ``-shm`` index; without one the file is complete, and ``immutable=1``
    lets SQLite read it without the ``-shm`` file it could not create.
    """
    uri = f"file:{quote(str(path.resolve()))}?mode=ro"
    wal = path.with_name(path.name + "-wal")
    return uri if _nonempty(wal) else uri + "&immutable=1"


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
