"""Request and response bodies of the REST API (the contract scripts rely on)."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    WithJsonSchema,
    field_serializer,
)

from kdmr_core import limits
from kdmr_core.plant import Plant
from kdmr_core.scenario import AxisIn, InputWeight, PlantIn, PresetName, Scenario, StateWeight
from server.insight_schemas import (
    ChannelZerosOut,
    Complex,
    DesignStepOut,
    DiscretePoleOut,
    LoopResponseOut,
    MarginsOut,
    PoleOut,
)
from server.metric_schemas import RunMetricsOut


def _as_array(value: object) -> np.ndarray:
    return np.ascontiguousarray(value, dtype=float)  # a copy only of a strided view


#: A series of floats: a numpy array inside the server, a JSON array of numbers on the wire
#: (the response encoder writes the array directly, :mod:`server.api.encoding`).
SeriesValues = Annotated[
    np.ndarray, PlainValidator(_as_array),
    PlainSerializer(lambda a: a.tolist(), when_used="json"),
    WithJsonSchema({"type": "array", "items": {"type": "number"}})]


def _axis_field(name: str) -> Any:
    """The request field ``name`` of an axis (``AxisIn``): declared once on AxisScenario."""
    return AxisIn.model_fields[name]


def _insight(description: str) -> Any:
    """An insight field of an LQR body: always given, null only in runs stored before it."""
    return Field(default=None, description=description)


def _limit(description: str, required: bool = False) -> Any:
    """A Bryson limit: a finite JSON number > 0 (optional unless ``required``)."""
    return Field(... if required else None, description=description, strict=True,
                 allow_inf_nan=False, ge=limits.BRYSON_LIMIT_MIN, le=limits.BRYSON_LIMIT_MAX)


def iso_utc(moment: datetime) -> str:
    """ISO 8601 in UTC with microseconds and a Z (one spelling in POST, GET and listings)."""
    return moment.astimezone(UTC).isoformat(timespec="microseconds").replace("+00:00", "Z")


class LqrRequest(BaseModel):
    """An LQR design for one axis; weights and plant default like a run's."""

    model_config = ConfigDict(extra="forbid")
    axis: Literal["pitch", "roll"] = Field(description="pitch (forward, x) or roll "
                                                       "(sideways, y)")
    preset: PresetName | None = Field(default=None, description="take Q, R from this preset")
    Q: StateWeight | None = Field(default=None, description="3x3 state weight, symmetric PSD")
    R: InputWeight | None = Field(default=None, description="2x2 input weight, symmetric PD")
    plant: PlantIn | None = Field(default=None, description="plant parameters to override")
    # the axis' own fields, with their limits (declared once, on AxisScenario)
    control_rate_hz: float | None = _axis_field("control_rate_hz")
    settling_band: float | None = _axis_field("settling_band")


class BrysonRequest(BaseModel):
    """Bryson's rule: Q = diag(1 / x_max^2), R = diag(1 / u_max^2).

    From the largest acceptable excursions; a state left out is not weighted (docs/model.md,
    section 12).
    """

    model_config = ConfigDict(extra="forbid")
    axis: Literal["pitch", "roll"] = Field(description="pitch (forward, x) or roll "
                                                       "(sideways, y)")
    v_error_max_mps: float | None = _limit("largest acceptable |v_des - v| [m/s]; required "
                                           "in practice: the cart's velocity mode shows only "
                                           "in v")
    phi_max_rad: float | None = _limit("largest acceptable |phi| [rad]; leave out to leave "
                                       "it unweighted")
    phi_dot_max_radps: float | None = _limit("largest acceptable |phi_dot| [rad/s]; leave "
                                             "out to leave it unweighted")
    f_max_n: float = _limit("largest acceptable |f| [N]", required=True)
    tau_max_nm: float = _limit("largest acceptable |tau| [N m]", required=True)
    plant: PlantIn | None = Field(default=None, description="plant parameters to override")
    control_rate_hz: float | None = _axis_field("control_rate_hz")
    settling_band: float | None = _axis_field("settling_band")


