"""The run worker of one client: the newest request through the shared service.

It runs off viser's threads, and latest wins: superseded requests are dropped.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from kdmr_core import KdmrError, RunResult, ScenarioIn
from web.protocol import RunService
from web.worker import LatestWins


class RunWorker:
    """Runs requests one at a time, newest first, and reports each outcome.

    Args:
        service: the shared service (its ``run`` is the one the REST API uses).
        on_result: called with the run's id, the result and the time it took [ms].
        on_error: called with the reason a request could not run (bad input, physics).
        name: the worker thread's name.
    """

    def __init__(self, service: RunService,
                 on_result: Callable[[str, RunResult, float], None],
                 on_error: Callable[[Exception], None], name: str) -> None:
        self._service = service
        self._on_result = on_result
        self._on_error = on_error
        self._latest: LatestWins[ScenarioIn] = LatestWins(self._run, name=name)

    def submit(self, request: ScenarioIn) -> None:
        """Queue ``request``, replacing one that has not started yet."""
        self._latest.submit(request)

    @property
    def has_pending(self) -> bool:
        """True when a newer request waits to run."""
        return self._latest.has_pending

    @property
    def busy(self) -> bool:
        """True while a request runs or waits."""
        return not self._latest.idle

    def stop(self) -> None:
        """Finish the running request, drop the pending one, end the thread."""
        self._latest.stop()

    def _run(self, request: ScenarioIn) -> None:
        start = time.perf_counter()
        try:
            rid, result = self._service.run(request)
        except (KdmrError, ValueError) as exc:  # ParameterError and pydantic errors alike
            self._on_error(exc)
            return
        self._on_result(rid, result, 1000 * (time.perf_counter() - start))
