"""Errors of the store: an unusable file, an unknown run, a content conflict."""

from __future__ import annotations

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

    def __init__(self, run_id: str, field: str = "run_id") -> None:
        self.run_id = run_id
        self.field = field
        super().__init__(f"no run with id {run_id!r}")


class RunConflictError(RuntimeError):
    """A run with this id is stored with a different model version or scenario.

    Ids are content-addressed, so this means a hash collision or a model change that did not
    bump ``MODEL_VERSION``; the stored run is kept as it is.
    """
