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
from kdmr_core.study.spec import StudyPlan, truncation
from kdmr_core.study.stats import summarize, violations
from server.studies.sensitivity import sensitivity
from server.studies.trials import Candidate, best, candidates, pareto

#: Largest member table whose statistics are computed (they hold it in memory).
SUMMARY_MEMBERS_MAX = 20_000

Record = Callable[[dict[str, Any]], tuple[str, str, dict[str, Any]]]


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
                 record: Record) -> dict[str, Any]:
    """The result of a study whose members are all stored (``members()`` streams them)."""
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
    if checked.members <= SUMMARY_MEMBERS_MAX:
        rows = list(members())
        result["summary"] = summarize(rows)
        result["violations"] = violations(rows, spec.constraints)
        if spec.kind == "robustness":
            if spec.constraints:
                result["feasible"] = sum(
                    r["status"] != "failed" and all(c.met(r["metrics"])
                                                    for c in spec.constraints) for r in rows)
            bounds = [truncation(u, fp) for u, fp in checked.uncertain]
            result["sensitivity"] = sensitivity(rows, [u.path for u, _ in checked.uncertain],
                                                bounds, spec.seed)
            run_id, share_url, _ = record(checked.base_request)
            result["base_run"] = {"run_id": run_id, "share_url": share_url}
    return result
