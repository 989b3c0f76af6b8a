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

from kdmr_core.study.stats import MemberColumns, member_columns, regressions_of
from server.studies.rbd_fast import RbdFast

#: Fewest members for which RBD-FAST is attempted (its harmonic count M = 10 needs more).
RBD_FAST_MIN_MEMBERS = 64


def sensitivity(rows: Sequence[dict[str, Any]], paths: Sequence[str],
                bounds: Sequence[tuple[float, float]], seed: int) -> dict[str, dict[str, Any]]:
    """Per numeric metric that varies: SRC and RBD-FAST S1 of each uncertain path.

    ``bounds`` are the parameters' ranges (SALib's problem; its RBD-FAST does not read them).
    """
    del bounds  # part of SALib's problem definition; RBD-FAST works on the sample itself
    return sensitivity_of(member_columns(rows, len(paths), None), paths, seed)


def sensitivity_of(columns: MemberColumns, paths: Sequence[str], seed: int,
                   estimators: dict[bytes, RbdFast] | None = None) -> dict[str, dict[str, Any]]:
    """:func:`sensitivity` of the members' :class:`MemberColumns`.

    RBD-FAST is SALib's, batched (:class:`server.studies.rbd_fast.RbdFast`: the same
    numbers), its resampling and sort orders shared by every metric with the same members,
    and through ``estimators`` (by member set) by the passes over other metrics of the same
    members: a 100,000-member study's set-up is ~1 s.
    """
    estimators = {} if estimators is None else estimators
    out: dict[str, dict[str, Any]] = {}
    groups: dict[bytes, tuple[np.ndarray, list[tuple[str, np.ndarray]]]] = {}
    for name, keep, x, y, found in regressions_of(columns.table, columns.values, paths,
                                                  columns.names):
        out[name] = found
        if len(keep) >= RBD_FAST_MIN_MEMBERS:  # grouped by member set: one pass per group
            key = keep.astype(np.int64).tobytes()
            groups.setdefault(key, (x, []))[1].append((name, y))
    for key, (x, metrics) in groups.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            estimator = estimators.get(key)
            if estimator is None:
                estimator = estimators[key] = RbdFast(x, seed)
            s1s, confs = estimator.analyze_many(np.stack([y for _, y in metrics]))
        for (name, _), s1, s1_conf in zip(metrics, s1s, confs, strict=True):
            if all(np.isfinite(s1)) and all(np.isfinite(s1_conf)):  # never NaN in a result
                found = out[name]
                found["s1"] = dict(zip(paths, s1, strict=True))
                found["s1_conf"] = dict(zip(paths, s1_conf, strict=True))
                found["ranking"] = [paths[j] for j in np.argsort(-np.array(s1))]
    return out  # in the columns' order
