"""Scenario files (YAML or JSON) in the REST schema, and the YAML a tuned run exports.

A file holds the same object as a ``POST /api/v1/runs`` body; every field is optional; a
gains export (``kdmr-gains`` YAML or JSON) is read as the scenario it carries. YAML
numbers such as ``3e-5`` (no dot) are read as numbers, as a person writing weights expects
(PyYAML's YAML 1.1 rules would read them as text).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from kdmr_core.errors import ParameterError
from kdmr_core.scenario import Scenario, ScenarioIn

#: The ``format`` of a gains export (server/gains_export.py), which carries its scenario.
GAINS_FORMAT = "kdmr-gains"
M = TypeVar("M", bound=BaseModel)
SUFFIXES = (".yaml", ".yml", ".json")


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that also reads ``1e-5``-style numbers as floats."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def parse_scenario(text: str, suffix: str) -> ScenarioIn:
    """A run request from the text of a scenario file.

    Raises:
        ParameterError: unreadable text, or a field that breaks the schema (named).
    """
    return parse_document(text, suffix, ScenarioIn)


def parse_document(text: str, suffix: str, model: type[M]) -> M:
    """A ``model`` (a run request, a study spec) from YAML or JSON text.

    Raises:
        ParameterError: unreadable text, or a field that breaks the schema (named).
    """
    return validate_mapping(load_mapping(text, suffix), model)


def load_mapping(text: str, suffix: str) -> dict[str, Any]:
    """The object a YAML or JSON document holds (an empty document: ``{}``).

    A gains export (``format: kdmr-gains``) stands for the scenario it carries.

    Raises:
        ParameterError: unreadable text, or not one object (field ``file``).
    """
    try:
        data: Any = (json.loads(text, parse_constant=_reject_constant) if suffix == ".json"
                     else yaml.load(text, Loader=_Loader))  # noqa: S506 - a SafeLoader
    except (ValueError, yaml.YAMLError) as exc:
        raise ParameterError("file", f"is not valid {suffix.lstrip('.').upper()}: {exc}") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ParameterError("file", "must hold one object (a mapping of fields)")
    if data.get("format") == GAINS_FORMAT:
        # an exported controller carries the scenario it came from
        if not isinstance(data.get("scenario"), dict):
            raise ParameterError("scenario", f"a {GAINS_FORMAT} file must hold the scenario "
                                             "it was exported from (the YAML and JSON "
                                             "exports do)")
        data = data["scenario"]
    return data


def validate_mapping(data: dict[str, Any], model: type[M]) -> M:
    """``model`` from ``data``; the first field that breaks the schema is named.

    Raises:
        ParameterError: naming the field (dotted path) and the rule.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or "file"
        raise ParameterError(field, err["msg"]) from exc


def yaml_value(text: str) -> Any:
    """One value as YAML reads it (``1e-4`` a number, ``true`` a flag, ``[[1, 2]]`` a list)."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader
    except yaml.YAMLError as exc:
        raise ValueError(f"{text!r} is not a YAML value: {exc}") from exc


def read_scenario(path: Path) -> ScenarioIn:
    """A run request from a ``.yaml``, ``.yml`` or ``.json`` file.

    Raises:
        ParameterError: wrong suffix, unreadable file or a bad field (named).
    """
    return read_document(path, ScenarioIn)


def read_document(path: Path, model: type[M]) -> M:
    """A ``model`` from a ``.yaml``, ``.yml`` or ``.json`` file.

    Raises:
        ParameterError: wrong suffix, unreadable file or a bad field (named).
    """
    if path.suffix.lower() not in SUFFIXES:
        raise ParameterError("file", f"must end in one of {', '.join(SUFFIXES)}: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError("file", f"cannot be read: {exc}") from exc
    return parse_document(text, path.suffix.lower(), model)


def scenario_yaml(scenario: Scenario, comment: str = "") -> str:
    """A complete scenario as YAML that ``kdmr run`` reads back to the same run."""
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    body = yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False,
                          default_flow_style=None, width=100)
    return head + body
