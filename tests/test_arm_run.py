"""The arm in a run: the paper's tracking claim, series, metrics, divergence, validation."""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.errors import ParameterError
from kdmr_core.run import run_scenario
from kdmr_core.scenario import ScenarioIn, default_scenario, resolve

ARM_SERIES = ([f"ee.{c}_m" for c in "xyz"] + [f"ee.{c}_des_m" for c in "xyz"]
              + ["zmp.x_norm", "zmp.y_norm"] + [f"q.{i}_rad" for i in range(1, 6)]
              + [f"tau.{i}_nm" for i in range(1, 6)] + [f"motor.{i}_v" for i in range(1, 6)])


@pytest.fixture(scope="module")
def default_run():  # noqa: ANN201
    return run_scenario(default_scenario())


def test_x_axis_tracks_within_2_mm_at_the_papers_gains(default_run) -> None:  # noqa: ANN001
    """Section IV: 'the end-effector along X tracks the desired value quite precisely'."""
    m = default_run.arm.metrics
    assert m.status == "ok"
    assert m.ee_error_peak_x_m < 2e-3
    s = default_run.series()
    assert np.ptp(s["ee.x_des_m"]) > 0.05  # and the desired motion is not trivial


def test_series_are_complete_and_finite(default_run) -> None:  # noqa: ANN001
    s = default_run.series()
    n = len(s["t_s"])
    for name in ARM_SERIES:
        assert len(s[name]) == n, name
        assert np.all(np.isfinite(s[name])), name


def test_whole_system_zmp_differs_from_the_linear_one(default_run) -> None:  # noqa: ANN001
    """Model 1 holds the linear ZMP at the pivot; the multibody arm does not (it spins)."""
    s = default_run.series()
    assert np.abs(s["pitch.zmp_norm"]).max() < 1e-3
    m = default_run.arm.metrics
    assert m.zmp_peak_x_norm > 10 * np.abs(s["pitch.zmp_norm"]).max()
    assert m.zmp_linear_diff_peak_x_norm == pytest.approx(
        np.abs(s["zmp.x_norm"] - s["pitch.zmp_norm"]).max())
    assert not m.tipover
    assert m.zmp_margin_min_norm == pytest.approx(1 - max(m.zmp_peak_x_norm, m.zmp_peak_y_norm))


def test_voltage_limit_is_flagged_not_clipped() -> None:
    run = run_scenario(resolve(ScenarioIn(duration_s=2.0, arm={"supply_v": 3.0})))
    m = run.arm.metrics
    assert m.voltage_limit_exceeded and m.voltage_limit_time_s is not None
    assert m.voltage_peak_v > 3.0
    volts = np.stack([run.series()[f"motor.{i}_v"] for i in range(1, 6)])
    assert np.abs(volts).max() == pytest.approx(m.voltage_peak_v, rel=1e-9)


def test_a_blow_up_ends_with_a_status_not_nans() -> None:
    """Kv dt = 3 > 2: the sampled X loop is unstable however good the model."""
    run = run_scenario(resolve(ScenarioIn(duration_s=3.0, arm={
        "control_rate_hz": 1000, "kp_x": 1e5, "kv_x": 3000})))
    m = run.arm.metrics
    assert m.status.startswith("diverged at t = ") and m.diverged_at_s is not None
    assert 0 <= m.diverged_at_s < 3.0
    for name, values in run.series().items():
        assert np.all(np.isfinite(values)), name


def test_a_faster_loop_tracks_at_least_as_well() -> None:
    base = run_scenario(resolve(ScenarioIn(duration_s=3.0)))
    fast = run_scenario(resolve(ScenarioIn(duration_s=3.0, arm={"control_rate_hz": 4000})))
    assert len(fast.series()["t_s"]) == len(base.series()["t_s"])
    assert fast.arm.metrics.ee_error_peak_x_m <= base.arm.metrics.ee_error_peak_x_m * 1.05


@pytest.mark.parametrize("rate_hz", [1500.0, 999.0, 300.0])
def test_control_rate_must_be_commensurate_with_the_sample_rate(rate_hz: float) -> None:
    with pytest.raises(ParameterError, match="whole multiple or a whole fraction") as info:
        run_scenario(resolve(ScenarioIn(arm={"control_rate_hz": rate_hz})))
    assert info.value.field == "arm.control_rate_hz"


def test_a_slower_loop_holds_its_command_between_updates() -> None:
    """250 Hz control, 1 kHz output: the voltages change only every 4th sample."""
    run = run_scenario(resolve(ScenarioIn(duration_s=2.0, arm={"control_rate_hz": 250})))
    assert run.arm.metrics.status == "ok"
    volts = run.series()["motor.1_v"]
    blocks = volts[:2000].reshape(-1, 4)
    assert np.all(blocks == blocks[:, :1])  # held within each 4 ms period
    assert np.ptp(blocks[:, 0]) > 0  # and updated between them
    fast = run_scenario(resolve(ScenarioIn(duration_s=2.0))).series()["motor.1_v"]
    assert np.abs(volts - fast).max() > 1e-3  # a different loop, not a relabelled one


def test_runs_at_a_finer_output_step_than_the_control_period() -> None:
    """dt_s = 0.1 ms with the default 1 kHz loop: the loop integrates at 0.1 ms."""
    run = run_scenario(resolve(ScenarioIn(duration_s=1.5, dt_s=1e-4)))
    assert run.arm.metrics.status == "ok"
    assert len(run.series()["ee.x_m"]) == 15001
