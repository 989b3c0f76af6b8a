"""The study service behind the REST routes, the CLI and (later) the dashboard's Study tab."""

from __future__ import annotations

import asyncio
import csv
import io
import json
from collections.abc import AsyncIterator, Callable, Iterator
from typing import Any

from kdmr_core.metric_catalog import scalar_metrics
from kdmr_core.study.spec import StudySpec
from server.bodies import csv_cell
from server.store.studies import FINAL, StoredStudy
from server.studies.runner import StudyRunner
from server.studies.schemas import Progress, StudyPage, StudyResponse


class StudyService:
    """Creates, reads, cancels and resumes studies; builds their bodies.

    Links (the study's page, its chosen runs' pages) are built when a study is read, from
    ``link_base`` (the run service's: the public URL, else the reader's address), so they
    follow the address the reader used, like the runs' links.

    Args:
        runner: runs the studies.
        link_base: the base of links given the reader's address (or None).
    """

    def __init__(self, runner: StudyRunner, link_base: Callable[[str | None], str]) -> None:
        self.runner = runner
        self.link_base = link_base

    def share_url(self, study_id: str, base: str | None = None) -> str:
        """The study's page."""
        return f"{self.link_base(base)}/s/{study_id}"

    def body(self, s: StoredStudy, base: str | None = None) -> StudyResponse:
        """The body of a stored study, its links made for ``base`` (the reader's address)."""
        root = self.link_base(base)
        r = _with_links(s.result, root)
        eta = None
        if s.status == "running" and s.done > 0:
            eta = s.elapsed_s / s.done * max(0, s.total - s.done)
        return StudyResponse(
            id=s.id, kind=s.kind, status=s.status,
            progress=Progress(done=s.done, total=s.total, failed=s.failed),
            elapsed_s=s.elapsed_s, eta_s=eta, created_at=s.created_at, updated_at=s.updated_at,
            best=r.get("best"), pareto=r.get("pareto"), feasible=r.get("feasible"),
            summary=r.get("summary", {}), violations=r.get("violations", {}),
            sensitivity=r.get("sensitivity"), base_run=r.get("base_run"),
            error=s.error or None, spec=s.spec, share_url=f"{root}/s/{s.id}",
            members_url=f"{root}/api/v1/studies/{s.id}/members.csv")

    def create(self, spec: StudySpec, base: str | None = None) -> StudyResponse:
        """Check, store and start a study (``POST /api/v1/studies``)."""
        return self.body(self.runner.create(spec), base)

    def get(self, study_id: str, base: str | None = None) -> StudyResponse:
        """A study's body (404 if unknown)."""
        return self.body(self.runner.get(study_id), base)

    def cancel(self, study_id: str, base: str | None = None) -> StudyResponse:
        """Cancel a study; its finished members are kept."""
        return self.body(self.runner.cancel(study_id), base)

    def resume(self, study_id: str, base: str | None = None) -> StudyResponse:
        """Continue an interrupted, cancelled or failed study."""
        return self.body(self.runner.resume(study_id), base)

    def recent(self, limit: int, before: str | None = None,
               base: str | None = None) -> StudyPage:
        """A page of the study listing, newest first."""
        found = self.runner.store.recent(limit + 1, before)
        items = [self.body(s, base) for s in found[:limit]]
        return StudyPage(items=items, next_before=items[-1].id if len(found) > limit else None)

    def members_csv(self, study_id: str, rows_per_chunk: int = 1000) -> Iterator[str]:
        """The member table as CSV: index, trial, status, reason, every path, every metric.

        Numbers are written with ``repr`` precision (they parse back exactly), flags as
        true / false, a missing value as an empty cell.
        """
        stored = self.runner.get(study_id)  # 404 before any text is made
        spec = stored.spec
        paths = [p["path"] for p in spec.get("parameters", [])] + [
            u["path"] for u in spec.get("uncertain", [])]
        names = [m.name for m in scalar_metrics()]
        return _csv(self.runner.store.members(study_id), paths, names, rows_per_chunk)

    def events(self, study_id: str, interval_s: float = 0.5) -> AsyncIterator[str]:
        """Server-sent events: a ``progress`` event on every change, then ``end``.

        Raises:
            StudyNotFoundError: at once (before the stream starts) for an unknown id.
        """
        self.runner.get(study_id)
        return self._events(study_id, interval_s)

    async def _events(self, study_id: str, interval_s: float) -> AsyncIterator[str]:
        last = None
        while True:
            s = await asyncio.to_thread(self.runner.get, study_id)
            data = {"status": s.status, "done": s.done, "total": s.total, "failed": s.failed,
                    "elapsed_s": s.elapsed_s}
            if data != last:
                yield f"event: progress\ndata: {json.dumps(data)}\n\n"
                last = data
            if s.status in FINAL:
                yield f"event: end\ndata: {json.dumps({'status': s.status})}\n\n"
                return
            await asyncio.sleep(interval_s)


def _with_links(result: dict[str, Any], root: str) -> dict[str, Any]:
    """The study's result with its chosen runs' links made for ``root``."""
    out = dict(result)
    for key in ("best", "base_run"):
        if isinstance(out.get(key), dict) and "run_id" in out[key]:
            out[key] = {**out[key], "share_url": f"{root}/r/{out[key]['run_id']}"}
    if isinstance(out.get("pareto"), list):
        out["pareto"] = [{**c, "share_url": f"{root}/r/{c['run_id']}"} if "run_id" in c else c
                         for c in out["pareto"]]
    return out


def _csv(rows: Iterator[dict[str, Any]], paths: list[str], names: list[str],
         rows_per_chunk: int) -> Iterator[str]:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\r\n")
    writer.writerow(["index", "trial", "status", "reason", *paths, *names])
    n = 0
    for r in rows:
        m = r["metrics"]
        writer.writerow([r["index"], csv_cell(r["trial"]), r["status"], csv_cell(r["reason"]),
                         *(csv_cell(v) for v in r["values"]), *(csv_cell(m.get(k)) for k in names)])
        n += 1
        if n % rows_per_chunk == 0:
            yield buffer.getvalue()
            buffer.seek(0)
            buffer.truncate()
    yield buffer.getvalue()

