"""The batched RBD-FAST equals SALib's estimates, and so does a study's sensitivity table.

Reference: :func:`SALib.analyze.rbd_fast.analyze` (the definition of the indices the study
reports), on inputs with ties (resampling draws repeats anyway), odd and even sizes and
lengths with large prime factors (286 = 2 x 11 x 13), one to three parameters; and the
sensitivity table computed with it metric by metric, as before. To rounding (rtol 1e-12):
scipy's FFT of a batch of rows may round differently from one row's (module docstring).
"""

from __future__ import annotations

import numpy as np
import pytest
from SALib.analyze import rbd_fast

from kdmr_core.study.stats import numeric_metrics, regression_sensitivity
from server.studies.rbd_fast import RbdFast
from server.studies.sensitivity import RBD_FAST_MIN_MEMBERS, sensitivity

RTOL, ATOL = 1e-12, 1e-14


def _close(a: list, b: list) -> bool:
    return np.allclose(a, b, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize(("n", "d", "seed"), [(64, 1, 0), (200, 2, 1), (999, 2, 2),
                                              (1000, 3, 3), (333, 2, 4), (286, 2, 5)])
def test_equals_salib(n: int, d: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, size=(n, d))
    x[::5, 0] = np.round(x[::5, 0], 1)  # ties in the sort
    y = np.sin(3 * x[:, 0]) + 0.5 * x[:, -1] ** 2 + 0.05 * rng.normal(size=n)
    problem = {"num_vars": d, "names": [f"p{i}" for i in range(d)],
               "bounds": [[-1.0, 1.0]] * d}
    ref = rbd_fast.analyze(problem, x, y, seed=11)
    s1, conf = RbdFast(x, 11).analyze(y)
    assert _close(s1, [float(v) for v in ref["S1"]])
    assert _close(conf, [float(v) for v in ref["S1_conf"]])
    many = RbdFast(x, 11).analyze_many(np.stack([y, 2 * y + 1, y**3]))
    for row in (0, 2):
        cube = rbd_fast.analyze(problem, x, y**3, seed=11) if row else ref
        assert _close(many[0][row], [float(v) for v in cube["S1"]])
        assert _close(many[1][row], [float(v) for v in cube["S1_conf"]])


def test_too_few_samples_for_the_harmonics_are_refused() -> None:
    """Ten harmonics of a resample of n // 2 samples must stay below its Nyquist bin: 42
    samples (resamples of 21 > 2 x 10) are the fewest, and there it is still SALib's."""
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="needs more than 41 samples, not 41"):
        RbdFast(rng.uniform(size=(41, 2)), 1)
    x, y = rng.uniform(-1, 1, size=(42, 2)), rng.normal(size=42)
    problem = {"num_vars": 2, "names": ["p0", "p1"], "bounds": [[-1.0, 1.0]] * 2}
    ref = rbd_fast.analyze(problem, x, y, seed=3)
    s1, conf = RbdFast(x, 3).analyze(y)
    assert _close(s1, [float(v) for v in ref["S1"]])
    assert _close(conf, [float(v) for v in ref["S1_conf"]])


def _reference(rows: list, paths: list, bounds: list, seed: int) -> dict:
    """The sensitivity table as computed with SALib directly, metric by metric."""
    problem = {"num_vars": len(paths), "names": list(paths), "bounds": [list(b) for b in bounds]}
    out = {}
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
            s = rbd_fast.analyze(problem, x, y, seed=seed)
            s1 = [float(v) for v in s["S1"]]
            if all(np.isfinite(s1)):
                found["s1"] = dict(zip(paths, s1, strict=True))
                found["s1_conf"] = dict(zip(paths, (float(v) for v in s["S1_conf"]),
                                            strict=True))
                found["ranking"] = [paths[j] for j in np.argsort(-np.array(s1))]
        out[name] = found
    return out


def test_a_study_table_equals_salib_metric_by_metric() -> None:
    """Synthetic member rows (two metrics over two uncertain paths, a few failed members and
    a metric missing from some rows, so two different member sets share the table)."""
    rng = np.random.default_rng(5)
    paths = ["arm.payload_kg", "plant.m_c_kg"]
    names = [n for n in numeric_metrics()][:3]
    rows = []
    for i in range(300):
        values = [float(rng.uniform(0, 10)), float(rng.normal(93, 5))]
        metrics = {names[0]: values[0] * 0.1 + rng.normal() * 0.01,
                   names[1]: np.sin(values[1] / 10) + values[0] ** 2 * 1e-3}
        if i % 7:
            metrics[names[2]] = float(values[1] - 90 + rng.normal())
        rows.append({"values": values, "metrics": metrics,
                     "status": "failed" if i % 31 == 0 else "ok"})
    bounds = [(0.0, 10.0), (70.0, 120.0)]
    got = sensitivity(rows, paths, bounds, 3)
    ref = _reference(rows, paths, bounds, 3)
    assert list(got) == list(ref) and {names[0], names[1], names[2]} <= set(got)
    for name, found in got.items():
        want = ref[name]
        assert found.keys() == want.keys(), name
        assert (found["r2"], found["src"]) == (want["r2"], want["src"])  # the same code
        assert found["ranking"] == want["ranking"]
        for key in ("s1", "s1_conf"):
            assert _close([found[key][p] for p in paths], [want[key][p] for p in paths])
    assert sensitivity(rows, paths, bounds, 3) == got  # deterministic


def test_a_constant_metric_has_no_sensitivity_and_the_table_is_finite() -> None:
    """A metric with the same value for every member (an axis' settling_band) does not vary:
    no SRC and no S1 (the regression's std of equal values rounds to ~1e-18, not 0, and the
    bootstrap's 0/0 would put NaN into a study's stored result). A metric that varies beside
    it keeps its entry."""
    rng = np.random.default_rng(7)
    paths = ["arm.payload_kg"]
    names = [n for n in numeric_metrics()][:2]
    rows = []
    for _ in range(400):
        value = float(rng.uniform(0, 10))
        rows.append({"values": [value], "status": "ok",
                     "metrics": {names[0]: 0.02, names[1]: value * 0.3 + rng.normal() * 0.1}})
    y = np.full(400, 0.02)
    assert np.std(y) != 0  # the rounding the check must not be fooled by
    got = sensitivity(rows, paths, [(0.0, 10.0)], 3)
    assert names[0] not in got and names[1] in got and "s1" in got[names[1]]
    assert all(np.isfinite(v) for entry in got.values()
               for key in ("s1", "s1_conf") for v in entry.get(key, {}).values())


def test_parameters_in_threads_give_the_same_numbers() -> None:
    """Each parameter's estimate is the same arithmetic in whichever thread runs it."""
    rng = np.random.default_rng(7)
    x = rng.uniform(-1, 1, size=(500, 3))
    ys = np.stack([np.sin(3 * x[:, 0]) + x[:, 1] * x[:, 2], x[:, 2] ** 2, rng.normal(size=500)])
    assert RbdFast(x, 3, threads=3).analyze_many(ys) == RbdFast(x, 3, threads=1).analyze_many(ys)
