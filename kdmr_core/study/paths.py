"""Scenario fields by path (``pitch.R[0][0]``, ``arm.payload_kg``), with their schema limits.

A path is dotted field names, then optional indices into an array field; a nullable number
(``pitch.f_max_n``, null meaning unlimited) varies as its number. Its limits are read
from the JSON schema of :class:`~kdmr_core.scenario.Scenario` (``minimum``, ``maximum``,
``exclusiveMinimum``, ``exclusiveMaximum``), the same schema the REST API publishes, so a
study cannot ask for a value a run would refuse.

Setting a value writes it into a run *request* (a ``POST /api/v1/runs`` body): a scalar
field is set alone (so ``plant.m_c_kg`` does not make ``plant.m_p_kg`` explicit, and the
pendulum keeps following the payload); an entry of an array field copies the whole array
from the request, else from the resolved base scenario, and sets the entry. An off-diagonal
entry of a field the schema marks ``symmetric`` (Q, R) sets its mirror too, so the matrix
stays symmetric.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass
from functools import cache
from typing import Any

from kdmr_core.errors import ParameterError
from kdmr_core.scenario import Scenario

_PATH = re.compile(r"^([a-z_][a-z0-9_]*(?:\.[a-z_][a-zA-Z0-9_]*)*)((?:\[\d{1,4}\])*)$",
                   re.IGNORECASE)


@dataclass(frozen=True)
class FieldPath:
    """A numeric scenario field or array entry, with its limits.

    Attributes:
        path: as written (``pitch.R[0][0]``).
        names: the dotted names (``("pitch", "R")``).
        indices: the indices into the array field (``(0, 0)``).
        minimum, maximum: inclusive limits (None: unbounded on that side).
        exclusive_minimum, exclusive_maximum: exclusive limits (None: none).
        symmetric: the array is a symmetric matrix: an off-diagonal entry sets its mirror.
        integer: the field takes whole numbers.
    """

    path: str
    names: tuple[str, ...]
    indices: tuple[int, ...]
    minimum: float | None
    maximum: float | None
    exclusive_minimum: float | None
    exclusive_maximum: float | None
    symmetric: bool
    integer: bool

    def check(self, value: float, field: str) -> None:
        """Refuse a value outside the field's limits, naming ``field``.

        Raises:
            ParameterError: naming ``field`` and the limit.
        """
        if not math.isfinite(value):
            raise ParameterError(field, f"must be finite, got {value!r}")
        if self.minimum is not None and value < self.minimum:
            raise ParameterError(field, f"{value:g} is below {self.path}'s minimum "
                                        f"{self.minimum:g}")
        if self.maximum is not None and value > self.maximum:
            raise ParameterError(field, f"{value:g} is above {self.path}'s maximum "
                                        f"{self.maximum:g}")
        if self.exclusive_minimum is not None and value <= self.exclusive_minimum:
            raise ParameterError(field, f"{value:g} must exceed {self.exclusive_minimum:g} "
                                        f"({self.path})")
        if self.exclusive_maximum is not None and value >= self.exclusive_maximum:
            raise ParameterError(field, f"{value:g} must be below {self.exclusive_maximum:g} "
                                        f"({self.path})")

    @property
    def mirror(self) -> tuple[int, ...] | None:
        """The indices of the mirrored entry of a symmetric matrix (None on the diagonal)."""
        if self.symmetric and len(self.indices) == 2 and self.indices[0] != self.indices[1]:
            return (self.indices[1], self.indices[0])
        return None


@cache
def _schema() -> dict[str, Any]:
    return Scenario.model_json_schema()


def _deref(node: dict[str, Any]) -> dict[str, Any]:
    while "$ref" in node:
        node = {**_schema()["$defs"][node["$ref"].rsplit("/", 1)[1]],
                **{k: v for k, v in node.items() if k != "$ref"}}
    return node


def field_path(path: str, field: str = "path") -> FieldPath:
    """Parse ``path`` and read its limits from the scenario schema.

    Raises:
        ParameterError: naming ``field``: malformed, unknown, not a number, or an index
            outside the array's fixed size.
    """
    match = _PATH.match(path) if isinstance(path, str) else None
    if match is None:
        raise ParameterError(field, f"{path!r} is not a field path like arm.payload_kg or "
                                    "pitch.R[0][0]")
    names = tuple(match.group(1).split("."))
    indices = tuple(int(i) for i in re.findall(r"\d+", match.group(2)))
    node = _schema()
    symmetric = False
    for name in names:
        props = _deref(node).get("properties", {})
        if name not in props or name == "preset":
            raise ParameterError(field, f"unknown field {name!r} in {path!r}; one of "
                                        f"{sorted(k for k in props if k != 'preset')}")
        node = _deref(props[name])
    symmetric = bool(node.get("symmetric", False))
    node = _deref(node)
    if indices and "anyOf" in node:  # a nullable array (pitch.K: null, the LQR design)
        arrays = [_deref(n) for n in node["anyOf"] if n.get("type") == "array"]
        node = arrays[0] if len(arrays) == 1 else node
    for depth, i in enumerate(indices):
        node = _deref(node)
        if node.get("type") != "array":
            raise ParameterError(field, f"{path!r}: index {depth + 1} goes into a number")
        size = node.get("maxItems")
        if "prefixItems" in node:
            size = len(node["prefixItems"])
        if size is not None and i >= size:
            raise ParameterError(field, f"{path!r}: index {i} is outside the array's "
                                        f"{size} entries")
        fixed = node.get("minItems") == node.get("maxItems") or "prefixItems" in node
        if not fixed and i >= 1000:
            raise ParameterError(field, f"{path!r}: index {i} is too large")
        node = node["prefixItems"][i] if "prefixItems" in node else node["items"]
    node = _deref(node)
    if "anyOf" in node:  # a nullable number (null: unlimited, e.g. pitch.f_max_n) varies its number
        numbers = [_deref(n) for n in node["anyOf"] if n.get("type") != "null"]
        node = numbers[0] if len(numbers) == 1 else node
    if node.get("type") not in ("number", "integer"):
        raise ParameterError(field, f"{path!r} is not a number field (it is "
                                    f"{node.get('type', 'an object')}); name one entry")
    return FieldPath(path, names, indices, node.get("minimum"), node.get("maximum"),
                     node.get("exclusiveMinimum"), node.get("exclusiveMaximum"), symmetric,
                     node.get("type") == "integer")


def set_values(request: dict[str, Any], base: dict[str, Any],
               values: dict[FieldPath, float]) -> dict[str, Any]:
    """A copy of run request ``request`` with each path set to its value.

    Args:
        request: a ``POST /api/v1/runs`` body (JSON form); not changed.
        base: the complete scenario ``request`` resolves to (JSON form), where an array
            field the request does not set is copied from.
        values: the value of each path.

    Raises:
        ParameterError: an index past the end of a variable-length array (``v_des``).
    """
    out = copy.deepcopy(request)
    for fp, value in values.items():
        node, full = out, base
        for name in fp.names[:-1]:
            node = node.setdefault(name, {})
            full = full[name]
        last = fp.names[-1]
        if not fp.indices:
            node[last] = value
            continue
        if last not in node:
            node[last] = copy.deepcopy(full[last])
        targets = [fp.indices] + ([fp.mirror] if fp.mirror else [])
        for idx in targets:
            arr = node[last]
            for i in idx[:-1]:
                arr = _entry(arr, i, fp)
            _entry(arr, idx[-1], fp)
            arr[idx[-1]] = value
    return out


def _entry(arr: Any, i: int, fp: FieldPath) -> Any:
    if arr is None:
        raise ParameterError(fp.path, f"the base scenario's {'.'.join(fp.names)} is null: "
                                      "give the whole matrix there to set its entries")
    if not isinstance(arr, list) or i >= len(arr):
        raise ParameterError(fp.path, f"index {i} is past the end of the base scenario's "
                                      "array")
    return arr[i]
