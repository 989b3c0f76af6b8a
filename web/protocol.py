"""What the dashboard needs from the application: the shared service, as a protocol.

``web/`` never imports ``server/``; the composition root hands an object with these methods
to :class:`web.app.Dashboard`, and the REST routes call the very same ones.
"""

from __future__ import annotations

from typing import Any, Protocol

from kdmr_core import RunResult, Scenario, ScenarioIn
from kdmr_core.study.spec import StudySpec


class RunService(Protocol):
    """Runs scenarios (the one service function) and stores runs for sharing."""

    #: Version of the model that computes every run (part of a run's id).
    model_version: str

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

    def offline_copy(self, rid: str) -> str:
        """Stored run ``rid`` as one self-contained HTML file (3D playback, charts, metrics)."""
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
