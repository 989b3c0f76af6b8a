"""The members' parameter values: full grids, space-filling designs, uncertainty draws.

Every design is a function of the spec and its seed only, so a study reproduces exactly and
a resumed one recomputes the values of the members it has not run yet. Space-filling
designs and Latin hypercubes are scipy.stats.qmc's; distributions are scipy.stats' (a
truncated normal through ``truncnorm``), applied to uniform points by their inverse CDF.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import qmc, truncnorm, uniform

from kdmr_core.study.spec import DesignParameter, StudyPlan, UncertainParameter, truncation


def unit_points(n: int, d: int, design: str, seed: int) -> np.ndarray:
    """``n`` points in [0, 1)^d: scrambled Sobol, Latin hypercube or plain random."""
    if design == "sobol":
        sampler: qmc.QMCEngine = qmc.Sobol(d, scramble=True, seed=seed)
        # Sobol's balance needs a power of two; take the first n of the next one
        m = max(0, int(np.ceil(np.log2(max(n, 1)))))
        return sampler.random_base2(m)[:n]
    if design == "lhs":
        return qmc.LatinHypercube(d, seed=seed).random(n)
    return np.random.default_rng(seed).random((n, d))


def scale_design(unit: np.ndarray, parameters: Sequence[DesignParameter]) -> np.ndarray:
    """Map unit points onto each parameter's range (linear, or uniform in log10)."""
    out = np.empty_like(unit)
    for j, p in enumerate(parameters):
        if p.scale == "log":
            lo, hi = np.log10(p.low), np.log10(p.high)
            out[:, j] = 10.0 ** (lo + unit[:, j] * (hi - lo))
        else:
            out[:, j] = p.low + unit[:, j] * (p.high - p.low)
    return out


def grid_points(parameters: Sequence[DesignParameter], counts: Sequence[int]) -> np.ndarray:
    """The full grid: ``counts[j]`` evenly spaced values of each parameter.

    Log-scaled parameters are spaced geometrically; the last parameter varies fastest.
    """
    axes = []
    for p, n in zip(parameters, counts, strict=True):
        if n == 1:
            axes.append(np.array([p.low]))
        elif p.scale == "log":
            axes.append(np.geomspace(p.low, p.high, n))
        else:
            axes.append(np.linspace(p.low, p.high, n))
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def draw_uncertain(plan: StudyPlan, n: int, seed: int) -> np.ndarray:
    """``n`` draws (n, k) of the uncertain parameters.

    A Latin hypercube through each distribution's inverse CDF (uniform, or normal truncated
    to [low, high]).
    """
    unit = unit_points(n, len(plan.uncertain), "lhs", seed)
    out = np.empty_like(unit)
    for j, (u, fp) in enumerate(plan.uncertain):
        out[:, j] = _ppf(u, *truncation(u, fp), unit[:, j])
    return out


def _ppf(u: UncertainParameter, low: float, high: float, q: np.ndarray) -> np.ndarray:
    if u.dist == "uniform":
        return np.asarray(uniform(loc=low, scale=high - low).ppf(q))
    assert u.mean is not None and u.sd is not None
    a, b = (low - u.mean) / u.sd, (high - u.mean) / u.sd
    return np.clip(truncnorm(a, b, loc=u.mean, scale=u.sd).ppf(q), low, high)


def design_values(plan: StudyPlan) -> np.ndarray:
    """The design points of a sweep (members, d) from its grid or its space-filling design."""
    spec = plan.spec
    params = [p for p, _ in plan.parameters]
    if spec.grid is not None:
        return grid_points(params, spec.grid)
    return scale_design(unit_points(plan.trials, len(params), spec.design, spec.seed), params)


def member_values(plan: StudyPlan) -> np.ndarray:
    """Every member's values (members, paths) of a sweep or a robustness study, in order.

    A tune's design values come from its optimizer; its draws from :func:`robust_draws`.
    """
    if plan.spec.kind == "sweep":
        return design_values(plan)
    return draw_uncertain(plan, plan.members, plan.spec.seed)


def robust_draws(plan: StudyPlan) -> np.ndarray:
    """The uncertainty draws (draws, k) every candidate of a robust tune is evaluated under.

    The same for all: common random numbers make candidates comparable.
    """
    if not plan.uncertain:
        return np.zeros((1, 0))
    return draw_uncertain(plan, plan.draws, plan.spec.seed + 1)
