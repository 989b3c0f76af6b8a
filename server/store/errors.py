"""Errors of the store: an unusable file, an unknown or deleted run, a content conflict."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path


class StoreError(RuntimeError):
    """The store cannot be used: corrupt, foreign, newer or unreachable database file.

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

    def __init__(self, run_id: str, field: str = "run_id", message: str | None = None) -> None:
        self.run_id = run_id
        self.field = field
        super().__init__(message or f"no run with id {run_id!r}")


class RunGoneError(RunNotFoundError):
    """The run with this id was deleted (its tombstone is kept): 410 Gone, not 404.

    A kind of :class:`RunNotFoundError`, so code that handles an unknown run handles a
    deleted one too; the REST API answers it apart (410, saying when).

    Attributes:
        run_id: the id asked for.
        deleted_at: when it was deleted (UTC).
        field: the request field that carried it.
    """

    def __init__(self, run_id: str, deleted_at: datetime, field: str = "run_id") -> None:
        self.deleted_at = deleted_at
        when = deleted_at.astimezone(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
        super().__init__(run_id, field, f"run {run_id!r} was deleted at {when}; it is gone "
                                        "from this server (storing the same scenario again "
                                        "re-creates it)")


class RunConflictError(RuntimeError):
    """A run with this id is stored with a different model version or scenario.

    Ids are content-addressed, so this means a hash collision or a model change that did not
    bump ``MODEL_VERSION``; the stored run is kept as it is.
    """
