"""The Study tab's set-up form: the current sliders as the base, and a study spec from it.

The form names scenario fields by the path a study uses (``pitch.R[0][0]``, ``arm.kp_x``);
the design parameters are the tuning sliders (:class:`~web.controls.Controls`), each range a
decade either side of the slider's value by default (log scale, within the field's limits);
the uncertain parameters are the payload, the masses and the model mismatch. The spec goes to
:func:`kdmr_core.study.spec.plan` unchanged, so a bad choice is refused there, naming the
field.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import viser

from kdmr_core import AXES, Scenario, ScenarioIn
from kdmr_core.arm.params import pendulum_of_payload
from kdmr_core.study.goals import Constraint, Objective
from kdmr_core.study.paths import FieldPath, field_path
from kdmr_core.study.spec import DesignParameter, Robust, StudySpec, UncertainParameter
from kdmr_core.study.stats import numeric_metrics
from web.controls import Q_LABELS, R_LABELS, Controls

NONE = "(none)"
KINDS = ("robustness", "sweep", "tune")
ROWS = 3
#: The uncertain parameters offered, each with its default range: (label, path, how).
#: ``how`` is ``("abs", low, high)`` or ``("rel", fraction)``: ± that fraction of the
#: slider's value.
UNCERTAIN: tuple[tuple[str, str, tuple[Any, ...]], ...] = (
    ("payload [kg]", "arm.payload_kg", ("abs", 0.0, 10.0)),
    ("payload offset [m]", "arm.payload_offset_m", ("abs", -0.05, 0.05)),
    ("m_c [kg]", "plant.m_c_kg", ("rel", 0.2)),
    ("M^ / M [-]", "arm.mismatch_m", ("rel", 0.2)),
    ("V^ / V [-]", "arm.mismatch_v", ("rel", 0.2)),
    ("G^ / G [-]", "arm.mismatch_g", ("rel", 0.2)),
)
#: The robustness study a new user starts from (README, "Study tab"): payload, cart mass
#: and inertia mismatch.
DEFAULT_UNCERTAIN = ("payload [kg]", "m_c [kg]", "M^ / M [-]")
DEFAULT_SAMPLES = 128


@dataclass(frozen=True)
class ConstraintChoice:
    """A constraint the form offers: a checkbox and its bound."""

    label: str
    build: Callable[[float], list[Constraint]]
    value: float | None  # None: a flag constraint without a number
    on: bool


#: The gains a member with uncertain values runs (``StudySpec.gains``), the default first.
GAINS = ("nominal", "redesigned")


def _ee_error(limit_mm: float) -> list[Constraint]:
    return [Constraint(metric=f"arm.ee_error_peak_{c}_m", op="<=", value=limit_mm / 1000.0)
            for c in "xyz"]


CONSTRAINTS = (
    ConstraintChoice("floor ZMP margin ≥ [-]", lambda v: [Constraint(
        metric="arm.zmp_floor_margin_min_norm", op=">=", value=v)], 0.3, True),
    ConstraintChoice("peak |a| ≤ [g]", lambda v: [Constraint(
        metric="pitch.peak_accel_g", op="<=", value=v)], 0.5, False),
    ConstraintChoice("within the supply voltage", lambda _: [Constraint(
        metric="arm.voltage_limit_exceeded", op="==", value=False)], None, True),
    ConstraintChoice("EE error ≤ [mm]", _ee_error, 5.0, False),
    ConstraintChoice("no divergence", lambda _: [Constraint(
        metric="arm.status", op="==", value="ok")], None, True),
)


def study_base(request: ScenarioIn) -> ScenarioIn:
    """The sliders' scenario as a study's base, with the pendulum following the payload.

    The sliders hold every field, ``plant.m_p_kg`` and ``plant.l_m`` too, and an explicit
    one wins over the payload (docs/model.md, section 17), so a study of the payload would
    keep the pendulum fixed. Each of the two is left out when it is the value the payload
    gives (the sliders have not been moved off it); the base then resolves to the very same
    scenario, and a member with another payload gets that payload's pendulum.
    """
    body = request.model_dump(mode="json", exclude_none=True)
    arm, plant = body.get("arm", {}), dict(body.get("plant", {}))
    m_p, length = pendulum_of_payload(float(arm.get("payload_kg", 6.0)),
                                      float(arm.get("payload_offset_m", 0.0)))
    for name, derived in (("m_p_kg", m_p), ("l_m", length)):
        if name in plant and math.isclose(float(plant[name]), derived, rel_tol=1e-12):
            del plant[name]
    body["plant"] = plant
    return ScenarioIn.model_validate(body)


def slider_paths(controls: Controls) -> dict[str, str]:
    """Label -> study path of every tuning slider that is one scenario number."""
    out: dict[str, str] = {}
    for axis in AXES:
        for i, label in enumerate(Q_LABELS):
            out[f"{axis} {label}"] = f"{axis}.Q[{i}][{i}]"
        for i, label in enumerate(R_LABELS):
            out[f"{axis} {label}"] = f"{axis}.R[{i}][{i}]"
    for (section, name), handle in controls.scalars.items():
        out[handle.label.replace("log10 ", "")] = f"{section}.{name}"
    return out


def path_value(scenario: dict[str, Any], fp: FieldPath) -> float:
    """The value of ``fp`` in a complete scenario (JSON form)."""
    node: Any = scenario
    for name in fp.names:
        node = node[name]
    for i in fp.indices:
        node = node[i]
    return float(node)


def _inside(fp: FieldPath, value: float) -> float:
    low = fp.minimum if fp.minimum is not None else fp.exclusive_minimum
    high = fp.maximum if fp.maximum is not None else fp.exclusive_maximum
    if low is not None and value < low:
        return float(low)
    if high is not None and value > high:
        return float(high)
    return value


def decade_range(fp: FieldPath, value: float) -> tuple[float, float]:
    """A decade either side of ``value`` (1e-2 .. 1e2 for a zero weight), inside the limits."""
    low, high = (value / 10.0, value * 10.0) if value > 0 else (1e-2, 1e2)
    low, high = _inside(fp, low), _inside(fp, high)
    if fp.exclusive_minimum is not None and low <= fp.exclusive_minimum:
        low = value / 10.0 if value > 0 else 1e-2
    return low, high


def uncertain_range(how: tuple[Any, ...], fp: FieldPath, value: float) -> tuple[float, float]:
    """The default range of an uncertain parameter around the slider's ``value``."""
    if how[0] == "abs":
        return float(how[1]), float(how[2])
    return _inside(fp, value * (1 - how[1])), _inside(fp, value * (1 + how[1]))


