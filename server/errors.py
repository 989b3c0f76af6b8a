"""One mapping from errors to HTTP answers: bad input is 422 naming the field and the rule.

Unknown runs are 404 naming the id; a run store that fails (disk full, read-only, lock wait
timed out) is 503, and so is a server whose simulation slots and queue are full (both with
``Retry-After``). A body over the size limit is 413 (answered by
:mod:`server.body_limit` before the app runs). Every answer carries ``message`` and
``detail[*].field``; an unexpected failure is still 500, in the same shape.
"""

from __future__ import annotations

import logging

import pydantic
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from kdmr_core.errors import KdmrError, ParameterError
from server.admission import ServerBusyError
from server.store import RunConflictError, RunNotFoundError, StoreError
from server.store.studies import StudyNotFoundError
from server.studies.cluster import ClusterUnavailableError

log = logging.getLogger(__name__)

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


async def _validation_error(_: Request, exc: Exception) -> JSONResponse:
    """Request validation (FastAPI) and model validation inside the service (pydantic)."""
    assert isinstance(exc, RequestValidationError | pydantic.ValidationError)
    errors = []
    for err in exc.errors():
        # an unparsable body's location is (body, character offset): the field is the body
        field = "body" if err["type"] == "json_invalid" else _dotted(err.get("loc", ()))
        errors.append({"field": field, "loc": list(err.get("loc", ())), "msg": err["msg"],
                       "type": err["type"]})
    return _answer(422, errors)


async def _parameter_error(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ParameterError)
    return _answer(422, [{"field": exc.field, "loc": ["body", *exc.field.split(".")],
                          "msg": exc.rule, "type": exc.kind}])


async def _kdmr_error(_: Request, exc: Exception) -> JSONResponse:
    return _answer(422, [{"field": "body", "loc": ["body"], "msg": str(exc),
                          "type": "model_error"}])


async def _run_not_found(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RunNotFoundError | StudyNotFoundError)
    where = "query" if exc.field == "before" else "path"
    return _answer(404, [{"field": exc.field, "loc": [where, exc.field], "msg": str(exc),
                          "type": "not_found"}])


async def _run_conflict(_: Request, exc: Exception) -> JSONResponse:
    return _answer(409, [{"field": "body", "loc": ["body"], "msg": str(exc),
                          "type": "conflict"}])


async def _store_error(_: Request, exc: Exception) -> JSONResponse:
    return _retry_later(_answer(503, [{"field": "store", "loc": [], "msg": str(exc),
                                       "type": "store_error"}]))


async def _cluster_unavailable(_: Request, exc: Exception) -> JSONResponse:
    """An unreachable Dask scheduler: 503 naming it (``field`` scheduler)."""
    return _retry_later(_answer(503, [{"field": "scheduler", "loc": [], "msg": str(exc),
                                       "type": "cluster_unavailable"}]))


def _retry_later(answer: JSONResponse) -> JSONResponse:
    answer.headers["Retry-After"] = "5"
    return answer


async def _busy(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ServerBusyError)
    answer = _answer(503, [{"field": "server", "loc": [], "msg": str(exc), "type": "busy"}])
    answer.headers["Retry-After"] = str(exc.retry_after_s)
    return answer


async def _http_error(_: Request, exc: Exception) -> JSONResponse:
    """Starlette's own answers: unknown path 404, wrong method 405, unparsable body.

    A body FastAPI cannot parse (JSON nested too deeply, not UTF-8) is bad input like any
    other, so 422.
    """
    assert isinstance(exc, HTTPException)
    if exc.status_code == 400:
        return _answer(422, [{"field": "body", "loc": ["body"], "msg": f"{exc.detail} (JSON "
                              "nested too deeply, or not UTF-8)", "type": "body_unparsable"}])
    answer = _answer(exc.status_code, [{"field": "path" if exc.status_code in (404, 405)
                                        else "body", "loc": [], "msg": str(exc.detail),
                                        "type": "http_error"}])
    for name, value in (exc.headers or {}).items():
        answer.headers[name] = value
    return answer


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return _answer(500, [{"field": "server", "loc": [], "msg": "internal error (logged)",
                          "type": "internal"}])


def install_error_handlers(app: FastAPI) -> None:
    """Register the handlers; every answer carries ``message`` and ``detail[*].field``."""
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(pydantic.ValidationError, _validation_error)
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(ServerBusyError, _busy)
    app.add_exception_handler(Exception, _unexpected)
    app.add_exception_handler(ParameterError, _parameter_error)
    app.add_exception_handler(KdmrError, _kdmr_error)
    app.add_exception_handler(RunNotFoundError, _run_not_found)
    app.add_exception_handler(RunConflictError, _run_conflict)
    app.add_exception_handler(StoreError, _store_error)
    app.add_exception_handler(StudyNotFoundError, _run_not_found)
    app.add_exception_handler(ClusterUnavailableError, _cluster_unavailable)
