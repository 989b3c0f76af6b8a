"""Scenarios: what a run is made of, with defaults, presets and validation.

A request (:class:`ScenarioIn`) may leave out any field; :func:`resolve` fills it from the
named preset, then from :func:`default_scenario`, and returns a complete :class:`Scenario`.
The same models serve the REST API, the dashboard and scenario files.
"""

from __future__ import annotations

import base64
import hashlib
import json
from functools import lru_cache
from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from kdmr_core import limits
from kdmr_core.errors import ParameterError

#: A JSON number (not a string or a boolean), finite.
FiniteFloat = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Weight = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-limits.WEIGHT_ABS_MAX,
                                le=limits.WEIGHT_ABS_MAX)]
Matrix = list[list[Weight]]


#: Q of eq. (19): 3x3 weight on [v_mps, phi_rad, phi_dot_radps]; symmetric PSD (checked).
#: The shapes are in the schema; symmetry and definiteness are checked by kdmr_core.lqr.
StateWeight = Annotated[list[Annotated[list[Weight], Field(min_length=3, max_length=3)]],
                        Field(min_length=3, max_length=3)]
#: R of eq. (19): 2x2 weight on [f_n, tau_nm]; symmetric PD (checked).
InputWeight = Annotated[list[Annotated[list[Weight], Field(min_length=2, max_length=2)]],
                        Field(min_length=2, max_length=2)]
Breakpoint = tuple[
    Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0,
                           le=limits.BREAKPOINT_TIME_MAX_S,
                           description="time the value takes effect [s]")],
    Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-limits.SPEED_MAX_MPS,
                           le=limits.SPEED_MAX_MPS, description="commanded velocity [m/s]")],
]
Command = Annotated[
    list[Breakpoint],
    Field(max_length=limits.BREAKPOINTS_MAX,
          description="velocity command as breakpoints [[t_s, v_mps], ...], zero before the "
                      "first, each value held until the next; times strictly increasing"),
]


def _known_preset(name: str) -> str:
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; one of {sorted(PRESETS)}")
    return name


def _preset_enum(schema: dict[str, Any]) -> None:
    schema["enum"] = list(PRESETS)  # read when the schema is built: PRESETS is defined below


#: The name of a preset in :data:`PRESETS` (an enum in the schema).
PresetName = Annotated[str, Field(max_length=limits.PRESET_NAME_MAX,
                                  json_schema_extra=_preset_enum),
                       AfterValidator(_known_preset)]

_STRICT = ConfigDict(extra="forbid")


def _positive(maximum: float, description: str, minimum: float = 0.0) -> Any:
    """An optional finite number in (0, maximum], or in [minimum, maximum] if minimum > 0."""
    low = {"ge": minimum} if minimum > 0 else {"gt": 0}
    return Field(default=None, le=maximum, strict=True, allow_inf_nan=False,
                 description=description, **low)


class PlantIn(BaseModel):
    """Plant parameters; any left out take the defaults (docs/model.md)."""

    model_config = _STRICT
    m_c_kg: float | None = _positive(
        limits.MASS_MAX_KG, "cart (platform) mass [kg]", limits.MASS_MIN_KG)
    m_p_kg: float | None = _positive(
        limits.MASS_MAX_KG, "pendulum (arm + payload) mass [kg]", limits.MASS_MIN_KG)
    l_m: float | None = _positive(
        limits.LENGTH_MAX_M, "pendulum length, pivot to CoM [m]", limits.LENGTH_MIN_M)
    g_mps2: float | None = _positive(
        limits.G_MAX_MPS2, "gravitational acceleration [m/s^2]", limits.G_MIN_MPS2)
    half_span_pitch_m: float | None = _positive(
        limits.HALF_SPAN_MAX_M, "front-rear half span of the support polygon [m]",
        limits.HALF_SPAN_MIN_M)
    half_span_roll_m: float | None = _positive(
        limits.HALF_SPAN_MAX_M, "left-right half span of the support polygon [m]",
        limits.HALF_SPAN_MIN_M)


class AxisIn(BaseModel):
    """One axis' LQR weights and velocity command; any left out take the defaults."""

    model_config = _STRICT
    Q: StateWeight | None = Field(default=None, description="3x3 state weight, symmetric PSD")
    R: InputWeight | None = Field(default=None, description="2x2 input weight, symmetric PD")
    v_des: Command | None = Field(default=None, description="velocity command as breakpoints "
                                  "[[t_s, v_mps], ...]; see the array's own description")


