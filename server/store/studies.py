"""The study store: studies and their members, in the same SQLite file as the runs.

Members are written in batches as they finish (one transaction a batch), so a study of
100,000 members streams to disk and a server killed mid-study keeps every member it
finished. A study whose server stopped (cleanly or not) while it was queued or running is
marked ``interrupted`` when a server opens the store again (:meth:`StudyStore.interrupt_all`).
"""

from __future__ import annotations

import base64
import secrets
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from server.store.codec import dumps, loads
from server.store.database import Database, cursor_seq
from server.store.errors import StoreError

#: Every state a study can be in; the last four are final until a resume.
STATUSES = ("queued", "running", "done", "cancelled", "failed", "interrupted")
#: A study in one of these has stopped; resume continues an ``interrupted`` or ``cancelled``.
FINAL = ("done", "cancelled", "failed", "interrupted")


class StudyNotFoundError(KeyError):
    """No study has this id."""

    def __init__(self, study_id: str, field: str = "study_id") -> None:
        self.study_id = study_id
        self.field = field
        super().__init__(study_id)

    def __str__(self) -> str:
        return f"no study with id {self.study_id!r}"


@dataclass(frozen=True)
class StoredStudy:
    """A study as stored (JSON parts decoded)."""

    id: str
    created_at: datetime
    updated_at: datetime
    kind: str
    spec: dict[str, Any]
    status: str
    total: int
    done: int
    failed: int
    elapsed_s: float
    result: dict[str, Any]
    error: str | None


def new_study_id() -> str:
    """A random 16-character lowercase base32 id (the run ids' alphabet)."""
    return base64.b32encode(secrets.token_bytes(10)).decode().lower()


_COLUMNS = ("id, created_at, updated_at, kind, spec_json, status, total, done, failed, "
            "elapsed_s, result_json, error")


_RECOUNT = ("UPDATE studies SET done = (SELECT count(*) FROM study_members WHERE study_id = ?1), "
            "failed = (SELECT count(*) FROM study_members WHERE study_id = ?1 AND status = "
            "'failed') WHERE id = ?1")


def _study(row: Sequence[Any]) -> StoredStudy:
    return StoredStudy(row[0], datetime.fromisoformat(row[1]), datetime.fromisoformat(row[2]),
                       row[3], loads(row[4]), row[5], row[6], row[7], row[8], row[9],
                       loads(row[10]), row[11])


