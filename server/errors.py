"""One mapping from errors to HTTP answers, as RFC 9457 problem details.

Bad input is 422 naming the field and the rule; an unknown run is 404 naming the id, a deleted
one 410 saying when it was deleted; a run store that fails (disk full, read-only, lock wait
timed out) is 503, and so is a server whose simulation slots and queue are full (both with
``Retry-After``). A body over the size limit is 413 (answered by :mod:`server.body_limit`
before the app runs). Every answer is ``application/problem+json`` with ``type``, ``title``,
``status``, ``detail``, ``instance``, and ``errors[*].field`` (``server.schemas.ErrorOut``);
an unexpected failure is still 500, in the same shape, and its cause is logged, not sent.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping, Sequence
from typing import Any

import pydantic
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from kdmr_core.errors import KdmrError, ParameterError
from kdmr_core.fields import dotted
from server.admission import ServerBusyError
from server.store import RunConflictError, RunGoneError, RunNotFoundError, StoreError
from server.store.studies import StudyNotFoundError
from server.studies.cluster import ClusterUnavailableError

log = logging.getLogger(__name__)

PROBLEM_JSON = "application/problem+json"
#: Titles of the kinds of problem (the ``type`` URI is ``urn:kdmr:problem:<kind>``).
TITLES: Mapping[str, str] = {
    "validation_error": "The request is not valid",
    "parameter_error": "A parameter breaks a rule",
    "numerical_error": "The parameters cannot be computed accurately",
    "model_error": "The model refused the request",
    "not_found": "Not found",
    "gone": "Deleted: the run was stored, then deleted",
    "conflict": "Conflict with a stored run",
    "store_error": "The run store cannot be used",
    "cluster_unavailable": "The study cluster cannot be reached",
    "busy": "The server is busy",
    "too_large": "The request body is too large",
    "http_error": "HTTP error",
    "internal": "Internal error",
}

#: The first element of a FastAPI error location: where the field was, not part of its name.
_LOCATIONS = ("body", "query", "path")


def problem(status: int, kind: str, errors: Sequence[Mapping[str, Any]],
            instance: str) -> dict[str, Any]:
    """The problem-details body of an error answer (see the module docstring)."""
    detail = "; ".join(f"{e['field']}: {e['msg']}" for e in errors)
    return {"type": f"urn:kdmr:problem:{kind}", "title": TITLES.get(kind, TITLES["http_error"]),
            "status": status, "detail": detail, "instance": instance, "message": detail,
            "errors": list(errors)}


def problem_bytes(status: int, kind: str, errors: Sequence[Mapping[str, Any]],
                  instance: str) -> bytes:
    """:func:`problem` as JSON bytes, for answers made outside the app (the body limit)."""
    return json.dumps(problem(status, kind, errors, instance)).encode()


def _instance(request: Request) -> str:
    query = request.url.query
    return request.url.path + (f"?{query}" if query else "")


def _answer(request: Request, status: int, kind: str, errors: list[dict[str, Any]],
            headers: Mapping[str, str] | None = None) -> JSONResponse:
    return JSONResponse(problem(status, kind, errors, _instance(request)), status_code=status,
                        media_type=PROBLEM_JSON, headers=dict(headers or {}))


def _field(loc: Sequence[object]) -> str:
    return dotted(list(loc[1:] if loc and loc[0] in _LOCATIONS else loc)) or "body"


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    """Request validation (FastAPI) and model validation inside the service (pydantic)."""
    assert isinstance(exc, RequestValidationError | pydantic.ValidationError)
    errors = []
    for err in exc.errors():
        # an unparsable body's location is (body, character offset): the field is the body
        field = "body" if err["type"] == "json_invalid" else _field(err.get("loc", ()))
        errors.append({"field": field, "loc": list(err.get("loc", ())), "msg": err["msg"],
                       "type": err["type"]})
    return _answer(request, 422, "validation_error", errors)


async def _parameter_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ParameterError)
    return _answer(request, 422, exc.kind, [{
        "field": exc.field, "loc": ["body", *exc.field.split(".")], "msg": exc.rule,
        "type": exc.kind}])


async def _kdmr_error(request: Request, exc: Exception) -> JSONResponse:
    return _answer(request, 422, "model_error", [{"field": "body", "loc": ["body"],
                                                  "msg": str(exc), "type": "model_error"}])


async def _run_not_found(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RunNotFoundError | StudyNotFoundError)
    where = "query" if exc.field == "before" else "path"
    return _answer(request, 404, "not_found", [{"field": exc.field, "loc": [where, exc.field],
                                                "msg": str(exc), "type": "not_found"}])


async def _run_gone(request: Request, exc: Exception) -> JSONResponse:
    """A deleted run: 410 naming the id and when it was deleted (its tombstone)."""
    assert isinstance(exc, RunGoneError)
    return _answer(request, 410, "gone", [{"field": exc.field, "loc": ["path", exc.field],
                                           "msg": str(exc), "type": "gone"}])


async def _run_conflict(request: Request, exc: Exception) -> JSONResponse:
    return _answer(request, 409, "conflict", [{"field": "body", "loc": ["body"],
                                               "msg": str(exc), "type": "conflict"}])


async def _store_error(request: Request, exc: Exception) -> JSONResponse:
    return _answer(request, 503, "store_error", [{"field": "store", "loc": [], "msg": str(exc),
                                                  "type": "store_error"}],
                   {"Retry-After": "5"})


async def _cluster_unavailable(request: Request, exc: Exception) -> JSONResponse:
    """An unreachable Dask scheduler: 503 naming it (``field`` scheduler)."""
    return _answer(request, 503, "cluster_unavailable", [{
        "field": "scheduler", "loc": [], "msg": str(exc), "type": "cluster_unavailable"}],
        {"Retry-After": "5"})


async def _busy(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ServerBusyError)
    return _answer(request, 503, "busy", [{"field": "server", "loc": [], "msg": str(exc),
                                           "type": "busy"}],
                   {"Retry-After": str(exc.retry_after_s)})


async def _http_error(request: Request, exc: Exception) -> JSONResponse:
    """Starlette's own answers: unknown path 404, wrong method 405, unparsable body.

    A body FastAPI cannot parse (JSON nested too deeply, not UTF-8) is bad input like any
    other, so 422.
    """
    assert isinstance(exc, HTTPException)
    if exc.status_code == 400:
        return _answer(request, 422, "validation_error", [{
            "field": "body", "loc": ["body"], "type": "body_unparsable",
            "msg": f"{exc.detail} (JSON nested too deeply, or not UTF-8)"}])
    field = "path" if exc.status_code in (404, 405) else "body"
    kind = "not_found" if exc.status_code == 404 else "http_error"
    return _answer(request, exc.status_code, kind, [{
        "field": field, "loc": [], "msg": str(exc.detail), "type": "http_error"}], exc.headers)


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return _answer(request, 500, "internal", [{"field": "server", "loc": [],
                                               "msg": "internal error (logged)",
                                               "type": "internal"}])


def document_problems(app: FastAPI) -> None:
    """Let the OpenAPI schema say what is sent: error bodies as ``application/problem+json``."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = generate()
            for operations in schema.get("paths", {}).values():
                for operation in operations.values():
                    for code, response in operation.get("responses", {}).items():
                        content = response.get("content", {})
                        if code.isdigit() and int(code) >= 400 and "application/json" in content:
                            content[PROBLEM_JSON] = content.pop("application/json")
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


def install_error_handlers(app: FastAPI) -> None:
    """Register the handlers; every answer is problem+json with ``errors[*].field``."""
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(pydantic.ValidationError, _validation_error)
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(ServerBusyError, _busy)
    app.add_exception_handler(Exception, _unexpected)
    app.add_exception_handler(ParameterError, _parameter_error)
    app.add_exception_handler(KdmrError, _kdmr_error)
    app.add_exception_handler(RunNotFoundError, _run_not_found)
    app.add_exception_handler(RunGoneError, _run_gone)
    app.add_exception_handler(RunConflictError, _run_conflict)
    app.add_exception_handler(StoreError, _store_error)
    app.add_exception_handler(StudyNotFoundError, _run_not_found)
    app.add_exception_handler(ClusterUnavailableError, _cluster_unavailable)
