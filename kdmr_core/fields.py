"""Scenario fields declared once: each concept is one model, its request form is derived.

A concept (the plant, an axis, the arm, the scenario) is one :class:`CoreModel`: every field
with its type, unit (in its name and description), limits and default. From it follow

* the resolved model itself (the core's parameters and the REST response body), and
* its request form, :func:`partial`: the same fields and limits, each optional (``None``
  means "take it from the preset, then the defaults"), nested concepts partial too.

So a field is written in one place, and the request schema, the checks, the core and the
response cannot drift apart.
"""

from __future__ import annotations

import copy
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from kdmr_core.errors import ParameterError


def dotted(loc: tuple[Any, ...] | list[Any]) -> str:
    """A validation error location as a field path: ``("pitch", "Q", 0)`` -> ``pitch.Q[0]``."""
    out = ""
    for part in loc:
        text = str(part)
        out += f"[{text}]" if isinstance(part, int) or text.isdigit() else (
            f".{text}" if out else text)
    return out


class CoreModel(BaseModel):
    """A complete, immutable set of parameters; unknown fields are refused.

    Built directly (``Plant(m_c_kg=...)``), a broken rule raises
    :class:`~kdmr_core.errors.ParameterError` naming the field, like every other check of
    the core; ``model_validate`` raises pydantic's ``ValidationError`` (the REST layer maps
    both to 422).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            err = exc.errors()[0]
            raise ParameterError(dotted(err["loc"]) or type(self).__name__, err["msg"]) from None


def quantity(description: str, unit: str, *, default: Any = ..., ge: float | None = None,
             gt: float | None = None, le: float | None = None, **extra: Any) -> Any:
    """A finite JSON number (not a string or boolean) with its unit and limits.

    Args:
        description: what it is, in words.
        unit: its unit, written after the description in brackets (``"-"`` for none).
        default: its default; leave out for a field every complete model must set.
        ge: inclusive lower limit (written into the schema, so into /docs, and checked).
        gt: exclusive lower limit.
        le: inclusive upper limit.
        extra: more ``Field`` arguments (e.g. ``json_schema_extra``).
    """
    return Field(default, description=f"{description} [{unit}]", strict=True,
                 allow_inf_nan=False, ge=ge, gt=gt, le=le, **extra)


#: model -> its request form, for nested concepts (filled by :func:`partial`).
_PARTIALS: dict[type[BaseModel], type[BaseModel]] = {}


def partial(model: type[BaseModel], name: str, doc: str,
            **more: tuple[Any, Any]) -> type[BaseModel]:
    """The request form of ``model``: every field optional, the limits unchanged.

    Nested concepts become their own request forms (made by earlier calls); ``more`` adds
    request-only fields, first, as ``name=(type, Field(...))`` (e.g. a preset name).
    """
    fields: dict[str, Any] = dict(more)
    for field_name, info in model.model_fields.items():
        if field_name in more:
            continue
        annotation: Any = info.annotation
        if isinstance(annotation, type) and annotation in _PARTIALS:
            annotation = _PARTIALS[annotation]
        optional = copy.copy(info)
        optional.default, optional.default_factory = None, None
        fields[field_name] = (annotation | None, optional)
    form = create_model(name, __config__=ConfigDict(extra="forbid"), __doc__=doc,
                        __module__=model.__module__, **fields)
    _PARTIALS[model] = form
    return form
