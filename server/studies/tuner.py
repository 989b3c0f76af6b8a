"""Constrained auto-tuning with optuna, as batched ask / tell on the cluster.

The sampler is optuna's TPE (``Trial.set_constraint`` for the constraints, ``constant_liar`` for
the trials of one batch that run at once; multi-objective when the objective is a list, and
then ``best_trials`` is the Pareto front). Each batch of ``spec.batch`` trials is asked,
evaluated in parallel on the cluster (each trial under its robust draws), and told in trial
order, so a seeded study reproduces exactly. Resuming rebuilds the optuna study from the
stored members (``add_trial`` of each complete trial) and asks on; the continuation is as
good, though not the same sequence an uninterrupted run would have asked.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from kdmr_core.study.designs import robust_draws
from kdmr_core.study.members import MemberTask
from kdmr_core.study.spec import StudyPlan
from server.studies.trials import Candidate, candidate


def make_study(plan: StudyPlan) -> Any:
    """An in-memory optuna study with the spec's directions and a seeded TPE sampler."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(
        seed=plan.spec.seed, constant_liar=True, multivariate=True,
        n_startup_trials=min(10, max(1, plan.trials // 5)))
    return optuna.create_study(directions=[o.goal for o in plan.objectives], sampler=sampler)


def distributions(plan: StudyPlan) -> dict[str, Any]:
    """Optuna's search space: one float distribution per design path."""
    from optuna.distributions import FloatDistribution

    return {p.path: FloatDistribution(p.low, p.high, log=p.scale == "log")
            for p, _ in plan.parameters}


def tell(study: Any, trial: Any, found: Candidate) -> None:
    """Tell optuna a candidate: complete with its violations, or failed with its reason."""
    import optuna

    if found.failed or any(v is None for v in found.objectives):
        trial.set_user_attr("reason", found.reason or "an objective is missing")
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return
    for k, v in enumerate(found.violations):
        trial.set_constraint(f"c{k}", float(v))
    study.tell(trial, [float(v) for v in found.objectives if v is not None])


def replay(study: Any, plan: StudyPlan, found: Sequence[Candidate]) -> None:
    """Add stored candidates to a fresh study (resume)."""
    import optuna

    space = distributions(plan)
    for c in found:
        ok = not c.failed and all(v is not None for v in c.objectives)
        study.add_trial(optuna.trial.create_trial(
            params=c.parameters, distributions=space,
            values=[float(v) for v in c.objectives if v is not None] if ok else None,
            state=optuna.trial.TrialState.COMPLETE if ok else optuna.trial.TrialState.FAIL,
            constraints={f"c{k}": float(v) for k, v in enumerate(c.violations)} if ok else None))


def tune(plan: StudyPlan, done: Sequence[Candidate],
         run_batch: Callable[[list[MemberTask]], list[dict[str, Any]]],
         on_candidate: Callable[[Candidate], None]) -> None:
    """Ask, evaluate and tell until the study has ``plan.trials`` trials.

    Args:
        plan: the tune's plan.
        done: candidates already stored (a resume), in trial order.
        run_batch: evaluates member tasks (on the cluster), returns every row.
        on_candidate: called with each newly told candidate.
    """
    study = make_study(plan)
    replay(study, plan, done)
    space = distributions(plan)
    draws = robust_draws(plan)
    names = [p.path for p, _ in plan.parameters]
    n = len(done)
    while n < plan.trials:
        asked = [study.ask(space) for _ in range(min(plan.spec.batch, plan.trials - n))]
        tasks: list[MemberTask] = []
        for trial in asked:
            design = tuple(float(trial.params[name]) for name in names)
            for r, draw in enumerate(draws):
                tasks.append((trial.number * len(draws) + r, trial.number,
                              design + tuple(float(x) for x in np.atleast_1d(draw))))
        rows = sorted(run_batch(tasks), key=lambda row: row["index"])
        for i, trial in enumerate(asked):
            found = candidate(plan, trial.number, rows[i * len(draws):(i + 1) * len(draws)])
            tell(study, trial, found)
            on_candidate(found)
        n += len(asked)
