"""The Study tab's plot axes: a parameter's scale is its spec's, a metric's is its values'.

A payload drawn uniformly from 0 to 10 kg spans decades (its smallest draws are near 0), but
it is uniform: a log axis would crowd nine members in ten into the last decade. A design
parameter the spec samples on a log scale (an R over three decades) gets a log axis, a
linear one a linear axis; a metric gets log only when its positive values span 20x or more.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from web.study_data import MemberTable
from web.study_figures import heatmap, scatter


def _rows(values: np.ndarray, metrics: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    return [{"index": i, "trial": None, "values": [float(v) for v in np.atleast_1d(row)],
             "status": "ok", "reason": None,
             "metrics": {name: float(column[i]) for name, column in metrics.items()}}
            for i, row in enumerate(values)]


def test_a_uniform_parameter_gets_a_linear_axis_however_many_decades_it_spans() -> None:
    payload = np.random.default_rng(1).uniform(0.0, 10.0, 400)
    assert payload.max() / payload.min() >= 20  # what the values alone would call log
    accel = 0.4 + 0.01 * payload
    table = MemberTable.of(["arm.payload_kg"], _rows(payload, {"pitch.peak_accel_g": accel}),
                           ())
    figure = scatter(table, "arm.payload_kg", "pitch.peak_accel_g")
    assert figure["layout"]["xaxis"]["type"] == "linear"
    assert figure["layout"]["yaxis"]["type"] == "linear"  # 0.40-0.50: a 1.25x span


def test_a_log_sampled_parameter_gets_a_log_axis_a_linear_one_a_linear_axis() -> None:
    r = np.logspace(-6, -3, 4)
    q = np.linspace(1.0, 100.0, 3)
    grid = np.array([(a, b) for a in r for b in q])
    settling = 2.0 + grid[:, 1] / 100.0
    table = MemberTable.of(["pitch.R[0][0]", "pitch.Q[1][1]"],
                           _rows(grid, {"pitch.settling_time_s": settling}), (),
                           log_paths=["pitch.R[0][0]"])
    figure = heatmap(table, [4, 3], "pitch.settling_time_s")
    assert figure["layout"]["yaxis"]["type"] == "log"  # rows: the first parameter, R
    assert figure["layout"]["xaxis"]["type"] == "linear"  # Q: linear, though 100x
    assert scatter(table, "pitch.R[0][0]", "pitch.Q[1][1]")["layout"]["xaxis"]["type"] \
        == "log"


def test_a_metric_axis_is_log_when_its_positive_values_span_20x() -> None:
    x = np.linspace(0.0, 1.0, 50)
    wide, narrow = 10.0 ** (-3 + 3 * x), 1.0 + x
    table = MemberTable.of(["arm.payload_kg"],
                           _rows(10 * x, {"pitch.settling_time_s": wide,
                                          "pitch.peak_accel_g": narrow}), ())
    figure = scatter(table, "pitch.settling_time_s", "pitch.peak_accel_g")
    assert figure["layout"]["xaxis"]["type"] == "log"
    assert figure["layout"]["yaxis"]["type"] == "linear"
