"""Scenarios: what a run is made of, declared once, with defaults, presets and run ids.

Each concept is one model: :class:`~kdmr_core.plant.Plant`, :class:`AxisScenario`,
:class:`~kdmr_core.arm.settings.ArmScenario` and :class:`Scenario`. Their request forms
(``PlantIn``, ``AxisIn``, ``ArmIn``, ``ScenarioIn``) are derived from them
(:func:`kdmr_core.fields.partial`): the same fields and limits, each optional. A request
may leave out any field; :func:`resolve` fills it from the named preset, then from
:func:`default_scenario`, and returns a complete :class:`Scenario`. The same models serve the
REST API, the dashboard and scenario files.
"""

from __future__ import annotations

import base64
import hashlib
import json
from functools import lru_cache
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import AfterValidator, Field

from kdmr_core import limits
from kdmr_core.arm.params import pendulum_of_payload
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.defaults import default_plant
from kdmr_core.errors import ParameterError
from kdmr_core.fields import CoreModel, partial, quantity
from kdmr_core.plant import Plant
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R, PRESETS

Weight = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-limits.WEIGHT_ABS_MAX,
                                le=limits.WEIGHT_ABS_MAX)]
#: Q of eq. (19): 3x3 weight on [v_mps, phi_rad, phi_dot_radps]; symmetric PSD (checked).
#: The shapes are in the schema; symmetry and definiteness are checked by kdmr_core.lqr.
StateWeight = Annotated[list[Annotated[list[Weight], Field(min_length=3, max_length=3)]],
                        Field(min_length=3, max_length=3)]
#: R of eq. (19): 2x2 weight on [f_n, tau_nm]; symmetric PD (checked).
InputWeight = Annotated[list[Annotated[list[Weight], Field(min_length=2, max_length=2)]],
                        Field(min_length=2, max_length=2)]
#: A given gain K of u = K (x_d - x): 2x3, [f_n, tau_nm] from [v_mps, phi_rad, phi_dot_radps].
Gain = Annotated[list[Annotated[list[Annotated[float, Field(
    strict=True, allow_inf_nan=False, ge=-limits.GAIN_ABS_MAX, le=limits.GAIN_ABS_MAX)]],
    Field(min_length=3, max_length=3)]], Field(min_length=2, max_length=2)]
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


#: The name of a preset in :data:`PRESETS` (an enum in the schema).
PresetName = Annotated[str, Field(max_length=limits.PRESET_NAME_MAX,
                                  json_schema_extra={"enum": list(PRESETS)}),
                       AfterValidator(_known_preset)]


