"""What the dashboard needs from the application: the shared service, as a protocol.

``web/`` never imports ``server/``; the composition root hands an object with these methods
to :class:`web.app.Dashboard`, and the REST routes call the very same ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from typing import Any, Protocol

from kdmr_core import RunResult, Scenario, ScenarioIn
from kdmr_core.study.spec import StudySpec


class RunRecord(Protocol):
    """A stored run as the listing shows it (the REST API's ``RunSummary``)."""

    id: str
    name: str | None
    notes: str | None
    tags: list[str]
    created_at: datetime
    preset: str | None
    share_url: str
    metrics: dict[str, dict[str, Any]]


class RunListing(Protocol):
    """A page of the run listing (the REST API's ``RunPage``)."""

    items: Sequence[RunRecord]


class RunService(Protocol):
    """Runs scenarios (the one service function) and stores runs for sharing."""

    #: Version of the model that computes every run (part of a run's id).
    model_version: str
    #: Names of the formats :meth:`gains_file` renders (yaml, json, c, matlab, ros2).
    gains_formats: tuple[str, ...]

    def run(self, request: ScenarioIn) -> tuple[str, RunResult]:
        """Resolve and run ``request``; return its id and result."""
        ...

    def share(self, request: ScenarioIn, base: str | None = None) -> str:
        """Store the run of ``request`` and return the absolute link that reopens it.

        ``base`` is the address the reader's page was opened at (used without a public URL).
        """
        ...

    def stored_scenario(self, rid: str) -> tuple[Scenario, str] | None:
        """Full scenario and model version of stored run ``rid``; None if unknown."""
        ...

    def gains_file(self, request: ScenarioIn, fmt: str) -> tuple[str, bytes]:
        """File name and content of ``request``'s controller exported as ``fmt``."""
        ...

    def offline_copy(self, rid: str) -> str:
        """Stored run ``rid`` as one self-contained HTML file (3D playback, charts, metrics)."""
        ...

    def record(self, rid: str, base: str | None = None) -> RunRecord | None:
        """Stored run ``rid``'s record (name, notes, tags, key metrics); None if not stored."""
        ...

    def set_record(self, rid: str, changes: dict[str, Any],
                   base: str | None = None) -> RunRecord:
        """Change stored run ``rid``'s name, notes or tags by ``PATCH``'s rules.

        Raises:
            ValueError: naming the field the rules refuse.
        """
        ...

    def recent_runs(self, limit: int, before: str | None = None,
                    base: str | None = None) -> RunListing:
        """The newest stored runs, their links built on ``base``."""
        ...


class StudyService(Protocol):
    """Starts, watches, stops and shares design studies (the Study tab's side of them).

    A study's state is its REST body (``GET /api/v1/studies/{id}``) in JSON form; its
    members are the store's rows (``index``, ``trial``, ``status``, ``reason``, ``values``
    in path order, ``metrics`` by registry name), in index order.
    """

    def start(self, spec: StudySpec) -> str:
        """Check, store and start ``spec``; return the new study's id.

        Raises:
            ParameterError: a bad spec (naming the field).
            RuntimeError: the cluster or the store cannot take it now (the reason).
        """
        ...

    def state(self, study_id: str) -> dict[str, Any] | None:
        """The study's body (status, progress, eta_s, best, summary, ...); None if unknown."""
        ...

    def members(self, study_id: str) -> list[dict[str, Any]]:
        """Every member stored so far, in index order."""
        ...

    def cancel(self, study_id: str) -> None:
        """Stop the study (its members are kept)."""
        ...

    def resume(self, study_id: str) -> None:
        """Continue a cancelled, interrupted or failed study."""
        ...

    def share_url(self, study_id: str, base: str | None = None) -> str:
        """The absolute link that opens the dashboard on the study (``/s/{id}``).

        ``base`` is the address the reader's page was opened at (used without a public URL).
        """
        ...
