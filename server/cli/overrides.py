"""``kdmr run --set PATH=VALUE``: change a scenario's fields on top of the file.

A path is a scenario field by its dotted name with optional indices (``pitch.R[0][0]``,
``arm.payload_kg``, ``pitch.nonlinear``, ``pitch.v_des``), as the study paths are; the value
is read as YAML (``1e-4``, ``true``, ``inertia_equivalent``, ``[[1.0, 2.5]]``). A number set
into a matrix entry goes through the study paths' setter (:func:`kdmr_core.study.paths
.set_values`): the array is copied from the file, else from the resolved scenario, and an
off-diagonal entry of Q or R sets its mirror too. The result is validated as a whole, so a
bad value is refused naming its field, exactly as the same change written in the file.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from kdmr_core.errors import ParameterError
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.study.paths import field_path, set_values
from server.scenario_files import validate_mapping, yaml_value

_ASSIGNMENT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_.]*(?:\[\d+\])*)\s*=(.*)$", re.DOTALL)


def parse_assignment(text: str) -> tuple[str, Any]:
    """``("pitch.R[0][0]", 0.0001)`` from ``"pitch.R[0][0]=1e-4"``.

    Raises:
        ParameterError: not ``PATH=VALUE`` (field ``--set``).
    """
    match = _ASSIGNMENT.match(text)
    if match is None:
        raise ParameterError("--set", f"{text!r} is not PATH=VALUE, e.g. pitch.R[0][0]=1e-4")
    try:
        return match.group(1), yaml_value(match.group(2).strip())
    except ValueError as exc:
        raise ParameterError(match.group(1), str(exc)) from exc


def apply_overrides(request: ScenarioIn, assignments: list[str]) -> ScenarioIn:
    """``request`` with each ``PATH=VALUE`` of ``assignments`` set, in order, validated.

    Raises:
        ParameterError: a malformed assignment, an unknown path, or a value its field
            refuses (named by its path).
    """
    if not assignments:
        return request
    data = request.model_dump(mode="json", exclude_unset=True)
    for text in assignments:
        path, value = parse_assignment(text)
        if "[" in path:  # an array entry: a number, through the study paths
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(path, f"an array entry takes a number, got {value!r}")
            base = resolve(validate_mapping(data, ScenarioIn)).model_dump(mode="json")
            data = set_values(data, base, {field_path(path, path): float(value)})
        else:
            data = _set_field(data, path.split("."), value)
    return validate_mapping(data, ScenarioIn)


def _set_field(data: dict[str, Any], names: list[str], value: Any) -> dict[str, Any]:
    out = copy.deepcopy(data)
    node = out
    for name in names[:-1]:
        child = node.setdefault(name, {})
        if not isinstance(child, dict):
            raise ParameterError(".".join(names), f"{name} is not a group of fields")
        node = child
    node[names[-1]] = value
    return out
