"""One mapping from errors to HTTP answers: bad input is 422 naming the field and the rule.

Unknown runs are 404 naming the id; a run store that fails (disk full, lock wait timed out)
is 503. Every answer carries ``message`` and ``detail[*].field``.
"""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from kdmr_core.errors import KdmrError, ParameterError
from server.store import RunConflictError, RunNotFoundError, StoreError

#: The first element of a FastAPI error location: where the field was, not part of its name.
_LOCATIONS = ("body", "query", "path")


def _dotted(loc: tuple[object, ...] | list[object]) -> str:
    parts = [str(p) for p in (loc[1:] if loc and loc[0] in _LOCATIONS else loc)]
    out = ""
    for p in parts:
        out += f"[{p}]" if p.isdigit() else (f".{p}" if out else p)
    return out or "body"


def _answer(status: int, errors: list[dict[str, object]]) -> JSONResponse:
    message = "; ".join(f"{e['field']}: {e['msg']}" for e in errors)
    return JSONResponse(status_code=status, content={"message": message, "detail": errors})


async def _validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
    errors = []
    for err in exc.errors():
        field = _dotted(err.get("loc", ()))
        errors.append({"field": field, "loc": list(err.get("loc", ())), "msg": err["msg"],
                       "type": err["type"]})
    return _answer(422, errors)


async def _parameter_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ParameterError)
    return _answer(422, [{"field": exc.field, "loc": ["body", *exc.field.split(".")],
                          "msg": exc.rule, "type": "parameter_error"}])


async def _kdmr_error(_: Request, exc: Exception) -> JSONResponse:
    return _answer(422, [{"field": "body", "loc": ["body"], "msg": str(exc),
                          "type": "model_error"}])


async def _run_not_found(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RunNotFoundError)
    where = "query" if exc.field == "before" else "path"
    return _answer(404, [{"field": exc.field, "loc": [where, exc.field], "msg": str(exc),
                          "type": "not_found"}])


async def _run_conflict(_: Request, exc: Exception) -> JSONResponse:
    return _answer(409, [{"field": "body", "loc": ["body"], "msg": str(exc),
                          "type": "conflict"}])


async def _store_error(_: Request, exc: Exception) -> JSONResponse:
    answer = _answer(503, [{"field": "store", "loc": [], "msg": str(exc),
                            "type": "store_error"}])
    answer.headers["Retry-After"] = "5"
    return answer


def install_error_handlers(app: FastAPI) -> None:
    """Register the handlers; every answer carries ``message`` and ``detail[*].field``."""
    app.add_exception_handler(RequestValidationError, _validation_error)  # type: ignore[arg-type]
    app.add_exception_handler(ParameterError, _parameter_error)
    app.add_exception_handler(KdmrError, _kdmr_error)
    app.add_exception_handler(RunNotFoundError, _run_not_found)
    app.add_exception_handler(RunConflictError, _run_conflict)
    app.add_exception_handler(StoreError, _store_error)