class Row:
    """One parameter row: which field, and its range."""

    def __init__(self, gui: viser.GuiApi, name: str, options: tuple[str, ...],
                 initial: str = NONE) -> None:
        self.choice = gui.add_dropdown(name, options=(NONE, *options), initial_value=initial)
        self.low = gui.add_number(f"{name} low", 0.0, step=1e-6)
        self.high = gui.add_number(f"{name} high", 1.0, step=1e-6)


class StudyForm:
    """The set-up inputs of the Study tab (inside the caller's folder).

    Args:
        gui: the client's GUI.
        controls: the tuning sliders (the base scenario and the parameters' values).
        base: returns the complete scenario the sliders show (JSON form).
    """

    def __init__(self, gui: viser.GuiApi, controls: Controls,
                 base: Callable[[], Scenario]) -> None:
        self._base = base
        self._sliders = slider_paths(controls)
        self.kind = gui.add_dropdown("kind", KINDS, initial_value="robustness")
        self.samples = gui.add_number("samples", DEFAULT_SAMPLES, min=1, step=1,
                                      hint="members (sweep, robustness) or trials (tune)")
        self.grid = gui.add_checkbox("grid (sweep)", False,
                                     hint="a full grid of `samples` points per parameter")
        with gui.add_folder("Design parameters (sweep, tune)", expand_by_default=False):
            self.params = [Row(gui, f"param {i + 1}", tuple(self._sliders))
                           for i in range(ROWS)]
            self.log = gui.add_checkbox("log scale", True, hint="sample in log10 (low > 0)")
        with gui.add_folder("Uncertain parameters (robustness, tune)"):
            labels = tuple(label for label, _, _ in UNCERTAIN)
            self.uncertain = [Row(gui, f"uncertain {i + 1}", labels, DEFAULT_UNCERTAIN[i])
                              for i in range(ROWS)]
            self.draws = gui.add_number("robust draws (tune)", 8, min=1, step=1)
            self.gains = gui.add_dropdown(
                "gains", GAINS, initial_value=GAINS[0],
                hint="nominal: each member runs the design of the nominal robot (a controller "
                     "not told the truth); redesigned: designed again on each member's robot")
        with gui.add_folder("Objective and constraints", expand_by_default=False):
            metrics = numeric_metrics()
            self.objective = gui.add_dropdown("objective", (NONE, *metrics),
                                              initial_value=NONE)
            self.goal = gui.add_dropdown("goal", ("minimize", "maximize"))
            self.constraints = []
            for c in CONSTRAINTS:
                box = gui.add_checkbox(c.label, c.on)
                bound = gui.add_number(f"{c.label} bound", c.value) if c.value is not None \
                    else None
                self.constraints.append((c, box, bound))
        for row in self.params:
            row.choice.on_update(lambda e, r=row: self._fill_param(r) if e.client else None)
        for row in self.uncertain:
            row.choice.on_update(lambda e, r=row: self._fill_uncertain(r) if e.client else None)
        self.refresh_ranges()

    # -- defaults from the sliders ---------------------------------------------------------
    def refresh_ranges(self) -> None:
        """Fill every chosen row's range from the sliders' current values."""
        for row in self.params:
            self._fill_param(row)
        for row in self.uncertain:
            self._fill_uncertain(row)

    def _fill_param(self, row: Row) -> None:
        if row.choice.value == NONE:
            return
        fp = field_path(self._sliders[row.choice.value])
        row.low.value, row.high.value = decade_range(
            fp, path_value(self._base().model_dump(mode="json"), fp))

    def _fill_uncertain(self, row: Row) -> None:
        found = next((u for u in UNCERTAIN if u[0] == row.choice.value), None)
        if found is None:
            return
        fp = field_path(found[1])
        value = path_value(self._base().model_dump(mode="json"), fp)
        row.low.value, row.high.value = uncertain_range(found[2], fp, value)

    # -- the spec --------------------------------------------------------------------------
    def spec(self, base: ScenarioIn, seed: int = 0) -> StudySpec:
        """The study the form describes, on ``base`` (the sliders' scenario).

        Raises:
            pydantic.ValidationError, ParameterError: as the spec's own checks do.
        """
        kind = self.kind.value
        n = int(self.samples.value)
        params = [DesignParameter(path=self._sliders[r.choice.value], low=float(r.low.value),
                                  high=float(r.high.value),
                                  scale="log" if self.log.value else "linear")
                  for r in self.params if r.choice.value != NONE] if kind != "robustness" else []
        paths = {label: path for label, path, _ in UNCERTAIN}
        uncertain = [UncertainParameter(path=paths[r.choice.value], dist="uniform",
                                        low=float(r.low.value), high=float(r.high.value))
                     for r in self.uncertain if r.choice.value != NONE] if kind != "sweep" \
            else []
        constraints = [k for c, box, bound in self.constraints if box.value
                       for k in c.build(float(bound.value) if bound is not None else 0.0)]
        objective = None if self.objective.value == NONE else Objective(
            metric=self.objective.value, goal=self.goal.value)
        body: dict[str, Any] = {
            "kind": kind, "base": study_base(base), "parameters": params, "uncertain": uncertain,
            "constraints": constraints, "objective": objective, "seed": seed,
            "gains": self.gains.value}
        if kind == "sweep" and self.grid.value:
            body["grid"] = [n] * len(params)
        else:
            body["samples"] = n
        if kind == "tune" and uncertain:
            body["robust"] = Robust(samples=int(self.draws.value), reduce="worst")
        return StudySpec.model_validate(body)
