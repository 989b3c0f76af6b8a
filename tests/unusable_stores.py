"""Files a run store must refuse at start-up (and never write), with the words it says why.

Shared by the store's own tests (``RunStore`` raises) and the fault tests (``kdmr serve``
exits), so both check the same corpus.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from pathlib import Path

import numpy as np

from server.store import RunStore


def garbage(path: Path) -> None:
    """Not an SQLite file at all."""
    path.write_bytes(b"not a database, but someone's notes\n" * 50)


def other_program(path: Path) -> None:
    """Another program's SQLite database."""
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE invoices (n INTEGER)")
    db.commit()
    db.close()


def other_application_id(path: Path) -> None:
    """An SQLite file marked as another application's."""
    db = sqlite3.connect(path)
    db.execute("PRAGMA application_id = 1234")
    db.commit()
    db.close()


def newer_schema(path: Path) -> None:
    """Our store, written by a newer version of the schema."""
    RunStore(path).close()
    db = sqlite3.connect(path)
    db.execute("PRAGMA user_version = 99")
    db.commit()
    db.close()


def damaged_table(path: Path) -> None:
    """Our store with the runs table's root page overwritten."""
    store = RunStore(path)
    for i in range(3):
        store.save(f"r{i}", "test", {"preset": None, "i": i}, {}, {},
                   {"t_s": np.arange(1000.0)})
    store.close()  # checkpoints the WAL into the file
    db = sqlite3.connect(path)
    page_size = db.execute("PRAGMA page_size").fetchone()[0]
    root = db.execute("SELECT rootpage FROM sqlite_master WHERE name = 'runs'").fetchone()[0]
    db.close()
    with path.open("r+b") as f:
        f.seek((root - 1) * page_size)
        f.write(b"\xa5" * page_size)


def truncated(path: Path) -> None:
    """An SQLite header cut short."""
    other_application_id(path)
    path.write_bytes(path.read_bytes()[:60])


#: (how to make the file, a regular expression the refusal must match)
UNUSABLE: list[tuple[Callable[[Path], None], str]] = [
    (garbage, "not a SQLite database"),
    (other_program, "another program"),
    (other_application_id, "another program"),
    (newer_schema, "newer"),
    (damaged_table, "corrupt|malformed"),
    (truncated, "not a SQLite database"),
]
