"""The metric registry: each metric declared once, and every view reads it.

Rise and peak time were added as the registry's proof: one declaration each, and they appear
in REST, the metrics CSV, the CLI and the dashboard, computed as python-control's
``step_info`` defines them.
"""

from __future__ import annotations

import csv
import io
import re
import subprocess
import sys
from pathlib import Path

import control as ct
import httpx
import numpy as np
import pytest

from kdmr_core import (
    METRIC_GROUPS,
    MetricGroup,
    ScenarioIn,
    all_metrics,
    metric,
    resolve,
    run_scenario,
    scalar_metrics,
)
from kdmr_core.errors import ParameterError
from kdmr_core.registry import Thresholds, table_rows
from server.metric_schemas import ArmMetricsOut, AxisMetricsOut
from server.schemas import RUN_ID_EXAMPLE
from web.metrics_panel import metrics_html

FIG5_LEFT = resolve(ScenarioIn(preset="paper-fig5-left", duration_s=5.0))


@pytest.fixture(scope="module")
def fig5_left():  # type: ignore[no-untyped-def]
    return run_scenario(FIG5_LEFT)


def test_every_metric_has_a_unique_dotted_name_a_unit_and_a_description() -> None:
    names = [m.name for m in all_metrics()]
    assert len(names) == len(set(names))
    for m in all_metrics():
        assert re.fullmatch(r"(pitch|roll|arm)\.[a-z0-9_]+", m.name), m.name
        assert m.unit and m.description.endswith((".", ")")), m.name
        assert m.better in (None, "lower", "higher"), m.name


def test_the_response_schema_is_the_registry() -> None:
    """The response models are generated from the groups: same keys, same order."""
    axis, arm = METRIC_GROUPS
    assert list(AxisMetricsOut.model_fields) == [m.key for m in axis.metrics()]
    assert list(ArmMetricsOut.model_fields) == [m.key for m in arm.metrics()]
    for m in axis.metrics():
        assert m.unit in AxisMetricsOut.model_fields[m.key].description


def test_rise_and_peak_time_are_python_controls_step_info(fig5_left) -> None:  # type: ignore[no-untyped-def]
    """The 3.5 m/s step at 1 s: step_info on the window from the step, from v = 0."""
    r = fig5_left.pitch.response
    inside = r.t_s >= 1.0
    info = ct.step_info(r.v_mps[inside], r.t_s[inside] - 1.0, yfinal=3.5)
    assert fig5_left.pitch.metrics.rise_time_s == info["RiseTime"]
    assert fig5_left.pitch.metrics.peak_time_s == info["PeakTime"]
    assert 1.0 < fig5_left.pitch.metrics.rise_time_s < fig5_left.pitch.metrics.settling_time_s


def test_a_response_that_never_reaches_90_percent_has_no_rise_time() -> None:
    short = run_scenario(resolve(ScenarioIn(preset="paper-fig5-left", duration_s=1.2)))
    assert short.pitch.metrics.rise_time_s is None
    assert short.pitch.metrics.settling_time_s is None


@pytest.mark.parametrize("v_des", [[[0.031, 1.0], [0.062, -1.0]], [[0.06, 1.0], [0.1, -1.0]]])
def test_steps_with_no_or_one_sample_have_no_rise_time(v_des: list) -> None:
    """Breakpoints closer than a sample (0.05 s here): one window is empty, one has a sample."""
    run = run_scenario(resolve(ScenarioIn(duration_s=0.5, dt_s=0.05, pitch={"v_des": v_des},
                                          arm={"control_rate_hz": 100.0})))
    assert run.pitch.metrics.rise_time_s is None
    assert run.pitch.metrics.peak_time_s >= 0.0


