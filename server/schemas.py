"""Request and response bodies of the REST API (the contract scripts rely on)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from kdmr_core.scenario import InputWeight, PlantIn, PresetName, Scenario, StateWeight

Complex = tuple[float, float]


class LqrRequest(BaseModel):
    """An LQR design for one axis; weights and plant default like a run's."""

    model_config = ConfigDict(extra="forbid")
    axis: Literal["pitch", "roll"] = Field(description="pitch (forward, x) or roll "
                                                       "(sideways, y)")
    preset: PresetName | None = Field(default=None, description="take Q, R from this preset")
    Q: StateWeight | None = Field(default=None, description="3x3 state weight, symmetric PSD")
    R: InputWeight | None = Field(default=None, description="2x2 input weight, symmetric PD")
    plant: PlantIn | None = Field(default=None, description="plant parameters to override")


class PlantOut(BaseModel):
    """The plant a result was computed with."""

    m_c_kg: float = Field(description="cart (platform) mass [kg]")
    m_p_kg: float = Field(description="pendulum (arm + payload) mass [kg]")
    l_m: float = Field(description="pendulum length, pivot to CoM [m]")
    g_mps2: float = Field(description="gravitational acceleration [m/s^2]")
    half_span_pitch_m: float = Field(description="front-rear half span of the support "
                                                 "polygon [m]")
    half_span_roll_m: float = Field(description="left-right half span of the support "
                                                "polygon [m]")


class LqrResponse(BaseModel):
    """Gain, Riccati solution, poles and zeros of one axis' design."""

    axis: Literal["pitch", "roll"] = Field(description="the axis designed")
    K: list[list[float]] = Field(description="2x3 gain of u = K (x_d - x), u = [f_n, tau_nm], "
                                             "x = [v_mps, phi_rad, phi_dot_radps]")
    S: list[list[float]] = Field(description="3x3 Riccati solution, eq. (20)")
    Q: list[list[float]] = Field(description="3x3 state weight used, symmetric PSD")
    R: list[list[float]] = Field(description="2x2 input weight used, symmetric PD")
    closed_loop_poles: list[Complex] = Field(
        description="eigenvalues of A - B K [1/s], as [re, im]")
    zeros: list[Complex] = Field(description="zeros of v(s)/f(s) [1/s], as [re, im]: "
                                             "+-sqrt(g/l)")
    A: list[list[float]] = Field(description="3x3 state matrix of eq. (1), SI units")
    B: list[list[float]] = Field(description="3x2 input matrix of eq. (1), SI units")
    plant: PlantOut


class StepOut(BaseModel):
    """Metrics of one step of a velocity command."""

    t_s: float = Field(description="time of the step [s]")
    from_mps: float = Field(description="command before the step [m/s]")
    to_mps: float = Field(description="command after the step [m/s]")
    undershoot_mps: float = Field(description="deepest reverse action against the step "
                                               "direction, >= 0 [m/s]")
    undershoot_duration_s: float = Field(description="how long v stays on the wrong side, "
                                                      ">= 0 [s]")
    overshoot_mps: float = Field(description="largest excursion beyond the new command, "
                                              ">= 0 [m/s]")
    overshoot_pct: float = Field(description="overshoot in % of the step size, >= 0 [%]")
    settling_time_s: float | None = Field(
        description="until |v - v_des| stays within 2 % of the step [s]; null if never")


class AxisMetricsOut(BaseModel):
    """Figures of merit of one axis: the worst step, and the ZMP over the whole run."""

    peak_accel_g: float = Field(description="max |dv/dt| / g, >= 0 [-]")
    undershoot_mps: float = Field(description="deepest reverse action of any step, >= 0 [m/s]")
    undershoot_duration_s: float = Field(description="its duration, >= 0 [s]")
    overshoot_mps: float = Field(description="largest overshoot of any step, >= 0 [m/s]")
    overshoot_pct: float = Field(description="that overshoot in % of its step, >= 0 [%]")
    settling_time_s: float | None = Field(
        description="longest 2 % settling time of the steps [s]; null if one never settled")
    steady_state_error_mps: float = Field(description="v_des - v at the end of the run [m/s]")
    zmp_peak_norm: float = Field(description="max |ZMP| / half span, >= 0; above 1 the ZMP "
                                             "left the support polygon [-]")
    zmp_margin_min_norm: float = Field(description="1 - zmp_peak_norm: closest approach to "
                                                   "the edge, <= 1 [-]")
    zmp_margin_min_m: float = Field(description="the same margin in metres [m]")
    tipover: bool = Field(description="the ZMP left the support polygon (|ZMP| > half span)")
    tipover_time_s: float | None = Field(description="first instant it did [s]; null if never")
    steps: list[StepOut] = Field(description="per-step metrics, in time order")


