"""The study routes' real answers fit the OpenAPI schema they declare (as test_openapi.py)."""

from __future__ import annotations

import time
from typing import Any

import httpx
import pytest
from test_openapi import check

SPEC = {"kind": "sweep", "base": {"duration_s": 0.2}, "grid": [2],
        "parameters": [{"path": "arm.kp_x", "low": 100, "high": 300}]}

#: Every study route: (template, method, status of a good call).
STUDY_CALLS: list[tuple[str, str, int]] = [
    ("/api/v1/studies", "post", 202),
    ("/api/v1/studies", "get", 200),
    ("/api/v1/studies/{study_id}", "get", 200),
    ("/api/v1/studies/{study_id}/members.csv", "get", 200),
    ("/api/v1/studies/{study_id}/events", "get", 200),
    ("/api/v1/studies/{study_id}/cancel", "post", 200),
    ("/api/v1/studies/{study_id}/resume", "post", 200),
    ("/s/{study_id}", "get", 200),
    ("/s/{study_id}/summary", "get", 200),
]


@pytest.fixture(scope="module")
def study_id(app_client: httpx.Client) -> str:
    sid: str = app_client.post("/api/v1/studies", json=SPEC).json()["id"]
    deadline = time.monotonic() + 120
    while app_client.get(f"/api/v1/studies/{sid}").json()["status"] in ("queued", "running"):
        assert time.monotonic() < deadline
        time.sleep(0.2)
    return sid


@pytest.mark.parametrize(("template", "method", "status"), STUDY_CALLS,
                         ids=[f"{m} {t}" for t, m, _ in STUDY_CALLS])
def test_study_answers_fit_the_schema(api: httpx.Client, study_id: str, template: str,
                                      method: str, status: int) -> None:
    spec: dict[str, Any] = api.get("/openapi.json").json()
    kwargs = {"json": SPEC} if template == "/api/v1/studies" and method == "post" else {}
    r = api.request(method, template.replace("{study_id}", study_id), **kwargs)
    assert r.status_code == status, r.text[:300]
    check(spec, template, method, r)
    r = api.request(method, template.replace("{study_id}", "aaaaaaaaaaaaaaaa"))
    if "{study_id}" in template:
        assert r.status_code == 404
        check(spec, template, method, r)
