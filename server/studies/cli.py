"""``kdmr study study.yaml``: run a study with a live progress bar, then print the answer.

The same runner as the server (:class:`~server.studies.runner.StudyRunner`) on the same
store (``--data-dir``), so the best run's share link works once a server runs on that
store. Exit status: 0 when the study finished with a feasible answer (a robustness study:
when it finished), 1 when no member met the constraints (or it did not finish), 2 on a bad
spec.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from server.studies.service import StudyService

#: Exit statuses.
EXIT_FEASIBLE, EXIT_INFEASIBLE, EXIT_BAD_SPEC = 0, 1, 2


def _progress(service: StudyService, study_id: str) -> Any:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    runner = service.runner
    with Progress("[progress.description]{task.description}", BarColumn(),
                  MofNCompleteColumn(), TimeRemainingColumn(), transient=False) as bar:
        stored = runner.get(study_id)
        task = bar.add_task(f"{stored.kind} {study_id}", total=stored.total)
        try:
            while True:
                stored = runner.get(study_id)
                bar.update(task, completed=stored.done)
                if stored.status in ("done", "cancelled", "failed", "interrupted"):
                    return stored
                time.sleep(0.2)
        except KeyboardInterrupt:
            runner.cancel(study_id)
            return runner.get(study_id)


def _print_answer(body: Any) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    chosen = [body.best] if body.best else (body.pareto or [])
    for c in chosen:
        table = Table(title=f"run {c['run_id']}")
        table.add_column("parameter / metric")
        table.add_column("value", justify="right")
        for k, v in c["parameters"].items():
            table.add_row(k, repr(v))
        names = [o["metric"] for o in _list(body.spec.get("objective"))] + [
            x["metric"] for x in body.spec.get("constraints", [])]
        for k in dict.fromkeys(names):
            table.add_row(k, str(c["metrics"].get(k)))
        console.print(table)
        print(f"run {c['run_id']}  {c['share_url']}")  # whole on one line, to copy
    if body.kind == "robustness" and body.summary:
        if not sys.stdout.isatty():  # a file or a pipe: wide enough for whole names
            longest = max(len(k) for k in body.summary)
            console = Console(width=max(console.width, longest + 5 * 13 + 4))
        table = Table(title=f"robustness · gains {body.spec.get('gains', 'nominal')}")
        table.add_column("metric", overflow="fold")  # whole names, wrapped if need be
        for col in ("mean", "p5", "p50", "p95", "worst"):
            table.add_column(col, justify="right")
        for k, v in body.summary.items():
            if v.get("count"):
                table.add_row(k, *(f"{v[c]:.4g}" for c in ("mean", "p5", "p50", "p95", "worst")))
        console.print(table)
        for k, p in body.violations.items():
            console.print(f"P({k}) = {p:.3f}")
    print(f"study {body.id}: {body.status}, {body.progress.done}/{body.progress.total} "
          f"members, {body.elapsed_s:.1f} s  {body.share_url}")


def _list(objective: Any) -> list[dict[str, Any]]:
    if objective is None:
        return []
    return objective if isinstance(objective, list) else [objective]


def run_study(service: StudyService, spec_path: Path, output: Path | None,
              where: str | None = None) -> int:
    """Run the study in ``spec_path`` to its end; print it; return the exit status.

    ``where`` is printed under the answer: where its links open (None when they name the
    store's public address).
    """
    from kdmr_core.errors import ParameterError
    from kdmr_core.study.spec import StudySpec
    from server.scenario_files import read_document
    from server.studies.cluster import ClusterUnavailableError

    try:
        spec = read_document(spec_path, StudySpec)
        created = service.create(spec)
    except ParameterError as exc:
        print(f"kdmr study: {exc}", file=sys.stderr)
        return EXIT_BAD_SPEC
    except ClusterUnavailableError as exc:
        print(f"kdmr study: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    _progress(service, created.id)
    service.runner.wait(created.id)
    body = service.get(created.id)
    if output is not None:
        with output.open("w", newline="", encoding="utf-8") as f:
            for chunk in service.members_csv(created.id):
                f.write(chunk)
    _print_answer(body)
    if where:
        print(where)
    if body.status != "done":
        print(f"kdmr study: the study ended {body.status}"
              + (f": {body.error}" if body.error else ""), file=sys.stderr)
        return EXIT_INFEASIBLE
    if body.kind == "robustness" or body.best or body.pareto:
        return EXIT_FEASIBLE
    if body.spec.get("objective") is None:
        return EXIT_FEASIBLE
    print("kdmr study: no member meets the constraints", file=sys.stderr)
    return EXIT_INFEASIBLE
