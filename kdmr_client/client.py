"""The client: one method per use, httpx underneath, the server's models on top."""

from __future__ import annotations

import io
import json
import os
import time
from collections.abc import Callable, Iterator
from types import TracebackType
from typing import Any

import httpx
import numpy as np

from server.schemas import ErrorOut, LqrResponse, RunPage, RunResponse, RunSummary
from server.studies.schemas import StudyResponse

#: The gains export formats and their files' suffixes (``GET /api/v1/runs/{id}/gains.*``).
GAINS_SUFFIXES = {"yaml": ".yaml", "json": ".json", "c": ".h", "matlab": ".m",
                  "ros2": ".ros2.yaml"}
#: The statuses a study ends in.
STUDY_ENDS = ("done", "cancelled", "failed", "interrupted")


class ApiError(RuntimeError):
    """The server refused a request: its problem details, with the fields it names.

    Attributes:
        status: the HTTP status.
        problem: the RFC 9457 body (``type``, ``title``, ``detail``, ``errors`` ...).
    """

    def __init__(self, status: int, problem: ErrorOut) -> None:
        self.status = status
        self.problem = problem
        super().__init__(f"{status} {problem.title}: {problem.detail}")

    @property
    def fields(self) -> list[str]:
        """The fields the server named (``pitch.R``, ``duration_s``, ...)."""
        return [e.field for e in self.problem.errors]


class Run(RunResponse):
    """A run as the server stores it; ``series`` are numpy arrays."""

    def metric(self, name: str) -> Any:
        """A metric by its dotted name, e.g. ``pitch.settling_time_s`` or ``arm.status``."""
        group, key = name.split(".", 1)
        values = getattr(self.metrics, group).model_dump()
        if key not in values:
            raise KeyError(f"no metric {name!r}")
        return values[key]


