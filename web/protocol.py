"""What the dashboard needs from the application: the shared service, as a protocol.

``web/`` never imports ``server/``; the composition root hands an object with these methods
to :class:`web.app.Dashboard`, and the REST routes call the very same ones.
"""

from __future__ import annotations

from typing import Protocol

from kdmr_core.run import RunResult
from kdmr_core.scenario import ScenarioIn


class RunService(Protocol):
    """Runs scenarios (the one service function) and stores runs for sharing."""

    def run(self, request: ScenarioIn) -> tuple[str, RunResult]:
        """Resolve and run ``request``; return its id and result."""
        ...

    def share_url(self, rid: str, result: RunResult) -> str:
        """Store the run and return the absolute link that reopens it."""
        ...

    def load(self, rid: str) -> RunResult | None:
        """The stored run ``rid`` re-created from its scenario, or None if unknown."""
        ...