RUN_ID_DESCRIPTION = (
    "run id: 16 characters of lowercase base32 (a-z, 2-7), content-addressed: the same "
    "scenario (defaults filled in, preset label ignored) and model version give the same id")
RUN_ID_EXAMPLE = "rhmd6chcy2a2zstg"  # paper-fig5-left, model version 1
SERIES_DESCRIPTION = (
    "named float series of equal length, one value per sample: t_s [s] and, per axis, "
    "<axis>.v_mps, .v_des_mps [m/s], .accel_mps2 [m/s^2], .phi_rad [rad], .phi_dot_radps "
    "[rad/s], .f_n [N], .tau_nm [N m], .zmp_m [m], .zmp_norm [-, edge at +-1]; decimated "
    "to series_hz when output_hz is given")


class RunResponse(BaseModel):
    """A stored run: its id and link, full scenario, designs, metrics and series."""

    id: str = Field(description=RUN_ID_DESCRIPTION, examples=[RUN_ID_EXAMPLE])
    share_url: str = Field(description="absolute link to the run's page, built from the "
                                       "server's public URL; opens the same run anywhere",
                           examples=[f"http://127.0.0.1:8000/r/{RUN_ID_EXAMPLE}"])
    created_at: datetime = Field(description="when the run was first stored (UTC)")
    model_version: str = Field(description="version of the model that computed the run; "
                                           "part of the id")
    scenario: Scenario = Field(description="the complete scenario, every default filled in "
                                           "(units as in the request: kg, m, s, m/s)")
    lqr: dict[str, LqrResponse] = Field(description="LQR design by axis (pitch, roll)")
    metrics: dict[str, AxisMetricsOut] = Field(description="figures of merit by axis")
    series_stride: int = Field(ge=1, description="the series hold every series_stride-th "
                                                 "sample of the full-rate run (1: all)")
    series_hz: float = Field(gt=0, description="sample rate of the series returned [Hz]: "
                                               "1 / (dt_s * series_stride)")
    series: dict[str, list[float]] = Field(description=SERIES_DESCRIPTION)


class RunSummary(BaseModel):
    """A run in a listing: no series, only the key metrics."""

    id: str = Field(description=RUN_ID_DESCRIPTION, examples=[RUN_ID_EXAMPLE])
    share_url: str = Field(description="absolute link to the run's page")
    created_at: datetime = Field(description="when the run was first stored (UTC)")
    model_version: str = Field(description="version of the model that computed the run")
    preset: str | None = Field(description="preset the scenario started from; null if none")
    metrics: dict[str, dict[str, float | bool | None]] = Field(
        description="key metrics by axis: peak_accel_g [-], undershoot_mps [m/s], "
                    "overshoot_pct [%], settling_time_s [s], zmp_peak_norm [-], tipover")


class RunPage(BaseModel):
    """One page of the run listing, newest first."""

    items: list[RunSummary] = Field(description="at most `limit` runs, newest first")
    next_before: str | None = Field(
        description="pass as `before` to get the next (older) page; null on the last page",
        examples=[RUN_ID_EXAMPLE])


class ErrorDetail(BaseModel):
    """One thing wrong with a request."""

    field: str = Field(description="dotted path of the offending field, e.g. pitch.Q or "
                                   "run_id")
    loc: list[str | int] = Field(description="where it was: body, query or path, then the "
                                             "path")
    msg: str = Field(description="the rule it broke, in words")
    type: str = Field(description="machine-readable kind of error")


class ErrorOut(BaseModel):
    """Error answer (404, 422): a message a person can act on, and the details."""

    message: str = Field(description="every problem, '<field>: <rule>', joined by '; '")
    detail: list[ErrorDetail] = Field(description="one entry per problem")


class Preset(BaseModel):
    """A named set of scenario fields."""

    name: str = Field(description="pass as `preset` in a run or LQR request")
    description: str = Field(description="what the preset is, in words")
    fields: dict[str, Any] = Field(description="the scenario fields it sets (over the "
                                               "defaults, under the request)")


class Health(BaseModel):
    """Liveness answer."""

    status: Literal["ok"] = Field(description="always ok while the server answers")
    version: str = Field(description="KDMR Tuner package version")
    model_version: str = Field(description="model version; part of every run id")
    store: Literal["read-write", "read-only"] = Field(
        description="read-only when the data folder cannot be written: runs can be read, "
                    "not stored")
    runs_running: int = Field(ge=0, description="simulations running now")
    runs_queued: int = Field(ge=0, description="requests waiting for a simulation slot")
    max_running: int = Field(ge=1, description="simulations that may run at once")
    max_queued: int = Field(ge=0, description="requests that may wait; beyond them a new "
                                              "run is refused with 503 and Retry-After")