class Client:
    """The REST API of one KDMR Tuner server.

    Args:
        url: the server, e.g. ``http://127.0.0.1:8000``.
        timeout_s: the longest a request may take [s].
        retries: how often a busy server's 503 is retried, waiting its ``Retry-After``.
        http: an httpx client to use instead of making one (its base URL is the server's).
        token: the server's access token (sent as ``Authorization: Bearer``); default
            ``$KDMR_TOKEN``, none if unset.
    """

    def __init__(self, url: str = "http://127.0.0.1:8000", timeout_s: float = 120.0,
                 retries: int = 5, http: httpx.Client | None = None,
                 token: str | None = None) -> None:
        token = token if token is not None else os.environ.get("KDMR_TOKEN")
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self._http = http or httpx.Client(base_url=url.rstrip("/"), timeout=timeout_s,
                                          headers=headers)
        if http is not None:
            http.headers.update(headers)
        self._owns = http is None
        self.retries = retries

    def __enter__(self) -> Client:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection pool (if this client made it)."""
        if self._owns:
            self._http.close()

    def _send(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        for attempt in range(self.retries + 1):
            response = self._http.request(method, path, **kwargs)
            if response.status_code == 503 and attempt < self.retries:
                time.sleep(min(float(response.headers.get("retry-after", 1)), 5.0))
                continue
            if response.status_code >= 400:
                raise ApiError(response.status_code, _problem(response))
            return response
        raise AssertionError("unreachable")

    def run(self, scenario: dict[str, Any] | None = None, *, output_hz: float | None = None,
            **fields: Any) -> Run:
        """Run (or fetch, if stored) a scenario: ``scenario`` and ``fields`` are its fields.

        ``kdmr.run(preset="paper-fig6", arm={"kp_x": 300})`` is ``POST /api/v1/runs`` of that
        body; missing fields take the server's defaults.

        Raises:
            ApiError: the server refused it (e.g. 422 naming the field).
        """
        params: dict[str, Any] = {"format": "npz"}
        if output_hz is not None:
            params["output_hz"] = output_hz
        answer = self._send("POST", "/api/v1/runs", json={**(scenario or {}), **fields},
                            params=params)
        return _run_of_archive(answer.content)

    def get(self, run_id: str, output_hz: float | None = None) -> Run:
        """A stored run by its id (``GET /api/v1/runs/{id}``)."""
        params: dict[str, Any] = {"format": "npz"}
        if output_hz is not None:
            params["output_hz"] = output_hz
        return _run_of_archive(self._send("GET", f"/api/v1/runs/{run_id}",
                                          params=params).content)

    def list(self, limit: int = 20) -> Iterator[RunSummary]:
        """Stored runs, newest first, following the pages for as long as you iterate."""
        before: str | None = None
        while True:
            params: dict[str, Any] = {"limit": min(limit, 100)}
            if before is not None:
                params["before"] = before
            page = RunPage.model_validate(self._send("GET", "/api/v1/runs",
                                                     params=params).json())
            yield from page.items
            if page.next_before is None:
                return
            before = page.next_before

    def lqr(self, axis: str = "pitch", **fields: Any) -> LqrResponse:
        """An LQR design of one axis (``POST /api/v1/lqr``): ``preset``, ``Q``, ``R``, ``plant``."""
        return LqrResponse.model_validate(self._send("POST", "/api/v1/lqr",
                                                     json={"axis": axis, **fields}).json())

    def series_csv(self, run_id: str) -> str:
        """A run's full-rate series as the CSV the server exports."""
        return self._send("GET", f"/api/v1/runs/{run_id}/series.csv").text

    def bryson(self, axis: str = "pitch", **limits: Any) -> LqrResponse:
        """Bryson's rule (``POST /api/v1/lqr/bryson``): Q, R and the design.

        From the largest acceptable excursions, e.g. ``bryson("pitch", v_error_max_mps=1,
        f_max_n=180, tau_max_nm=0.1)``.
        """
        return LqrResponse.model_validate(self._send("POST", "/api/v1/lqr/bryson",
                                                     json={"axis": axis, **limits}).json())

    def gains(self, run_id: str, fmt: str = "yaml") -> str:
        """A stored run's tuned controller as a file's text (``GET /api/v1/runs/{id}/gains.*``).

        ``fmt``: ``yaml``, ``json``, ``c`` (a C99 header), ``matlab`` or ``ros2``.
        """
        suffix = GAINS_SUFFIXES.get(fmt)
        if suffix is None:
            raise ValueError(f"fmt: one of {', '.join(GAINS_SUFFIXES)}, got {fmt!r}")
        return self._send("GET", f"/api/v1/runs/{run_id}/gains{suffix}").text

    def study(self, spec: dict[str, Any], *,
              progress: Callable[[StudyResponse], None] | None = None,
              poll_s: float = 0.5, timeout_s: float | None = None) -> StudyResponse:
        """Post a design study (``POST /api/v1/studies``) and wait for it to finish.

        Args:
            spec: the study spec (kind, base, parameters, uncertain, objective, ...).
            progress: called with the study each time its progress changes, e.g.
                ``lambda s: print(s.progress.done, "/", s.progress.total)``.
            poll_s: how often to ask [s].
            timeout_s: give up waiting after this long [s] (the study goes on); None: wait.

        Returns:
            The study as it ended: done (``best``, ``pareto`` or ``summary``), cancelled,
            failed or interrupted.

        Raises:
            ApiError: the server refused the spec (422 naming the field) or the cluster is
                unreachable (503).
            TimeoutError: ``timeout_s`` passed first.
        """
        posted = StudyResponse.model_validate(
            self._send("POST", "/api/v1/studies", json=spec).json())
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        seen: tuple[str, int] | None = None
        while True:
            study = self.get_study(posted.id)
            if progress is not None and (study.status, study.progress.done) != seen:
                seen = (study.status, study.progress.done)
                progress(study)
            if study.status in STUDY_ENDS:
                return study
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"study {study.id} is still {study.status} after "
                                   f"{timeout_s} s")
            time.sleep(poll_s)

    def get_study(self, study_id: str) -> StudyResponse:
        """A study's state, progress and answer (``GET /api/v1/studies/{id}``)."""
        return StudyResponse.model_validate(
            self._send("GET", f"/api/v1/studies/{study_id}").json())

    def edit(self, run_id: str, **changes: Any) -> RunSummary:
        """Change a run's ``name``, ``notes`` or ``tags`` (``PATCH /api/v1/runs/{id}``).

        A None clears one; the content and the id never change.
        """
        return RunSummary.model_validate(
            self._send("PATCH", f"/api/v1/runs/{run_id}", json=changes).json())

    def delete(self, run_id: str) -> None:
        """Delete a run (``DELETE /api/v1/runs/{id}``): its links answer 410 Gone after."""
        self._send("DELETE", f"/api/v1/runs/{run_id}")

    def page(self, limit: int = 20, before: str | None = None,
             **filters: Any) -> RunPage:
        """One page of the run listing (``GET /api/v1/runs``); ``filters`` as its query."""
        params: dict[str, Any] = {"limit": limit, **{k: v for k, v in filters.items()
                                                     if v is not None}}
        if before is not None:
            params["before"] = before
        return RunPage.model_validate(self._send("GET", "/api/v1/runs", params=params).json())

    def download(self, run_id: str, name: str = "", **params: Any) -> bytes:
        """A stored run's resource as the server sends it.

        ``name``: ``""`` (the JSON body), ``series.csv``, ``metrics.csv``, ``scenario.yaml``
        or ``offline.html``; ``params`` go in the query (``format="npz"``).
        """
        path = (f"/r/{run_id}/offline.html" if name == "offline.html"
                else f"/api/v1/runs/{run_id}" + (f"/{name}" if name else ""))
        return self._send("GET", path, params=params).content


def _problem(response: httpx.Response) -> ErrorOut:
    """The problem details of a refusal (made up for a body that is not ours: a proxy's)."""
    try:
        return ErrorOut.model_validate(response.json())
    except ValueError:
        reason = response.reason_phrase or "error"
        return ErrorOut.model_validate({
            "type": "about:blank", "title": reason, "status": response.status_code,
            "detail": f"{response.status_code} {reason} from {response.url}",
            "instance": response.url.path, "message": reason, "errors": []})


def _run_of_archive(content: bytes) -> Run:
    archive = np.load(io.BytesIO(content))
    body = json.loads(archive["run"].item())
    series = {name: archive[name] for name in archive.files if name != "run"}
    return Run.model_validate({**body, "series": series})