class ScenarioIn(BaseModel):
    """A run request: every field optional; missing ones come from ``preset``, then defaults."""

    model_config = _STRICT
    preset: PresetName | None = Field(default=None, description="name from GET /api/v1/presets")
    plant: PlantIn | None = Field(default=None, description="plant parameters to override")
    pitch: AxisIn | None = Field(default=None, description="pitch (forward, x) axis: weights "
                                                           "and velocity command")
    roll: AxisIn | None = Field(default=None, description="roll (sideways, y) axis: weights "
                                                          "and velocity command")
    duration_s: float | None = _positive(
        limits.DURATION_MAX_S, f"simulated time [s]: a whole number of dt_s steps, at most "
                               f"{limits.SAMPLES_MAX} of them")
    dt_s: float | None = Field(default=None, ge=limits.DT_MIN_S, le=limits.DT_MAX_S,
                               strict=True, allow_inf_nan=False, description="sample time [s]")


def _doc(description: str) -> Any:
    return Field(description=description)


class Plant(BaseModel):
    """Complete plant parameters (see :class:`kdmr_core.plant.PlantParams`)."""

    model_config = _STRICT
    m_c_kg: float = _doc(f"cart (platform) mass [kg], [{limits.MASS_MIN_KG:g}, "
                         f"{limits.MASS_MAX_KG:g}]")
    m_p_kg: float = _doc(f"pendulum (arm + payload) mass [kg], [{limits.MASS_MIN_KG:g}, "
                         f"{limits.MASS_MAX_KG:g}]")
    l_m: float = _doc(f"pendulum length, pivot to CoM [m], [{limits.LENGTH_MIN_M:g}, "
                      f"{limits.LENGTH_MAX_M:g}]")
    g_mps2: float = _doc(f"gravitational acceleration [m/s^2], [{limits.G_MIN_MPS2:g}, "
                         f"{limits.G_MAX_MPS2:g}]")
    half_span_pitch_m: float = _doc("front-rear half span of the support polygon [m], "
                                    f"[{limits.HALF_SPAN_MIN_M:g}, {limits.HALF_SPAN_MAX_M:g}]")
    half_span_roll_m: float = _doc("left-right half span of the support polygon [m], "
                                   f"[{limits.HALF_SPAN_MIN_M:g}, {limits.HALF_SPAN_MAX_M:g}]")


class AxisScenario(BaseModel):
    """Complete weights and command of one axis."""

    model_config = _STRICT
    Q: list[list[float]] = _doc("3x3 state weight on [v_mps, phi_rad, phi_dot_radps], "
                                "symmetric PSD")
    R: list[list[float]] = _doc("2x2 input weight on [f_n, tau_nm], symmetric PD")
    v_des: list[tuple[float, float]] = _doc(
        "velocity command as breakpoints [[t_s, v_mps], ...]: zero before the first, each "
        f"held until the next; at most {limits.BREAKPOINTS_MAX}, |v| <= "
        f"{limits.SPEED_MAX_MPS:g} m/s")


class Scenario(BaseModel):
    """A complete scenario: everything a run depends on."""

    model_config = _STRICT
    preset: str | None = Field(default=None, description="preset the fields were filled from "
                                                         "(a label: not part of the run id)")
    plant: Plant
    pitch: AxisScenario
    roll: AxisScenario
    duration_s: float = _doc(f"simulated time [s], (0, {limits.DURATION_MAX_S:g}], a whole "
                             f"number of dt_s steps, at most {limits.SAMPLES_MAX} of them")
    dt_s: float = _doc(f"sample time [s], [{limits.DT_MIN_S:g}, {limits.DT_MAX_S:g}]")


MODEL1_Q = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
MODEL1_R = [[3e-5, 0.0], [0.0, 1e2]]  # eq. (22)
MODEL2_Q = MODEL1_Q
MODEL2_R = [[1e-5, 0.0], [0.0, 1e-5]]  # eq. (23)