class StudyStore:
    """Studies and members in the store's database (shared with the run store)."""

    def __init__(self, database: Database) -> None:
        self.database = database

    def _write(self, what: str, sql: str, params: Sequence[Any]) -> int:
        with self.database.writing(what) as db:
            return int(db.execute(sql, params).rowcount)

    def create(self, kind: str, spec: dict[str, Any], total: int) -> StoredStudy:
        """Store a new ``queued`` study and return it."""
        now = datetime.now(UTC).isoformat()
        sid = new_study_id()
        self._write("the study", f"INSERT INTO studies ({_COLUMNS}) VALUES "
                                 "(?, ?, ?, ?, ?, 'queued', ?, 0, 0, 0.0, '{}', NULL)",
                    (sid, now, now, kind, dumps(spec), total))
        found = self.get(sid)
        assert found is not None
        return found

    def get(self, study_id: str) -> StoredStudy | None:
        """The study ``study_id``, or None."""
        with self.database.errors():
            row = self.database.connection().execute(
                f"SELECT {_COLUMNS} FROM studies WHERE id = ?", (study_id,)).fetchone()
        return _study(row) if row else None

    def update(self, study_id: str, *, status: str | None = None,
               elapsed_s: float | None = None, result: dict[str, Any] | None = None,
               error: str | None = None) -> None:
        """Change a study's status, elapsed time, result or error."""
        sets: list[str] = ["updated_at = ?"]
        params: list[object] = [datetime.now(UTC).isoformat()]
        values: tuple[tuple[str, object], ...] = (
            ("status", status), ("elapsed_s", elapsed_s),
            ("result_json", dumps(result) if result is not None else None), ("error", error))
        for column, value in values:
            if value is not None:
                sets.append(f"{column} = ?")
                params.append(value)
        self._write("the study", f"UPDATE studies SET {', '.join(sets)} WHERE id = ?",
                    (*params, study_id))

    def add_members(self, study_id: str, rows: Sequence[dict[str, Any]],
                    elapsed_s: float) -> None:
        """Store finished members (one transaction) and count them into the progress."""
        if not rows:
            return
        data = [(study_id, r["index"], r["trial"], r["status"], r["reason"],
                 dumps(r["values"]), dumps(r["metrics"])) for r in rows]
        failed = sum(r["status"] == "failed" for r in rows)
        with self.database.writing("the study's members") as db:
            added = db.executemany(
                "INSERT OR IGNORE INTO study_members (study_id, idx, trial, status, "
                "reason, values_json, metrics_json) VALUES (?, ?, ?, ?, ?, ?, ?)",
                data).rowcount
            if added != len(rows):  # a member stored twice (a rescheduled task): recount
                db.execute(_RECOUNT, (study_id,))
            else:
                db.execute("UPDATE studies SET done = done + ?, failed = failed + ? "
                           "WHERE id = ?", (added, failed, study_id))
            db.execute("UPDATE studies SET elapsed_s = ?, updated_at = ? WHERE id = ?",
                       (elapsed_s, datetime.now(UTC).isoformat(), study_id))

    def delete_members(self, study_id: str, indices: Sequence[int]) -> None:
        """Drop members (a resumed tune's unfinished trials) and recount the progress."""
        with self.database.writing("the study") as db:
            db.executemany("DELETE FROM study_members WHERE study_id = ? AND idx = ?",
                           [(study_id, i) for i in indices])
            db.execute(_RECOUNT, (study_id,))

    def member_indices(self, study_id: str) -> set[int]:
        """Indices of the members stored so far."""
        with self.database.errors():
            rows = self.database.connection().execute(
                "SELECT idx FROM study_members WHERE study_id = ?", (study_id,)).fetchall()
        return {r[0] for r in rows}

    def members(self, study_id: str, chunk: int = 2000) -> Iterator[dict[str, Any]]:
        """Every stored member in index order, read in chunks (constant memory)."""
        last = -1
        while True:
            with self.database.errors():
                rows = self.database.connection().execute(
                    "SELECT idx, trial, status, reason, values_json, metrics_json FROM "
                    "study_members WHERE study_id = ? AND idx > ? ORDER BY idx LIMIT ?",
                    (study_id, last, chunk)).fetchall()
            if not rows:
                return
            for r in rows:
                yield {"index": r[0], "trial": r[1], "status": r[2], "reason": r[3],
                       "values": loads(r[4]), "metrics": loads(r[5])}
            last = rows[-1][0]

    def recent(self, limit: int, before: str | None = None) -> list[StoredStudy]:
        """Up to ``limit`` studies, newest first, created before study ``before``."""
        with self.database.errors():
            db = self.database.connection()
            seq = cursor_seq(db, "studies", before)
            if seq is None:
                raise StudyNotFoundError(str(before), field="before")
            rows = db.execute(f"SELECT {_COLUMNS} FROM studies WHERE seq < ? ORDER BY seq "
                              "DESC LIMIT ?", (seq, limit)).fetchall()
        return [_study(r) for r in rows]

    def interrupt_all(self) -> int:
        """Mark every queued or running study ``interrupted`` (a server starting up).

        Returns:
            How many were.
        """
        if self.database.read_only:
            return 0
        try:
            return self._write("the studies", "UPDATE studies SET status = 'interrupted', "
                                              "updated_at = ? WHERE status IN ('queued', "
                                              "'running')", (datetime.now(UTC).isoformat(),))
        except StoreError:
            return 0