def test_thresholds_give_pass_warn_fail_in_the_better_direction() -> None:
    group = MetricGroup[float]("t", ("t",), "a test group")
    group.declare("low", "-", "Lower is better.", float, better="lower",
                  thresholds=Thresholds(warn=1.0, fail=2.0))
    group.declare("high", "-", "Higher is better.", float, better="higher",
                  thresholds=Thresholds(warn=0.2, fail=0.0))
    group.declare("flag", "-", "A flag.", bool, annotation=bool,
                  thresholds=Thresholds(fail_if=True))
    group.declare("text", "-", "A status.", str, annotation=str,
                  thresholds=Thresholds(pass_if="ok"))
    low, high, flag, text = group.metrics()
    assert [low.verdict(v) for v in (0.5, 1.5, 2.5)] == ["pass", "warn", "fail"]
    assert [high.verdict(v) for v in (0.5, 0.1, -0.1)] == ["pass", "warn", "fail"]
    assert [flag.verdict(v) for v in (False, True)] == ["pass", "fail"]
    assert [text.verdict(v) for v in ("ok", "diverged")] == ["pass", "fail"]
    with pytest.raises(ValueError, match="twice"):
        group.declare("low", "-", "Again.", float)


def test_lookup_by_name_names_the_field_when_unknown() -> None:
    assert metric("pitch.rise_time_s").unit == "s"
    with pytest.raises(ParameterError, match="unknown metric 'pitch.nope'") as info:
        metric("pitch.nope", field="objective.metric")
    assert info.value.field == "objective.metric"
    assert "pitch.settling_time_s" in {m.name for m in scalar_metrics()}
    assert "pitch.steps" not in {m.name for m in scalar_metrics()}  # a list, not a column


def test_rows_that_share_a_label_show_side_by_side(fig5_left) -> None:  # type: ignore[no-untyped-def]
    arm = METRIC_GROUPS[1]
    row = next(r for r in table_rows(arm) if r.label.startswith("EE error"))
    assert [m.key for m in row.metrics] == ["ee_error_peak_x_m", "ee_error_peak_y_m",
                                            "ee_error_peak_z_m"]
    text, verdict = row.cell(fig5_left.arm.metrics)
    x_mm = 1000 * fig5_left.arm.metrics.ee_error_peak_x_m
    assert text.startswith(f"{x_mm:.2f} / ") and verdict == "pass"


def test_rise_time_reaches_rest_csv_cli_and_dashboard(api: httpx.Client, fig5_left,  # type: ignore[no-untyped-def]
                                                      tmp_path: Path) -> None:
    body = api.post("/api/v1/runs", json=FIG5_LEFT.model_dump(mode="json")).json()
    rise = body["metrics"]["pitch"]["rise_time_s"]
    assert rise == fig5_left.pitch.metrics.rise_time_s
    rows = list(csv.reader(io.StringIO(api.get(f"/api/v1/runs/{body['id']}/metrics.csv").text)))
    assert float(rows[1][rows[0].index("pitch.rise_time_s")]) == rise
    assert rows[0] == [m.name for m in scalar_metrics()]
    (tmp_path / "s.yaml").write_text("preset: paper-fig5-left\nduration_s: 5\n")
    kdmr = Path(sys.executable).with_name("kdmr")
    done = subprocess.run([str(kdmr), "run", "s.yaml", "--data-dir", "d"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert re.search(rf"rise 10-90 % \[s\]\s+{rise:.3f}", done.stdout), done.stdout
    assert f">{rise:.3f}<" in metrics_html(fig5_left) and "rise 10-90 % [s]" in metrics_html(
        fig5_left)


def test_the_documented_example_id_is_the_real_one() -> None:
    """RUN_ID_EXAMPLE in the schema is paper-fig5-left's id at the current model version."""
    from kdmr_core import MODEL_VERSION, run_id

    assert run_id(resolve(ScenarioIn(preset="paper-fig5-left")), MODEL_VERSION) == RUN_ID_EXAMPLE


def test_metrics_are_finite_json(fig5_left) -> None:  # type: ignore[no-untyped-def]
    for group in (fig5_left.pitch.metrics, fig5_left.roll.metrics, fig5_left.arm.metrics):
        for value in group.as_json().values():
            if isinstance(value, float):
                assert np.isfinite(value)