#: name -> (what it is, the fields it sets). Applied over the defaults, under the request.
PRESETS: dict[str, tuple[str, dict[str, Any]]] = {
    "paper-fig5": (
        "Both panels of Fig. 5 at once (the default scenario): Model 1 on pitch with a "
        "3.5 m/s step at 1 s, Model 2 on roll with a 1 m/s step at 1 s.",
        {},
    ),
    "fixed-zmp": (
        "Model 1 weights (eq. 22) on both axes: force cheap, torque dear; ZMP held at the "
        "pivot, velocity reverses first.",
        {"pitch": {"Q": MODEL1_Q, "R": MODEL1_R}, "roll": {"Q": MODEL1_Q, "R": MODEL1_R}},
    ),
    "relaxed-zmp": (
        "Model 2 weights (eq. 23) on both axes: force and torque equally cheap; no reverse "
        "action, the ZMP moves inside the polygon.",
        {"pitch": {"Q": MODEL2_Q, "R": MODEL2_R}, "roll": {"Q": MODEL2_Q, "R": MODEL2_R}},
    ),
    "paper-fig5-left": (
        "Fig. 5 left: Model 1 on the pitch axis, 3.5 m/s step at 1 s; roll at rest.",
        {"pitch": {"Q": MODEL1_Q, "R": MODEL1_R, "v_des": [[1.0, 3.5]]},
         "roll": {"v_des": []}, "duration_s": 6.0},
    ),
    "paper-fig5-right": (
        "Fig. 5 right: Model 2 on the roll axis, 1 m/s step at 1 s; pitch at rest.",
        {"roll": {"Q": MODEL2_Q, "R": MODEL2_R, "v_des": [[1.0, 1.0]]},
         "pitch": {"v_des": []}, "duration_s": 6.0},
    ),
    "paper-fig6": (
        "Fig. 6 experiment: fixed ZMP forward to 3.6 m/s, relaxed ZMP rotation at 0.8 m/s "
        "(at the arm); both commanded at 1 s and back to rest at 4 s (the paper gives no "
        "timing; these are our choice).",
        {"pitch": {"Q": MODEL1_Q, "R": MODEL1_R, "v_des": [[1.0, 3.6], [4.0, 0.0]]},
         "roll": {"Q": MODEL2_Q, "R": MODEL2_R, "v_des": [[1.0, 0.8], [4.0, 0.0]]},
         "duration_s": 8.0},
    ),
}


@lru_cache(maxsize=1)
def default_scenario() -> Scenario:
    """The default run: both panels of Fig. 5 at once, with the default plant.

    Pitch uses Model 1 (fixed ZMP) with a 3.5 m/s step at 1 s, roll uses Model 2 (relaxed
    ZMP) with a 1 m/s step at 1 s, 6 s at 1 ms.
    """
    from kdmr_core.defaults import default_plant  # defaults need the solver, which needs us

    return Scenario(
        plant=Plant(**default_plant().__dict__),
        pitch=AxisScenario(Q=MODEL1_Q, R=MODEL1_R, v_des=[(1.0, 3.5)]),
        roll=AxisScenario(Q=MODEL2_Q, R=MODEL2_R, v_des=[(1.0, 1.0)]),
        duration_s=6.0,
        dt_s=1e-3,
    )


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def resolve(request: ScenarioIn) -> Scenario:
    """Fill every missing field of ``request``: request over preset over defaults.

    Raises:
        ParameterError: unknown preset name.
    """
    full = default_scenario().model_dump()
    if request.preset is not None:
        if request.preset not in PRESETS:
            raise ParameterError(
                "preset", f"unknown preset {request.preset!r}; one of {sorted(PRESETS)}")
        full = _merge(full, PRESETS[request.preset][1])
    full = _merge(full, request.model_dump(exclude_none=True))
    scenario = Scenario.model_validate(full)
    check_cost(scenario)
    return scenario


def check_cost(scenario: Scenario) -> None:
    """Refuse a scenario whose number of time steps exceeds :data:`limits.SAMPLES_MAX`.

    Each bound alone (duration, dt) is in the schema; their ratio, which sets the cost, is
    checked here, where both are known (either may come from a preset or the defaults).

    Raises:
        ParameterError: naming ``duration_s``.
    """
    steps = scenario.duration_s / scenario.dt_s
    if steps > limits.SAMPLES_MAX + 0.5:
        raise ParameterError(
            "duration_s", f"duration_s / dt_s = {steps:.0f} time steps; at most "
                          f"{limits.SAMPLES_MAX} (shorten the run or raise dt_s)")


def canonical_json(scenario: Scenario) -> str:
    """The physics of a scenario as canonical JSON (sorted keys, no spaces, no preset label).

    Equal scenarios give equal text; the preset name is left out because it is only a label of
    where the values came from.
    """
    return json.dumps(scenario.model_dump(mode="json", exclude={"preset"}), sort_keys=True,
                      separators=(",", ":"))


#: Every id :func:`run_id` makes: 16 characters of lowercase RFC 4648 base32 (80 bits).
RUN_ID_LENGTH = 16
RUN_ID_PATTERN = r"^[a-z2-7]{16}$"


def run_id(scenario: Scenario, model_version: str) -> str:
    """Short URL-safe id from the full scenario and the model version (same in, same id).

    The first 80 bits of SHA-256 over the model version and :func:`canonical_json`, in
    lowercase base32 (matches :data:`RUN_ID_PATTERN`).
    """
    digest = hashlib.sha256(f"{model_version}\n{canonical_json(scenario)}".encode()).digest()
    return base64.b32encode(digest[:10]).decode().lower()
