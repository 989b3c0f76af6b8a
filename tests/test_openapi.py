"""What every route sends is what the OpenAPI schema says: real answers validated against it.

Each route is called for real (in-process) with a good request and, where it has one, a bad
one; every JSON body is checked with jsonschema against the response schema the route
declares for that status and content type, and every other answer against its declared
content type.
"""

from __future__ import annotations

from typing import Any

import httpx
import pytest
from jsonschema import Draft202012Validator

SHORT = {"duration_s": 0.5, "pitch": {"v_des": [[0.1, 0.5]]}}


@pytest.fixture(scope="module")
def spec(app_client: httpx.Client) -> dict[str, Any]:
    return app_client.get("/openapi.json").json()


@pytest.fixture(scope="module")
def run_id(app_client: httpx.Client) -> str:
    return app_client.post("/api/v1/runs", json=SHORT).json()["id"]


def declared(spec: dict[str, Any], template: str, method: str,
             status: int) -> dict[str, Any]:
    responses = spec["paths"][template][method]["responses"]
    assert str(status) in responses, (template, method, status, list(responses))
    return responses[str(status)].get("content", {})


def check(spec: dict[str, Any], template: str, method: str, r: httpx.Response) -> None:
    content = declared(spec, template, method, r.status_code)
    media = r.headers["content-type"].split(";")[0]
    assert media in content, (template, r.status_code, media, list(content))
    schema = content[media].get("schema")
    if media == "application/json" and schema:
        validator = Draft202012Validator({**schema, "components": spec["components"]})
        errors = sorted(validator.iter_errors(r.json()), key=lambda e: e.path)
        assert not errors, (template, r.status_code, [e.message for e in errors[:3]])


def test_every_route_is_covered(spec: dict[str, Any]) -> None:
    from test_study_openapi import STUDY_CALLS  # the study routes' own schema checks

    assert {p for p in spec["paths"]} == {t for t, _, _ in CALLS} | {
        t for t, _, _ in STUDY_CALLS}


CALLS: list[tuple[str, str, Any]] = [
    ("/healthz", "get", lambda rid: {}),
    ("/api/v1/presets", "get", lambda rid: {}),
    ("/api/v1/defaults", "get", lambda rid: {}),
    ("/api/v1/lqr", "post", lambda rid: {"json": {"axis": "pitch", "preset": "fixed-zmp"}}),
    ("/api/v1/lqr/bryson", "post", lambda rid: {"json": {"axis": "roll", "v_error_max_mps": 1.0,
                                                         "f_max_n": 300.0, "tau_max_nm": 300.0}}),
    *((f"/api/v1/runs/{{run_id}}/gains{suffix}", "get", lambda rid: {})
      for suffix in (".yaml", ".json", ".h", ".m", ".ros2.yaml")),
    ("/api/v1/runs", "post", lambda rid: {"json": SHORT, "params": {"output_hz": 50}}),
    ("/api/v1/runs", "get", lambda rid: {"params": {"limit": 2}}),
    ("/api/v1/runs/{run_id}", "get", lambda rid: {"params": {"output_hz": 10}}),
    ("/api/v1/runs/{run_id}/series.csv", "get", lambda rid: {}),
    ("/api/v1/runs/{run_id}/metrics.csv", "get", lambda rid: {}),
    ("/api/v1/runs/{run_id}/scenario.yaml", "get", lambda rid: {}),
    ("/api/v1/robot.urdf", "get", lambda rid: {}),
    ("/r/{run_id}", "get", lambda rid: {}),
    ("/r/{run_id}/summary", "get", lambda rid: {}),
    ("/r/{run_id}/offline.html", "get", lambda rid: {}),
]

BAD: list[tuple[str, str, dict[str, Any], int]] = [
    ("/api/v1/lqr", "post", {"json": {"axis": "yaw"}}, 422),
    ("/api/v1/lqr/bryson", "post", {"json": {"axis": "pitch", "phi_max_rad": 0.1,
                                             "f_max_n": 300.0, "tau_max_nm": 30.0}}, 422),
    ("/api/v1/runs", "post", {"json": {"pitch": {"R": [[1, 0], [0, -1]]}}}, 422),
    ("/api/v1/runs", "get", {"params": {"limit": 0}}, 422),
    ("/api/v1/runs", "get", {"params": {"before": "aaaaaaaaaaaaaaaa"}}, 404),
    ("/api/v1/runs/{run_id}", "get", {"params": {"output_hz": -1}}, 422),
]


@pytest.mark.parametrize("template,method,kwargs", CALLS, ids=[f"{m} {t}" for t, m, _ in CALLS])
def test_good_answers_fit_the_schema(api: httpx.Client, spec: dict[str, Any], run_id: str,
                                     template: str, method: str, kwargs: Any) -> None:
    r = api.request(method, template.replace("{run_id}", run_id), **kwargs(run_id))
    assert r.status_code == 200, r.text[:300]
    check(spec, template, method, r)


@pytest.mark.parametrize("template,method,kwargs,status", BAD,
                         ids=[f"{m} {t} {s}" for t, m, _, s in BAD])
def test_error_answers_fit_the_schema(api: httpx.Client, spec: dict[str, Any], run_id: str,
                                      template: str, method: str, kwargs: dict[str, Any],
                                      status: int) -> None:
    r = api.request(method, template.replace("{run_id}", run_id), **kwargs)
    assert r.status_code == status, r.text[:300]
    check(spec, template, method, r)


@pytest.mark.parametrize("template", [t for t, _, _ in CALLS if "{run_id}" in t])
def test_unknown_runs_are_404_in_the_schema(api: httpx.Client, spec: dict[str, Any],
                                            template: str) -> None:
    r = api.get(template.replace("{run_id}", "aaaaaaaaaaaaaaaa"))
    assert r.status_code == 404
    check(spec, template, "get", r)