class LqrResponse(BaseModel):
    """Gain, Riccati solution, poles and zeros of one axis' design, and its insight.

    The insight fields (``poles`` .. ``step``) are null only in runs stored before they
    existed.
    """

    axis: Literal["pitch", "roll"] = Field(description="the axis designed")
    K: list[list[float]] = Field(description="2x3 gain of u = K (x_d - x), u = [f_n, tau_nm], "
                                             "x = [v_mps, phi_rad, phi_dot_radps]: the LQR "
                                             "design, or the run's given <axis>.K")
    S: list[list[float]] = Field(description="3x3 Riccati solution, eq. (20); for a given K "
                                             "its LQ cost matrix for Q, R (the Lyapunov "
                                             "solution: docs/model.md, 21)")
    Q: list[list[float]] = Field(description="3x3 state weight used, symmetric PSD")
    R: list[list[float]] = Field(description="2x2 input weight used, symmetric PD")
    closed_loop_poles: list[Complex] = Field(
        description="eigenvalues of A - B K [1/s], as [re, im]")
    zeros: list[Complex] = Field(description="zeros of v(s)/f(s) [1/s], as [re, im]: "
                                             "+-sqrt(g/l)")
    A: list[list[float]] = Field(description="3x3 state matrix of eq. (1), SI units")
    B: list[list[float]] = Field(description="3x2 input matrix of eq. (1), SI units")
    plant: Plant = Field(description="the plant the design was computed with: the axis "
                                     "model's (with plant.pendulum inertia_equivalent, the "
                                     "equivalent point mass: docs/model.md, 16)")
    poles: list[PoleOut] | None = _insight(
        "closed-loop poles with damping and natural frequency, slowest first")
    channel_zeros: list[ChannelZerosOut] | None = _insight(
        "open-loop zeros of v and phi from f and tau; v from f has +-sqrt(g/l), the "
        "right-half-plane one is the reverse action")
    margins: list[MarginsOut] | None = _insight(
        "the loop broken at f, then at tau (the other closed): gain, phase and disk margins "
        "(an infinite margin is null)")
    loop_response: list[LoopResponseOut] | None = _insight(
        "frequency response of each broken loop, for a Bode plot")
    step: DesignStepOut | None = _insight(
        "the continuous loop's 1 m/s step: rise, peak and settling time (settling_band), "
        "undershoot, overshoot")
    K_discrete: list[list[float]] | None = _insight(
        "2x3 lqrd gain at dt_s: u_k = K_discrete (x_d - x_k), held for dt_s (docs/model.md, "
        "section 12)")
    dt_s: float | None = _insight("control period of K_discrete, 1 / control_rate_hz [s]")
    discrete_poles: list[DiscretePoleOut] | None = _insight(
        "poles z of the discrete closed loop Phi - Gamma K_discrete")


RUN_ID_DESCRIPTION = (
    "run id: 16 characters of lowercase base32 (a-z, 2-7), content-addressed: the same "
    "scenario (defaults filled in, preset label ignored) and model version give the same id")
RUN_ID_EXAMPLE = "6zmzskavnjqvwzqa"  # paper-fig5-left, model version 3
SERIES_DESCRIPTION = (
    "named float series of equal length, one value per sample: t_s [s] and, per axis, "
    "<axis>.v_mps, .v_des_mps [m/s], .accel_mps2 [m/s^2], .phi_rad [rad], .phi_dot_radps "
    "[rad/s], .f_n [N], .tau_nm [N m], .zmp_m [m], .zmp_norm [-, edge at +-1] (the linear "
    "model's ZMP in the pivot plane, eq. (3)), .zmp_floor_norm [-] (on the floor, "
    "plant.pivot_height_m below the pivot), .traction_ratio [-] (friction the wheels need over "
    "what they have, slip above 1) and, with <axis>.nonlinear true, .nonlinear.v_mps, "
    ".nonlinear.accel_mps2, .nonlinear.phi_rad, .nonlinear.f_n, .nonlinear.tau_nm, "
    ".nonlinear.zmp_norm, .nonlinear.zmp_floor_norm (the nonlinear pendulum); the arm's "
    "ee.x_m, ee.y_m, ee.z_m and ee.x_des_m, ee.y_des_m, ee.z_des_m [m] (end-effector from the "
    "shoulder, platform frame), zmp.x_norm, zmp.y_norm [-] (whole system, pivot plane), "
    "zmp.x_floor_norm, zmp.y_floor_norm [-] (whole system, on the floor), q.1_rad .. q.5_rad "
    "[rad], tau.1_nm .. tau.5_nm [N m] (link-side joint torque), motor.1_v .. motor.5_v [V] "
    "(eq. (17)); decimated to series_hz when output_hz is given")


#: Rules of a run's metadata (``PATCH /api/v1/runs/{id}``).
RUN_NAME_MAX = 200
RUN_NOTES_MAX = 10_000
RUN_TAGS_MAX = 32
TAG_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]{0,39}$"


def _unique(tags: list[str] | None) -> list[str]:
    return list(dict.fromkeys(tags or []))


#: A run's name: what a team calls it (the id still names its content).
RunName = Annotated[str | None, Field(
    max_length=RUN_NAME_MAX, description=f"the run's name, at most {RUN_NAME_MAX} characters; "
                                         "null when it has none (sending null or an empty "
                                         "string clears it)",
    examples=["pitch R x4, softer launch"])]
#: A run's notes: free text.
RunNotes = Annotated[str | None, Field(
    max_length=RUN_NOTES_MAX, description=f"free notes on the run, at most {RUN_NOTES_MAX} "
                                          "characters; null when it has none (sending null "
                                          "or an empty string clears them)")]
#: One tag: a letter or digit, then up to 39 letters, digits, '.', '_' or '-'.
Tag = Annotated[str, Field(pattern=TAG_PATTERN, max_length=40,
                           description="a tag: a letter or digit, then up to 39 letters, "
                                       "digits, '.', '_' or '-' (case-sensitive)",
                           examples=["floor-test"])]
