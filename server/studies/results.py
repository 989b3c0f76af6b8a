"""A finished study's answer: its chosen designs (stored as full runs) and its statistics.

* ``best`` / ``pareto``: each chosen design is stored as a full run (with its share link)
  of the base scenario with the design values; a robust tune's is its nominal run (the base's
  own uncertain values), beside the reduced (worst or mean) values over its draws.
* ``summary``: per numeric metric mean, p5, p50, p95, worst over the members
  (:func:`kdmr_core.study.stats.summarize`); ``violations``: the probability of each
  violation; a robustness study adds ``sensitivity`` and stores its base design as a run.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from kdmr_core.study.members import member_request
from kdmr_core.study.spec import StudyPlan
from kdmr_core.study.stats import ViolationCounts, member_columns, numeric_metrics, summary_of
from server.studies.rbd_fast import RbdFast
from server.studies.sensitivity import sensitivity_of
from server.studies.trials import Candidate, best, candidates, pareto

Record = Callable[[dict[str, Any]], tuple[str, str, dict[str, Any]]]

#: Most bytes of the metric table one pass over the stored members holds (below glibc's
#: mmap threshold as ``kdmr serve`` sets it, so each pass reuses the last one's memory): a
#: large study's statistics are computed over groups of metrics, a pass each. A
#: 1,000-member study is one pass; 100,000 members are five (~55 MB in one table otherwise,
#: which lifted a 100,000-member sweep's server RSS past 500 MB).
TABLE_BYTES_MAX = 12 * 2**20


def _chosen(checked: StudyPlan, c: Candidate, record: Record) -> dict[str, Any]:
    names = [p.path for p, _ in checked.parameters]
    request = member_request(checked.base_request, checked.base, names,
                             [c.parameters[n] for n in names])
    run_id, share_url, metrics = record(request)
    out: dict[str, Any] = {"trial": c.trial, "run_id": run_id, "share_url": share_url,
                           "parameters": c.parameters, "metrics": metrics,
                           "objectives": {o.metric: v for o, v in
                                          zip(checked.objectives, c.objectives, strict=True)}}
    if checked.draws > 1:
        out["robust"] = {"draws": checked.draws,
                         "reduce": checked.spec.robust.reduce if checked.spec.robust else None,
                         "violations": {k.label: v for k, v in
                                        zip(checked.spec.constraints, c.violations,
                                            strict=True)}}
    return out


def study_result(checked: StudyPlan, members: Callable[[], Iterable[dict[str, Any]]],
                 record: Record, table_bytes_max: int = TABLE_BYTES_MAX) -> dict[str, Any]:
    """The result of a study whose members are all stored (``members()`` streams them).

    Its statistics come from passes over the members, each over as many metrics as fit in
    ``table_bytes_max``. The passes change no summary, violation or SRC number, and RBD-FAST's
    only by rounding (its draws depend on the seed and the sample alone, but a matrix
    product of more metrics may round differently); a seeded study makes the same passes,
    so it reproduces exactly.
    """
    spec = checked.spec
    result: dict[str, Any] = {"best": None, "pareto": None, "feasible": None,
                              "summary": {}, "violations": {}}
    if checked.objectives:
        found = list(candidates(checked, members()))
        result["feasible"] = sum(c.feasible for c in found)
        if len(checked.objectives) == 1:
            winner = best(checked, found)
            result["best"] = _chosen(checked, winner, record) if winner else None
        else:
            result["pareto"] = [_chosen(checked, c, record) for c in pareto(checked, found)]
    names = numeric_metrics()
    per_pass = max(1, table_bytes_max // (8 * max(1, checked.members)))
    counts: ViolationCounts | None = None
    summary: dict[str, Any] = {}
    sensitivity: dict[str, Any] = {}
    estimators: dict[bytes, RbdFast] = {}  # RBD-FAST's set-up, shared by the passes
    for start in range(0, len(names), per_pass):
        columns = member_columns(members(), len(checked.paths),
                                 spec.constraints if start == 0 else None,
                                 names[start:start + per_pass], capacity=checked.members)
        counts = counts or columns.violations  # the first pass counts them
        summary.update(summary_of(columns.table, columns.names))
        if spec.kind == "robustness":
            sensitivity.update(sensitivity_of(columns, [u.path for u, _ in checked.uncertain],
                                              spec.seed, estimators))
        del columns  # before the next pass's table
    result["summary"] = summary
    result["violations"] = counts.fractions() if counts is not None else {}
    if spec.kind == "robustness":
        if spec.constraints and counts is not None:
            result["feasible"] = counts.feasible
        result["sensitivity"] = sensitivity
        run_id, share_url, _ = record(checked.base_request)
        result["base_run"] = {"run_id": run_id, "share_url": share_url}
    return result