class AxisScenario(CoreModel):
    """One axis' LQR weights, velocity command, actuator limits and plant equations.

    ``f_max_n`` and ``tau_max_nm`` clip the LQR's force and torque (null: unlimited, the
    paper's idealization; JSON has no infinity); ``nonlinear`` runs the nonlinear pendulum
    beside the linear one with the same gains, limits and command (docs/model.md, 15).
    """

    Q: StateWeight = Field(description="3x3 state weight on [v_mps, phi_rad, phi_dot_radps], "
                                       "symmetric PSD", json_schema_extra={"symmetric": True})
    R: InputWeight = Field(description="2x2 input weight on [f_n, tau_nm], symmetric PD",
                           json_schema_extra={"symmetric": True})
    K: Gain | None = Field(
        default=None,
        description="the gain the controller runs, u = K (x_d - x), 2x3 ([f_n, tau_nm] from "
                    "[v_mps, phi_rad, phi_dot_radps]), instead of the LQR design of Q and R: "
                    "a gain from the robot's controller, or a study's nominal design run on a "
                    "changed robot; the lqr block then reports this gain (its poles on this "
                    "plant, its cost S for Q, R); continuous controller only; null: the LQR "
                    "design (docs/model.md, section 21)")
    v_des: Command = Field(description="velocity command as breakpoints [[t_s, v_mps], ...]; "
                                       "see the array's own description")
    f_max_n: float | None = quantity(
        "largest |f| the cart's drive delivers: the LQR's force is clipped to it; null: "
        "unlimited", "N", default=None, ge=0.0, le=limits.FORCE_LIMIT_MAX_N)
    tau_max_nm: float | None = quantity(
        "largest |tau| the arm applies at the pivot: the LQR's torque is clipped to it; null: "
        "unlimited", "N m", default=None, ge=0.0, le=limits.TORQUE_LIMIT_MAX_NM)
    nonlinear: bool = Field(default=False, strict=True,
                            description="also run the nonlinear cart + pendulum with the same "
                                        "gains, limits and command (series <axis>.nonlinear.*)")
    controller: Literal["continuous", "discrete"] = Field(
        default="continuous",
        description="the gain the simulation runs: continuous (eq. (21), the paper's) or the "
                    "discrete lqrd gain, sampled and held at control_rate_hz "
                    "(docs/model.md, section 19)")
    control_rate_hz: float = quantity(
        "the axis controller's rate: the period of the discrete gain (reported either way); "
        "for the discrete controller a whole multiple or a whole fraction of the simulation's "
        "rate (1 / dt_s, or the arm's control rate when faster)", "Hz", default=1000.0,
        ge=limits.AXIS_CONTROL_RATE_MIN_HZ, le=limits.CONTROL_RATE_MAX_HZ)
    settling_band: float = quantity(
        "settling band of the step metrics and the design's step: |v - v_des| within this "
        "fraction of the step size", "-", default=0.02, gt=0.0, le=limits.SETTLING_BAND_MAX)

    @property
    def limited(self) -> bool:
        """Whether either input is clipped (the run then goes through the time-stepped loop)."""
        return self.f_max_n is not None or self.tau_max_nm is not None

    @property
    def control_period_s(self) -> float:
        """Period of the discrete gain, 1 / control_rate_hz [s]."""
        return 1.0 / self.control_rate_hz


def _axis_description(axis: str) -> str:
    """What a scenario's axis section holds, for pitch and roll alike."""
    return f"{axis} axis: weights and velocity command"


class Scenario(CoreModel):
    """A complete scenario: everything a run depends on."""

    preset: str | None = Field(default=None, description="preset the fields were filled from "
                                                         "(a label: not part of the run id)")
    plant: Plant = Field(description="plant parameters (docs/model.md, section 5)")
    pitch: AxisScenario = Field(description=_axis_description("pitch (forward, x)"))
    roll: AxisScenario = Field(description=_axis_description("roll (sideways, y)"))
    arm: ArmScenario = Field(default=ArmScenario(),
                             description="the arm in the loop: CCT and wrist gains, model "
                                         "mismatch, motors, rate (docs/model.md, sections 6-9)")
    duration_s: float = quantity(
        f"simulated time: a whole number of dt_s steps, at most {limits.SAMPLES_MAX} of them",
        "s", default=6.0, gt=0.0, le=limits.DURATION_MAX_S)
    dt_s: float = quantity("sample time", "s", default=1e-3, ge=limits.DT_MIN_S,
                           le=limits.DT_MAX_S)


# The request forms, derived (type checkers see them as plain pydantic models).
if TYPE_CHECKING:
    from pydantic import BaseModel as ArmIn
    from pydantic import BaseModel as AxisIn
    from pydantic import BaseModel as PlantIn
    from pydantic import BaseModel as ScenarioIn
else:
    PlantIn = partial(Plant, "PlantIn", "Plant parameters; any left out take the defaults "
                                        "(docs/model.md).")
    AxisIn = partial(AxisScenario, "AxisIn", "One axis' LQR weights, velocity command, "
                                             "actuator limits and plant equations; any left "
                                             "out take the defaults.")
    ArmIn = partial(ArmScenario, "ArmIn", "The arm in the loop: CCT and wrist gains, model "
                                          "mismatch, motors, control rate. Any field left "
                                          "out takes the default (docs/model.md, sections "
                                          "6-9).")
    ScenarioIn = partial(
        Scenario, "ScenarioIn", "A run request: every field optional; missing ones come "
                                "from ``preset``, then the defaults.",
        preset=(PresetName | None, Field(default=None, description="name from GET "
                                                                   "/api/v1/presets")))


