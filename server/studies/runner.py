"""Runs studies: one thread a study, members on the cluster, members and progress in the store.

A study goes ``queued`` -> ``running`` -> ``done`` (or ``cancelled``, ``failed``); a server
that stops while it runs leaves it ``interrupted`` (a clean stop says so at once, a killed
server's next start does, :meth:`StudyStore.interrupt_all`). ``resume`` continues an
interrupted, cancelled or failed study from its stored members: a sweep or robustness study
runs the members it has not stored (their values are a function of the seed), a tune
rebuilds its optimizer from its complete trials (:mod:`server.studies.tuner`). A study is
reported ``done`` only after every member is stored and its result (best runs stored as
full runs, summary) is written.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from kdmr_core.study.designs import member_values
from kdmr_core.study.members import MemberTask
from kdmr_core.study.spec import MEMBERS_MAX_DEFAULT, StudyPlan, StudySpec, plan
from server.store.studies import FINAL, StoredStudy, StudyNotFoundError, StudyStore
from server.studies.batches import BATCH_PERIOD_S, Pace
from server.studies.cluster import Cluster, ClusterUnavailableError
from server.studies.execute import Control, StudyStoppedError, evaluate
from server.studies.results import study_result
from server.studies.trials import candidates
from server.studies.tuner import tune

log = logging.getLogger(__name__)

#: Finished members are written together, when a batch arrives FLUSH_S seconds or more after
#: the last write or FLUSH_ROWS rows are waiting (each durable commit costs an
#: fsync): a watching Study tab sees them at least twice a second (batches come every
#: ~BATCH_PERIOD_S), a server killed mid-study keeps every member written and re-runs at
#: most ~0.5 s of finished ones on resume.
FLUSH_S, FLUSH_ROWS = BATCH_PERIOD_S, 2000
#: Stores a member's run as a full run: request -> (run id, share url, flat metrics).
RecordRun = Callable[[dict[str, Any]], tuple[str, str, dict[str, Any]]]


class StudyRunner:
    """Starts, cancels, resumes and stops studies (see the module docstring).

    Args:
        store: where studies and members are kept.
        cluster: the Dask cluster members run on.
        record_run: stores a chosen member as a full run (the service's create_run).
        members_max: most members one study may have.
    """

    def __init__(self, store: StudyStore, cluster: Cluster, record_run: RecordRun,
                 members_max: int = MEMBERS_MAX_DEFAULT) -> None:
        self.store = store
        self.cluster = cluster
        self.record_run = record_run
        self.members_max = members_max
        self._lock = threading.Lock()
        self._jobs: dict[str, tuple[Control, threading.Thread]] = {}
        self._shutdown = threading.Event()

    def get(self, study_id: str) -> StoredStudy:
        """The stored study ``study_id`` (StudyNotFoundError if none)."""
        found = self.store.get(study_id)
        if found is not None:
            return found
        raise StudyNotFoundError(study_id)

    def create(self, spec: StudySpec) -> StoredStudy:
        """Check ``spec``, store the study and start it.

        Raises:
            ParameterError: the spec is bad (naming the field).
            ClusterUnavailableError: the cluster cannot be reached (nothing is stored).
            StoreError: the store cannot be written.
        """
        checked = plan(spec, self.members_max)
        self.store.database.check_writable()
        self.cluster.client()
        stored = self.store.create(spec.kind, spec.model_dump(mode="json"), checked.members)
        self._start(stored.id, checked, 0.0)
        return stored

    def resume(self, study_id: str) -> StoredStudy:
        """Continue a stopped study (a done or running one is returned as it is)."""
        stored = self.get(study_id)
        with self._lock:
            if study_id in self._jobs or stored.status not in FINAL or stored.status == "done":
                return stored
        checked = plan(StudySpec.model_validate(stored.spec), self.members_max)
        self.cluster.client()
        self.store.update(study_id, status="queued", error="")
        self._start(study_id, checked, stored.elapsed_s)
        return self.get(study_id)

    def cancel(self, study_id: str) -> StoredStudy:
        """Stop a queued or running study; it ends ``cancelled`` with its members kept."""
        stored = self.get(study_id)
        with self._lock:
            job = self._jobs.get(study_id)
        if job is not None:
            job[0].cancel.set()
            job[1].join(timeout=30)
        elif stored.status in ("queued", "running"):  # no thread runs it (another server's)
            self.store.update(study_id, status="cancelled")
        return self.get(study_id)

    def shutdown(self, timeout_s: float = 30.0) -> None:
        """Stop every running study (``interrupted``) and wait for their threads."""
        self._shutdown.set()
        with self._lock:
            jobs = list(self._jobs.values())
        for control, _ in jobs:
            control.shutdown.set()
        for _, thread in jobs:
            thread.join(timeout=timeout_s)

    def wait(self, study_id: str, timeout_s: float | None = None) -> StoredStudy:
        """Block until the study's thread ends (the CLI), then return the study."""
        with self._lock:
            job = self._jobs.get(study_id)
        if job is not None:
            job[1].join(timeout=timeout_s)
        return self.get(study_id)

    def _start(self, study_id: str, checked: StudyPlan, elapsed0: float) -> None:
        control = Control(threading.Event(), self._shutdown)
        thread = threading.Thread(target=self._run, args=(study_id, checked, control, elapsed0),
                                  name=f"study-{study_id}", daemon=True)
        with self._lock:
            self._jobs[study_id] = (control, thread)
        thread.start()

    def _run(self, study_id: str, checked: StudyPlan, control: Control,
             elapsed0: float) -> None:
        t0 = time.monotonic()

        def elapsed() -> float:
            return elapsed0 + time.monotonic() - t0

        try:
            self.store.update(study_id, status="running")
            if checked.spec.kind == "tune":
                self._tune(study_id, checked, control, elapsed)
            else:
                self._members(study_id, checked, control, elapsed)
            result = study_result(checked, lambda: self.store.members(study_id),
                                  self._record)
            self.store.update(study_id, status="done", elapsed_s=elapsed(), result=result)
        except StudyStoppedError:
            status = "cancelled" if control.cancel.is_set() else "interrupted"
            self.store.update(study_id, status=status, elapsed_s=elapsed())
        except ClusterUnavailableError as exc:
            self.store.update(study_id, status="interrupted", elapsed_s=elapsed(),
                              error=str(exc))
        except Exception as exc:  # a bug or a store failure: the study says so
            log.exception("study %s failed", study_id)
            try:
                self.store.update(study_id, status="failed", elapsed_s=elapsed(),
                                  error=f"{type(exc).__name__}: {exc}")
            except Exception:  # the store itself is gone: the next start marks it
                log.exception("study %s: cannot record the failure", study_id)
        finally:
            with self._lock:
                self._jobs.pop(study_id, None)

    def _record(self, request: dict[str, Any]) -> tuple[str, str, dict[str, Any]]:
        return self.record_run(request)

    def _batches(self, study_id: str, checked: StudyPlan, tasks: list[MemberTask],
                 control: Control, elapsed: Callable[[], float],
                 pace: Pace | None = None) -> list[dict[str, Any]]:
        """Run ``tasks``; store their rows as they come, grouped (see FLUSH_S).

        ``pace``: the study's, kept from round to round (a tune); None, a new one.
        """
        out: list[dict[str, Any]] = []
        keep = checked.spec.kind == "tune"
        pending: list[dict[str, Any]] = []
        last = time.monotonic()

        def flush() -> None:
            nonlocal last
            if pending:
                self.store.add_members(study_id, pending, elapsed())
                pending.clear()
            last = time.monotonic()

        try:
            for rows in evaluate(self.cluster, checked, tasks, control, pace):
                pending.extend(rows)
                if keep:
                    out.extend(rows)
                if len(pending) >= FLUSH_ROWS or time.monotonic() - last >= FLUSH_S:
                    flush()
        except BaseException:
            with contextlib.suppress(Exception):  # keep what finished; the cause is raised
                flush()
            raise
        flush()
        return out

    def _members(self, study_id: str, checked: StudyPlan, control: Control,
                 elapsed: Callable[[], float]) -> None:
        values = member_values(checked)
        stored = self.store.member_indices(study_id)
        sweep = checked.spec.kind == "sweep"
        tasks: list[MemberTask] = [(i, i if sweep else None, tuple(float(x) for x in values[i]))
                                   for i in range(checked.members) if i not in stored]
        self._batches(study_id, checked, tasks, control, elapsed)
        missing = checked.members - len(self.store.member_indices(study_id))
        if missing:  # never reported done when it is not
            raise RuntimeError(f"{missing} of {checked.members} members were not stored")

    def _tune(self, study_id: str, checked: StudyPlan, control: Control,
              elapsed: Callable[[], float]) -> None:
        found = list(candidates(checked, self.store.members(study_id)))
        complete = 0
        while complete < len(found) and found[complete].trial == complete:
            complete += 1
        stale = [i for i in self.store.member_indices(study_id)
                 if i >= complete * checked.draws]
        if stale:  # members of trials that did not finish (or follow one that did not)
            self.store.delete_members(study_id, stale)
        pace = Pace()  # one for the study's rounds
        tune(checked, found[:complete],
             lambda tasks: self._batches(study_id, checked, tasks, control, elapsed, pace),
             lambda _: None)

