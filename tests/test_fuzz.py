"""Schemathesis against the live server's own OpenAPI schema (loopback only).

Every operation gets a bounded number of generated requests from a fixed seed; none may be
answered with a server error, an undocumented status, a wrong content type or a body that
violates the documented schema.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import schemathesis
from hypothesis import HealthCheck, given, seed, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from tests.conftest import LiveServer

pytestmark = [pytest.mark.server, pytest.mark.fuzz]

EXAMPLES_PER_OPERATION = 50
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance,
          response_headers_conformance, response_schema_conformance]


@pytest.fixture(scope="module")
def fuzz_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A server of its own, so the fuzzed runs do not mix with other tests' listings."""
    server = LiveServer(tmp_path_factory.mktemp("fuzz"), "--max-queued", "64")
    yield server
    server.stop()


def fuzz_operation(operation: schemathesis.APIOperation) -> set[int]:
    """Run one operation's generated requests through the checks; the statuses seen."""
    statuses: set[int] = set()

    @seed(20260613)
    @settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=operation.as_strategy())
    def fuzz(case: schemathesis.Case) -> None:
        statuses.add(case.call_and_validate(checks=CHECKS, timeout=60).status_code)

    fuzz()
    return statuses


def test_no_server_error_and_every_answer_fits_the_schema(fuzz_server: LiveServer) -> None:
    """Each operation of the live schema, in turn, with its own Hypothesis run.

    (Schemathesis' lazy pytest fixture does not work with pytest 9, so the operations'
    strategies are driven here; the checks are schemathesis' own.)
    """
    assert fuzz_server.url.startswith("http://127.0.0.1:")
    schema = schemathesis.openapi.from_url(f"{fuzz_server.url}/openapi.json")
    seen: dict[str, set[int]] = {}
    for result in schema.get_all_operations():
        operation = result.ok()
        name = f"{operation.method.upper()} {operation.path}"
        seen[name] = fuzz_operation(operation)
    assert {"POST /api/v1/runs", "POST /api/v1/lqr", "GET /api/v1/runs/{run_id}",
            "GET /r/{run_id}", "GET /healthz"} <= set(seen)
    # the fuzzing reached the simulations and the solver, not only the validation
    assert 200 in seen["POST /api/v1/runs"] and 200 in seen["POST /api/v1/lqr"], seen
