"""Global sensitivity of a robustness study: SRC (the core's) and SALib's RBD-FAST.

RBD-FAST (Tarantola et al. 2006; Tissot and Prieur 2012) estimates first-order Sobol
indices from any sample, here the study's own Latin hypercube of the uncertain parameters,
so no extra members are run. Each metric gets ``{"r2", "src", "s1", "s1_conf",
"ranking"}``: the ranking orders the parameters by S1 (by |SRC| when S1 cannot be
estimated, e.g. fewer members than RBD-FAST needs).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from kdmr_core.study.stats import numeric_metrics, regression_sensitivity

#: Fewest members for which RBD-FAST is attempted (its harmonic count M = 10 needs more).
RBD_FAST_MIN_MEMBERS = 64


def sensitivity(rows: Sequence[dict[str, Any]], paths: Sequence[str],
                bounds: Sequence[tuple[float, float]], seed: int) -> dict[str, dict[str, Any]]:
    """Per numeric metric that varies: SRC and RBD-FAST S1 of each uncertain path."""
    from SALib.analyze import rbd_fast

    problem = {"num_vars": len(paths), "names": list(paths), "bounds": [list(b) for b in bounds]}
    out: dict[str, dict[str, Any]] = {}
    for name in numeric_metrics():
        pairs = [(r["values"], r["metrics"][name]) for r in rows
                 if r["status"] != "failed" and isinstance(r["metrics"].get(name), int | float)
                 and not isinstance(r["metrics"].get(name), bool)]
        if len(pairs) < len(paths) + 2:
            continue
        x = np.array([p[0] for p in pairs], dtype=float)
        y = np.array([p[1] for p in pairs], dtype=float)
        found = regression_sensitivity(x, y, paths)
        if found is None:
            continue
        if len(pairs) >= RBD_FAST_MIN_MEMBERS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                s = rbd_fast.analyze(problem, x, y, seed=seed)
            s1 = [float(v) for v in s["S1"]]
            if all(np.isfinite(s1)):
                found["s1"] = dict(zip(paths, s1, strict=True))
                found["s1_conf"] = dict(zip(paths, (float(v) for v in s["S1_conf"]),
                                            strict=True))
                found["ranking"] = [paths[j] for j in np.argsort(-np.array(s1))]
        out[name] = found
    return out
