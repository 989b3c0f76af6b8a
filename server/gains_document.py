"""The gains document: a tuned controller's gains, conventions, plant and arm, to render.

:class:`GainsDocument` holds everything a controller needs to run the design elsewhere: K
continuous and discrete per axis, the sign convention ``u = K (x_d - x)``, the state and input
order with units, each axis' control period and controller, Q, R, the plant, the arm's CCT and
wrist gains, the model version and (for YAML and JSON) the scenario. :mod:`server.gains_export`
renders it.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kdmr_core.arm.params import ArmParams
from kdmr_core.arrays import frozen
from kdmr_core.discrete import check_period, design_discrete_axis
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis, given_gain_design
from kdmr_core.pendulum_equivalent import axis_plant
from kdmr_core.plant import AXES, INPUT_NAMES, STATE_NAMES, Axis, Plant
from kdmr_core.run import MODEL_VERSION
from kdmr_core.scenario import Scenario
from server.scenario_files import GAINS_FORMAT

FORMAT_NAME = GAINS_FORMAT
FORMAT_VERSION = 1
SIGN_CONVENTION = "u = K (x_d - x), x_d = [v_des, 0, 0]"
STATE_UNITS = ("m/s", "rad", "rad/s")
INPUT_UNITS = ("N", "N m")
GAIN_UNITS = tuple(tuple(f"{u}/({x})" if "/" in x else f"{u}/{x}" for x in STATE_UNITS)
                   for u in INPUT_UNITS)
DISCRETIZATION = ("zero-order hold at control_period_s; K_discrete minimizes the continuous "
                  "cost int x'Qx + u'Ru dt over the sampled-data loop (MATLAB's lqrd)")
#: What phi, f and tau are on each axis (kdmr_core.plant).
FRAMES: dict[Axis, str] = {
    "pitch": "phi = rotation about +y (positive tilts the pendulum toward +x); f = f_x, "
             "tau = tau_y",
    "roll": "phi = rotation about +x (positive tilts the pendulum toward -y); f = f_y, "
            "tau = tau_x",
}
_ARM_KEY = re.compile(r"^[a-z][a-z0-9_]*$")
#: A model version goes into C and MATLAB strings and comments: keep it to these characters.
_VERSION = re.compile(r"^[A-Za-z0-9._+-]{1,64}$")


@dataclass(frozen=True)
class AxisGains:
    """One axis' weights and gains.

    Attributes:
        axis: ``"pitch"`` or ``"roll"``.
        Q: state weight (3 x 3); R: input weight (2 x 2).
        K_continuous: continuous LQR gain (2 x 3), eq. (21).
        K_discrete: the lqrd gain at ``control_period_s`` (2 x 3).
        control_period_s: this axis' control period [s].
        controller: the gain the scenario's simulation ran (``continuous`` or ``discrete``).
        gain: ``lqr`` (designed from Q, R) or ``given`` (the scenario's ``<axis>.K``: both
            gains are that K, the discrete one held at the period by emulation).
    """

    axis: Axis
    Q: np.ndarray
    R: np.ndarray
    K_continuous: np.ndarray
    K_discrete: np.ndarray
    control_period_s: float
    controller: str = "continuous"
    gain: str = "lqr"


@dataclass(frozen=True)
class DesignPlant:
    """The plant's numbers the designs depend on: eq. (1)'s masses, length, g, the spans.

    The scenario's floor, friction and pendulum choice are not controller parameters (the
    gains of the inertia-equivalent pendulum are designed on its own plant, docs/model.md 16).
    """

    m_c_kg: float
    m_p_kg: float
    l_m: float
    g_mps2: float
    half_span_pitch_m: float
    half_span_roll_m: float

    @classmethod
    def of(cls, plant: Plant) -> DesignPlant:
        """The numbers of ``plant``."""
        return cls(plant.m_c_kg, plant.m_p_kg, plant.l_m, plant.g_mps2, plant.half_span_pitch_m,
                   plant.half_span_roll_m)


@dataclass(frozen=True)
class GainsDocument:
    """A tuned controller, ready to render (see the module docstring).

    Attributes:
        model_version: :data:`kdmr_core.run.MODEL_VERSION` of the models used.
        control_period_s: period of the discrete gains of both axes [s]; None when the axes
            run at different rates (each axis has its own, ``AxisGains.control_period_s``).
        plant: the plant's numbers (:class:`DesignPlant`).
        pitch, roll: each axis' weights and gains.
        arm: the arm's settings (CCT and wrist gains, ...) as sorted (name, value) pairs.
        scenario: the complete scenario the gains come from (JSON data), when known: the
            YAML and JSON exports carry it, so ``kdmr run`` reads them back to the same run.
    """

    model_version: str
    control_period_s: float | None
    plant: DesignPlant
    pitch: AxisGains
    roll: AxisGains
    arm: tuple[tuple[str, float | bool], ...]
    scenario: Mapping[str, Any] | None = None

    @property
    def axes(self) -> tuple[AxisGains, AxisGains]:
        """(pitch, roll)."""
        return self.pitch, self.roll

    def to_dict(self) -> dict[str, Any]:
        """The document as plain Python values (the JSON and YAML structure)."""
        out = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "model_version": self.model_version,
            "sign_convention": SIGN_CONVENTION,
            "state_order": list(STATE_NAMES),
            "state_units": list(STATE_UNITS),
            "input_order": list(INPUT_NAMES),
            "input_units": list(INPUT_UNITS),
            "gain_units": [list(row) for row in GAIN_UNITS],
            "control_period_s": self.control_period_s,
            "discretization": DISCRETIZATION,
            "plant": {k: float(v) for k, v in self.plant.__dict__.items()},
            "axes": {g.axis: {"frame": FRAMES[g.axis], "Q": g.Q.tolist(), "R": g.R.tolist(),
                              "K_continuous": g.K_continuous.tolist(),
                              "K_discrete": g.K_discrete.tolist(),
                              "control_period_s": g.control_period_s,
                              "controller": g.controller, "gain": g.gain}
                     for g in self.axes},
            "arm": dict(self.arm),
        }
        if self.scenario is not None:
            out["scenario"] = dict(self.scenario)
        return out


def _arm_settings(arm: Mapping[str, object]) -> tuple[tuple[str, float | bool], ...]:
    out: list[tuple[str, float | bool]] = []
    for key, value in arm.items():
        if not isinstance(key, str) or not _ARM_KEY.match(key):
            raise ParameterError(f"arm.{key}", "must be a lower-case identifier "
                                               "([a-z][a-z0-9_]*)")
        if isinstance(value, bool):
            out.append((key, value))
        elif isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value):
            out.append((key, float(value)))
        else:
            raise ParameterError(f"arm.{key}", f"must be a finite number or a boolean, "
                                               f"got {value!r}")
    return tuple(sorted(out))


def build_gains_document(plant: Plant, weights: Mapping[str, tuple[object, object]],
                         control_period_s: float | Mapping[str, float],
                         arm: Mapping[str, object], model_version: str = MODEL_VERSION,
                         controllers: Mapping[str, str] | None = None,
                         scenario: Mapping[str, Any] | None = None,
                         arm_params: ArmParams | None = None,
                         given: Mapping[str, object] | None = None) -> GainsDocument:
    """Design both axes (continuous and discrete) and collect the document.

    An axis in ``given`` (its ``K``, a run's ``<axis>.K``) runs that gain instead of its LQR
    design: both of its gains are the given one (the discrete controller holds it at the
    period, by emulation), since that is what the scenario ran.

    Args:
        plant: the plant parameters.
        weights: ``{"pitch": (Q, R), "roll": (Q, R)}``.
        control_period_s: the controller's period [s], one for both axes or one per axis.
        arm: the arm's settings as a plain dict, e.g. ``ArmScenario(...).model_dump()``.
        model_version: the models' version.
        controllers: the gain each axis' simulation ran (default ``continuous``).
        given: each axis' given gain ``K`` or None (its LQR design).
        scenario: the complete scenario as JSON data, to carry along (YAML, JSON).
        arm_params: the arm (its payload), for the inertia-equivalent pendulum's plant.

    Raises:
        ParameterError: a missing axis, bad weights or period, a bad arm setting or model
            version.
    """
    if not isinstance(model_version, str) or not _VERSION.match(model_version):
        raise ParameterError("model_version", "must be 1-64 characters of [A-Za-z0-9._+-]")
    axes = []
    for axis in AXES:
        if axis not in weights:
            raise ParameterError(axis, "the weights (Q, R) of both axes are needed")
        Q, R = weights[axis]
        if isinstance(control_period_s, Mapping):
            field = f"{axis}.control_period_s"
            dt = check_period(control_period_s.get(axis), field)
        else:
            field = "control_period_s"
            dt = check_period(control_period_s, field)
        model = axis_plant(plant, axis, arm_params or ArmParams())
        if given is not None and given.get(axis) is not None:
            K = given_gain_design(model, axis, given[axis], Q, R).K
            K_discrete = K
        else:
            K = design_axis(model, axis, Q, R).K
            K_discrete = design_discrete_axis(model, axis, Q, R, dt, field_dt=field,
                                              checked=True).K
        axes.append(AxisGains(axis, frozen(np.asarray(Q, dtype=float)),
                              frozen(np.asarray(R, dtype=float)), K, K_discrete, dt,
                              (controllers or {}).get(axis, "continuous"),
                              "lqr" if given is None or given.get(axis) is None else "given"))
    common = axes[0].control_period_s if (axes[0].control_period_s
                                          == axes[1].control_period_s) else None
    return GainsDocument(model_version, common, DesignPlant.of(plant), axes[0], axes[1],
                         _arm_settings(arm), scenario)


def scenario_gains_document(scenario: Scenario,
                            model_version: str = MODEL_VERSION) -> GainsDocument:
    """The document of a complete scenario: its weights, rates, controllers, plant and arm.

    Each axis' discrete gain is at its own ``control_rate_hz``; the scenario travels along.
    """
    axes = {axis: getattr(scenario, axis) for axis in AXES}
    return build_gains_document(
        scenario.plant, {a: (s.Q, s.R) for a, s in axes.items()},
        {a: s.control_period_s for a, s in axes.items()}, scenario.arm.model_dump(),
        model_version, controllers={a: s.controller for a, s in axes.items()},
        scenario=scenario.model_dump(mode="json"), arm_params=scenario.arm.arm_params,
        given={a: s.K for a, s in axes.items()})
