"""A study's candidates from its member table: reduced objectives, violations, feasibility.

A candidate (a trial) is one design: a sweep's member, or a tune's trial with its robust
draws (members ``trial * draws .. + draws - 1``). Its objective values reduce its draws
(``robust.reduce``: the worst, or the mean); its constraint violations are always the
worst draw's (a candidate is feasible when every draw meets every constraint). The Pareto
front is optuna's (``Study.best_trials`` of an in-memory study holding the feasible
candidates), so it is not hand-written here.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from kdmr_core.study.goals import reduce_values
from kdmr_core.study.spec import StudyPlan


@dataclass(frozen=True)
class Candidate:
    """One design and how it did.

    Attributes:
        trial: its number (a sweep member's index).
        parameters: design path -> value.
        objectives: reduced objective values (None: a draw failed or had none).
        violations: the worst violation of each constraint (<= 0: met).
        failed: a draw failed (a refused run).
        reason: the first failed draw's reason.
    """

    trial: int
    parameters: dict[str, float]
    objectives: tuple[float | None, ...]
    violations: tuple[float, ...]
    failed: bool
    reason: str | None

    @property
    def feasible(self) -> bool:
        """Ran, has every objective value, meets every constraint in every draw."""
        return (not self.failed and all(v is not None for v in self.objectives)
                and all(v <= 0 for v in self.violations))


def candidate(plan: StudyPlan, trial: int, draws: Sequence[dict[str, Any]]) -> Candidate:
    """The candidate of one trial's member rows."""
    spec = plan.spec
    how = spec.robust.reduce if spec.robust else "worst"
    names = [p.path for p, _ in plan.parameters]
    params = {n: float(v) for n, v in zip(names, draws[0]["values"][:len(names)], strict=True)}
    failed = [d for d in draws if d["status"] == "failed"]
    objectives = tuple(
        reduce_values([None if d["status"] == "failed" else o.value(d["metrics"])
                       for d in draws], o.goal, how)
        for o in plan.objectives)
    violations = tuple(max(c.violation(d["metrics"]) if d["status"] != "failed" else 1e9
                           for d in draws) for c in spec.constraints)
    return Candidate(trial, params, objectives, violations, bool(failed),
                     failed[0]["reason"] if failed else None)


def candidates(plan: StudyPlan, rows: Iterable[dict[str, Any]]) -> Iterator[Candidate]:
    """Candidates of a member stream in index order (complete trials only)."""
    draws = plan.draws
    group: list[dict[str, Any]] = []
    for row in rows:
        trial = row["index"] // draws
        if group and group[0]["index"] // draws != trial:
            if len(group) == draws:
                yield candidate(plan, group[0]["index"] // draws, group)
            group = []
        group.append(row)
    if len(group) == draws:
        yield candidate(plan, group[0]["index"] // draws, group)


def best(plan: StudyPlan, found: Iterable[Candidate]) -> Candidate | None:
    """The feasible candidate with the best (single) objective; ties: the lowest trial."""
    objective = plan.objectives[0]
    sign = 1.0 if objective.goal == "minimize" else -1.0
    winner: Candidate | None = None
    for c in found:
        if c.feasible and (winner is None or sign * c.objectives[0] < sign * winner.objectives[0]):  # type: ignore[operator]
            winner = c
    return winner


def pareto(plan: StudyPlan, found: Iterable[Candidate]) -> list[Candidate]:
    """The feasible candidates no other feasible one dominates (optuna's best_trials)."""
    import optuna

    feasible = [c for c in found if c.feasible]
    if not feasible:
        return []
    study = optuna.create_study(directions=[o.goal for o in plan.objectives])
    for c in feasible:
        values = [float(v) for v in c.objectives if v is not None]
        study.add_trial(optuna.trial.create_trial(values=values, user_attrs={"trial": c.trial}))
    keep = {t.user_attrs["trial"] for t in study.best_trials}
    return [c for c in feasible if c.trial in keep]
