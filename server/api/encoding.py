"""Responses serialized from their models: what the OpenAPI schema says is what is sent.

Every JSON route returns a :class:`ModelResponse` of its response model. The model is dumped
in Python mode (series stay numpy arrays) and encoded by orjson, which writes float64 arrays
straight from their buffers (far faster than the standard library on a run's series); floats
are written in their shortest round-trip form, as ``json.dumps`` writes them.
"""

from __future__ import annotations

from typing import Any

import orjson
from fastapi.responses import Response
from pydantic import BaseModel

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY


def encode(value: BaseModel | list[BaseModel] | dict[str, Any]) -> bytes:
    """JSON bytes of a model (or a list of models, or plain JSON data)."""
    if isinstance(value, BaseModel):
        data: Any = value.model_dump(mode="python")
    elif isinstance(value, list):
        data = [v.model_dump(mode="python") if isinstance(v, BaseModel) else v for v in value]
    else:
        data = value
    return orjson.dumps(data, option=_OPTIONS)


class ModelResponse(Response):
    """A JSON response rendered from a response model (see the module docstring)."""

    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        """Encode ``content`` (a model, a list of models or JSON data)."""
        return encode(content)
