"""Request and response bodies of the REST API (the contract scripts rely on)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from kdmr_core.scenario import Matrix, PlantIn, Scenario

Complex = tuple[float, float]


class LqrRequest(BaseModel):
    """An LQR design for one axis; weights and plant default like a run's."""

    model_config = ConfigDict(extra="forbid")
    axis: Literal["pitch", "roll"]
    preset: str | None = Field(default=None, description="take Q, R from this preset")
    Q: Matrix | None = Field(default=None, description="3x3 state weight, symmetric PSD")
    R: Matrix | None = Field(default=None, description="2x2 input weight, symmetric PD")
    plant: PlantIn | None = None


class PlantOut(BaseModel):
    """The plant a result was computed with."""

    m_c_kg: float
    m_p_kg: float
    l_m: float
    g_mps2: float
    half_span_pitch_m: float
    half_span_roll_m: float


class LqrResponse(BaseModel):
    """Gain, Riccati solution, poles and zeros of one axis' design."""

    axis: Literal["pitch", "roll"]
    K: list[list[float]] = Field(description="2x3 gain of u = K (x_d - x), u = [f_n, tau_nm]")
    S: list[list[float]] = Field(description="3x3 Riccati solution, eq. (20)")
    Q: list[list[float]]
    R: list[list[float]]
    closed_loop_poles: list[Complex] = Field(description="eigenvalues of A - B K, [re, im]")
    zeros: list[Complex] = Field(description="zeros of v(s)/f(s), [re, im]: +-sqrt(g/l)")
    A: list[list[float]]
    B: list[list[float]]
    plant: PlantOut


class StepOut(BaseModel):
    """Metrics of one step of a velocity command."""

    t_s: float
    from_mps: float
    to_mps: float
    undershoot_mps: float
    undershoot_duration_s: float
    overshoot_mps: float
    overshoot_pct: float
    settling_time_s: float | None


class AxisMetricsOut(BaseModel):
    """Figures of merit of one axis (see kdmr_core.metrics)."""

    peak_accel_g: float
    undershoot_mps: float
    undershoot_duration_s: float
    overshoot_mps: float
    overshoot_pct: float
    settling_time_s: float | None = Field(description="2 % settling; null if never settled")
    steady_state_error_mps: float
    zmp_peak_norm: float
    zmp_margin_min_norm: float
    zmp_margin_min_m: float
    tipover: bool
    tipover_time_s: float | None
    steps: list[StepOut]


class ArmMetricsOut(BaseModel):
    """Figures of merit of the arm in the loop (see kdmr_core.arm_run.ArmMetrics)."""

    status: str = Field(description='"ok" or "diverged at t = ... s: <why>"')
    diverged_at_s: float | None
    ee_error_peak_x_m: float
    ee_error_peak_y_m: float
    ee_error_peak_z_m: float
    zmp_peak_x_norm: float
    zmp_peak_y_norm: float
    zmp_margin_min_norm: float
    zmp_margin_min_m: float
    tipover: bool
    tipover_time_s: float | None
    zmp_linear_diff_peak_x_norm: float
    zmp_linear_diff_peak_y_norm: float
    torque_peak_nm: list[float]
    voltage_peak_v: float
    voltage_peak_joint: int
    supply_v: float
    voltage_limit_exceeded: bool
    voltage_limit_time_s: float | None


class RunMetricsOut(BaseModel):
    """Metrics of both axes and of the arm."""

    pitch: AxisMetricsOut
    roll: AxisMetricsOut
    arm: ArmMetricsOut


class RunResponse(BaseModel):
    """A run: its id, full scenario, designs, metrics and series."""

    id: str
    model_version: str
    scenario: Scenario
    lqr: dict[str, LqrResponse]
    metrics: RunMetricsOut
    series: dict[str, list[float]] = Field(
        description="t_s; <axis>.<name> for v_mps, v_des_mps, accel_mps2, phi_rad, "
                    "phi_dot_radps, f_n, tau_nm, zmp_m, zmp_norm; ee.x_m, ee.y_m, ee.z_m, "
                    "ee.x_des_m, ee.y_des_m, ee.z_des_m; zmp.x_norm, zmp.y_norm (whole "
                    "system); q.1_rad..q.5_rad; tau.1_nm..tau.5_nm; motor.1_v..motor.5_v")


class Preset(BaseModel):
    """A named set of scenario fields."""

    name: str
    description: str
    fields: dict[str, Any]


class Health(BaseModel):
    """Liveness answer."""

    status: Literal["ok"]
    version: str
    model_version: str
