"""WAL checkpoints in a thread of their own, off the path of the writes that need them.

SQLite's automatic checkpoint runs inside the commit that crosses its threshold: every few
full-rate runs one POST copied the whole WAL (megabytes) into the database file and synced
it before it could answer, a third of a POST's store time on average. The store's
connections therefore turn it off (``wal_autocheckpoint = 0``) and this thread runs a
PASSIVE checkpoint, which never blocks readers or writers, once the WAL has grown past
:data:`CHECKPOINT_BYTES` since a write told it so. A checkpoint is not needed for
durability (a committed row is in the synced WAL); it keeps the WAL short.
"""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path

#: WAL size that triggers a checkpoint [bytes] (SQLite's default is 1000 pages, ~4 MB).
CHECKPOINT_BYTES = 4 * 2**20


class Checkpointer:
    """The checkpoint thread of one database file (started by the first :meth:`wrote`).

    Args:
        path: the database file (WAL journal).
        busy_timeout_s: how long a checkpoint waits for a lock it needs [s].
    """

    def __init__(self, path: Path, busy_timeout_s: float = 30.0) -> None:
        self.path = Path(path)
        self._wal = self.path.with_name(self.path.name + "-wal")
        self._busy_timeout_s = busy_timeout_s
        self._wake = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stopping = False
        #: Checkpoints run so far (for tests and benchmarks).
        self.count = 0

    def wrote(self) -> None:
        """Say that a write committed: check the WAL's size soon (starts the thread once)."""
        with self._lock:
            if self._stopping:
                return
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="kdmr-wal-checkpoint",
                                                daemon=True)
                self._thread.start()
        self._wake.set()

    def close(self) -> None:
        """Stop the thread after any checkpoint under way."""
        with self._lock:
            self._stopping = True
            thread = self._thread
        self._wake.set()
        if thread is not None:
            thread.join()

    def _run(self) -> None:
        db = sqlite3.connect(self.path, timeout=self._busy_timeout_s, isolation_level=None)
        try:
            while True:
                self._wake.wait()
                self._wake.clear()
                if self._stopping:
                    return
                if self._wal_bytes() >= CHECKPOINT_BYTES:
                    try:
                        db.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchall()
                        self.count += 1
                    except sqlite3.Error:  # busy or failing: the next write tries again
                        pass
        finally:
            db.close()

    def _wal_bytes(self) -> int:
        try:
            return self._wal.stat().st_size
        except OSError:
            return 0
