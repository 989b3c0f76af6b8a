"""The study service as the dashboard's Study tab sees it (:class:`web.protocol.StudyService`).

The tab gets the same bodies as ``GET /api/v1/studies/{id}`` (JSON form) and the stored
member rows; links are built with the run service's link base (the public URL, else the
page's own address), like the dashboard's run links.
"""

from __future__ import annotations

from typing import Any

from kdmr_core.study.spec import StudySpec
from server.store.studies import StudyNotFoundError
from server.studies.service import StudyService


class DashboardStudies:
    """Adapts :class:`~server.studies.service.StudyService` to the dashboard's protocol."""

    def __init__(self, studies: StudyService) -> None:
        self.studies = studies

    def start(self, spec: StudySpec) -> str:
        """Check, store and start ``spec``; its id."""
        return self.studies.create(spec).id

    def state(self, study_id: str) -> dict[str, Any] | None:
        """The study's REST body as JSON data; None if unknown."""
        try:
            return self.studies.get(study_id).model_dump(mode="json")
        except StudyNotFoundError:
            return None

    def members(self, study_id: str) -> list[dict[str, Any]]:
        """Every stored member, in index order."""
        return list(self.studies.runner.store.members(study_id))

    def cancel(self, study_id: str) -> None:
        """Stop the study."""
        self.studies.cancel(study_id)

    def resume(self, study_id: str) -> None:
        """Continue a stopped study."""
        self.studies.resume(study_id)

    def share_url(self, study_id: str, base: str | None = None) -> str:
        """The study's link (``/s/{id}``) on ``base``, the page's address (no public URL)."""
        return self.studies.share_url(study_id, base)