#: A run's tags, in the order given, duplicates removed.
RunTags = Annotated[list[Tag] | None, Field(
    max_length=RUN_TAGS_MAX, description=f"the run's tags, at most {RUN_TAGS_MAX}, in the "
                                         "order given, duplicates removed; null or [] "
                                         "clears them",
    examples=[["floor-test", "v2"]]), AfterValidator(_unique)]


class RunPatch(BaseModel):
    """A change of a run's metadata: only the fields sent change, null clears one.

    The run's content (scenario, designs, metrics, series) and so its id never change.
    """

    model_config = ConfigDict(extra="forbid")
    name: RunName = None
    notes: RunNotes = None
    tags: RunTags = None

    def changes(self) -> dict[str, Any]:
        """The fields sent, by name (tags as a list; a null ``tags`` clears them: [])."""
        return {f: getattr(self, f) for f in ("name", "notes", "tags") if f in
                self.model_fields_set}


class RunRecord(BaseModel):
    """A run's id and metadata as sent back: the same in a run's body and in the listing."""

    model_config = ConfigDict(json_schema_serialization_defaults_required=True)
    id: str = Field(description=RUN_ID_DESCRIPTION, examples=[RUN_ID_EXAMPLE])
    name: RunName = None
    notes: RunNotes = None
    tags: list[str] = Field(default_factory=list, description="the run's tags, in the order "
                                                               "given (see PATCH); [] when none")
    updated_at: datetime | None = Field(
        default=None, description="when the name, notes or tags last changed (UTC); null when "
                                  "they never did (the content never changes)")

    @field_serializer("updated_at")
    def _updated(self, moment: datetime | None) -> str | None:
        return None if moment is None else iso_utc(moment)


class RunResponse(RunRecord):
    """A stored run: its id and link, metadata, full scenario, designs, metrics and series."""

    share_url: str = Field(description="absolute link to the run's page, built from the "
                                       "server's public URL; opens the same run anywhere",
                           examples=[f"http://127.0.0.1:8000/r/{RUN_ID_EXAMPLE}"])
    read_only_url: str | None = Field(
        default=None, description="a link that opens this run (read-only: its 3D playback, "
                                  "charts, metrics, JSON and CSV) without an access token; "
                                  "null unless the server has share keys on")
    created_at: datetime = Field(description="when the run was first stored (UTC)")
    model_version: str = Field(description="version of the model that computed the run; "
                                           "part of the id")
    scenario: Scenario = Field(description="the complete scenario, every default filled in "
                                           "(units as in the request: kg, m, s, m/s)")
    lqr: dict[str, LqrResponse] = Field(description="LQR design by axis (pitch, roll)")
    metrics: RunMetricsOut = Field(description="figures of merit by axis and of the arm")
    series_stride: int = Field(ge=1, description="the series hold every series_stride-th "
                                                 "sample of the full-rate run (1: all)")
    series_hz: float = Field(gt=0, description="sample rate of the series returned [Hz]: "
                                               "1 / (dt_s * series_stride)")
    series: dict[str, SeriesValues] = Field(description=SERIES_DESCRIPTION)

    model_config = ConfigDict(arbitrary_types_allowed=True)

    @field_serializer("created_at")
    def _created(self, moment: datetime) -> str:
        return iso_utc(moment)


class RunSummary(RunRecord):
    """A run in a listing: its metadata and key metrics, no series."""

    share_url: str = Field(description="absolute link to the run's page")
    created_at: datetime = Field(description="when the run was first stored (UTC)")
    model_version: str = Field(description="version of the model that computed the run")
    preset: str | None = Field(description="preset the scenario started from; null if none")
    metrics: dict[str, dict[str, float | bool | None]] = Field(
        description="key metrics by group (pitch, roll, arm): those the metric registry "
                    "marks as key metrics, by the same names and units as a run's metrics")

    @field_serializer("created_at")
    def _created(self, moment: datetime) -> str:
        return iso_utc(moment)


class RunPage(BaseModel):
    """One page of the run listing, in the order asked for (default: newest first)."""

    items: list[RunSummary] = Field(description="at most `limit` runs of the listing, in its "
                                                "order (`sort`; default newest first)")
    next_before: str | None = Field(
        description="pass as `before`, with the same filters and sort, to get the next page; "
                    "null on the last page",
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
    """An error answer: RFC 9457 problem details (``application/problem+json``), extended.

    ``type``, ``title``, ``status``, ``detail`` and ``instance`` are the RFC's members;
    ``errors`` lists every problem with the field it concerns, and ``message`` repeats
    ``detail`` for the clients of the first API version.
    """

    type: str = Field(description="URI naming the kind of problem, e.g. "
                                  "urn:kdmr:problem:parameter_error",
                      examples=["urn:kdmr:problem:parameter_error"])
    title: str = Field(description="a short summary of the kind of problem")
    status: int = Field(ge=400, le=599, description="the HTTP status code")
    detail: str = Field(description="every problem, '<field>: <rule>', joined by '; '")
    instance: str = Field(description="the path (and query) of the request that failed")
    message: str = Field(description="the same as detail")
    errors: list[ErrorDetail] = Field(description="one entry per problem, naming its field")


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