@lru_cache(maxsize=1)
def default_scenario() -> Scenario:
    """The default run: both panels of Fig. 5 at once, with the default plant.

    Pitch uses Model 1 (fixed ZMP) with a 3.5 m/s step at 1 s, roll uses Model 2 (relaxed
    ZMP) with a 1 m/s step at 1 s, 6 s at 1 ms; the arm at the paper's CCT gains, 1 kHz.
    """
    return Scenario(
        plant=default_plant(),
        pitch=AxisScenario(Q=MODEL1_Q, R=MODEL1_R, v_des=[(1.0, 3.5)]),
        roll=AxisScenario(Q=MODEL2_Q, R=MODEL2_R, v_des=[(1.0, 1.0)]),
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
    """Fill every missing field of a ``ScenarioIn``: request over preset over defaults.

    Raises:
        ParameterError: unknown preset name, or too many time steps.
    """
    given = request.model_dump(exclude_none=True)
    full = default_scenario().model_dump()
    explicit_plant = set(given.get("plant", {}))
    if (preset := given.get("preset")) is not None:
        if preset not in PRESETS:
            raise ParameterError("preset", f"unknown preset {preset!r}; one of {sorted(PRESETS)}")
        full = _merge(full, PRESETS[preset][1])
        explicit_plant |= set(PRESETS[preset][1].get("plant", {}))
    full = _merge(full, given)
    _pendulum_follows_payload(full, explicit_plant)
    scenario = Scenario.model_validate(full)
    check_cost(scenario)
    return scenario


def _pendulum_follows_payload(full: dict[str, Any], explicit: set[str]) -> None:
    """Set the plant's m_p and l from the arm's payload, unless the plant sets them.

    An explicit ``plant.m_p_kg`` or ``plant.l_m`` (in the request or its preset) wins; the
    one not given follows the payload (docs/model.md, section 16). m_c is not touched.
    """
    arm = full.get("arm", {})
    defaults = ArmScenario()
    payload = (arm.get("payload_kg", defaults.payload_kg),
               arm.get("payload_offset_m", defaults.payload_offset_m))
    if payload == (defaults.payload_kg, defaults.payload_offset_m):
        return  # the default plant already is the default payload's
    m_p, length = pendulum_of_payload(float(payload[0]), float(payload[1]))
    plant = dict(full["plant"])
    if "m_p_kg" not in explicit:
        plant["m_p_kg"] = m_p
    if "l_m" not in explicit:
        plant["l_m"] = length
    full["plant"] = plant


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


#: Fields added after model version 2 whose defaults leave every result unchanged: at their
#: defaults they are left out of the id, so the ids (and links) of earlier runs still hold.
_AXIS_NEUTRAL: dict[str, object] = {
    "controller": "continuous", "control_rate_hz": 1000.0, "settling_band": 0.02, "K": None}
ID_NEUTRAL_DEFAULTS: dict[str, dict[str, object]] = {
    "arm": {"payload_kg": 6.0, "payload_offset_m": 0.0},
    "pitch": _AXIS_NEUTRAL, "roll": _AXIS_NEUTRAL}


def canonical_json(scenario: Scenario) -> str:
    """The physics of a scenario as canonical JSON (sorted keys, no spaces, no preset label).

    Equal scenarios give equal text; the preset name is left out because it is only a label of
    where the values came from, and so are :data:`ID_NEUTRAL_DEFAULTS` at their defaults.
    """
    data = scenario.model_dump(mode="json", exclude={"preset"})
    for section, defaults in ID_NEUTRAL_DEFAULTS.items():
        for key, value in defaults.items():
            if data[section].get(key) == value:
                del data[section][key]
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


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
