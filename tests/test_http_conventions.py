"""HTTP conventions scripts rely on: 201 + Location, problem details, ETag / 304, operation
ids, the version, NumPy archives, and a client generated from the schema by a standard tool."""

from __future__ import annotations

import importlib
import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import httpx
import numpy as np
import pytest

from server.config import package_version

SHORT = {"duration_s": 0.4, "roll": {"v_des": [[0.1, 0.3]]}}


def test_a_new_run_is_201_with_its_location_and_the_same_run_again_200(
        api: httpx.Client) -> None:
    body = {**SHORT, "pitch": {"v_des": [[0.05, 0.123456]]}}
    first = api.post("/api/v1/runs", json=body)
    assert first.status_code == 201
    assert first.headers["location"] == f"/api/v1/runs/{first.json()['id']}"
    again = api.post("/api/v1/runs", json=body)
    assert again.status_code == 200 and again.json() == first.json()
    assert again.headers["location"] == first.headers["location"]
    assert api.get(first.headers["location"]).json() == first.json()


def assert_problem(r: httpx.Response, status: int, field: str) -> None:
    """RFC 9457 members, our per-field list, and the media type."""
    assert r.status_code == status
    assert r.headers["content-type"] == "application/problem+json"
    body = r.json()
    assert body["status"] == status and body["type"].startswith("urn:kdmr:problem:")
    assert isinstance(body["title"], str) and body["title"]
    assert isinstance(body["detail"], str) and field in body["detail"]
    assert body["message"] == body["detail"]
    assert field in [e["field"] for e in body["errors"]]
    assert body["instance"].startswith("/")


def test_errors_are_problem_details_naming_the_field(api: httpx.Client) -> None:
    r = api.post("/api/v1/runs", json={"pitch": {"R": [[1, 0], [0, -1]]}})
    assert_problem(r, 422, "pitch.R")
    assert r.json()["instance"] == "/api/v1/runs"
    r = api.get("/api/v1/runs", params={"limit": 0})
    assert_problem(r, 422, "limit")
    assert r.json()["instance"] == "/api/v1/runs?limit=0"
    assert_problem(api.get("/api/v1/runs/aaaaaaaaaaaaaaaa"), 404, "run_id")
    assert_problem(api.post("/api/v1/runs", content=b" " * (2 << 20),
                            headers={"content-type": "application/json"}), 413, "body")
    assert_problem(api.get("/api/v1/nothing-here"), 404, "path")


def test_etags_and_304_on_run_resources(api: httpx.Client) -> None:
    rid = api.post("/api/v1/runs", json=SHORT).json()["id"]
    for path in (f"/api/v1/runs/{rid}", f"/api/v1/runs/{rid}?output_hz=10",
                 f"/api/v1/runs/{rid}/series.csv", f"/api/v1/runs/{rid}/metrics.csv",
                 f"/api/v1/runs/{rid}/scenario.yaml"):
        r = api.get(path)
        assert r.status_code == 200 and r.headers["etag"].startswith('"'), path
        cached = api.get(path, headers={"if-none-match": r.headers["etag"]})
        assert cached.status_code == 304 and cached.content == b"", path
        assert cached.headers["etag"] == r.headers["etag"]
        stale = api.get(path, headers={"if-none-match": '"something-else"'})
        assert stale.status_code == 200 and stale.content == r.content, path
    full, decimated = (api.get(f"/api/v1/runs/{rid}").headers,
                       api.get(f"/api/v1/runs/{rid}?output_hz=10").headers)
    assert full["etag"] != decimated["etag"]  # another representation, another tag
    assert full["cache-control"] == "no-cache"  # its share link follows the server address
    assert "immutable" in api.get(f"/api/v1/runs/{rid}/series.csv").headers["cache-control"]
    assert api.get("/api/v1/runs/aaaaaaaaaaaaaaaa",
                   headers={"if-none-match": "*"}).status_code == 404  # no 304 for nothing


def test_operation_ids_and_version(api: httpx.Client) -> None:
    spec = api.get("/openapi.json").json()
    ids = [op["operationId"] for ops in spec["paths"].values() for op in ops.values()]
    assert len(ids) == len(set(ids))
    assert {"create_run", "get_run", "list_runs", "design_lqr", "get_health"} <= set(ids)
    assert spec["info"]["version"] == package_version() == api.get("/healthz").json()[
        "version"]
    errors = spec["paths"]["/api/v1/runs"]["post"]["responses"]["422"]["content"]
    assert list(errors) == ["application/problem+json"]


def test_series_as_a_numpy_archive(api: httpx.Client) -> None:
    posted = api.post("/api/v1/runs", params={"format": "npz"}, json=SHORT)
    assert posted.status_code in (200, 201)
    assert posted.headers["content-type"] == "application/x-npz"
    archive = np.load(io.BytesIO(posted.content))
    body = json.loads(archive["run"].item())
    as_json = api.get(f"/api/v1/runs/{body['id']}").json()
    assert body == {k: v for k, v in as_json.items() if k != "series"}
    assert set(archive.files) == {"run", *as_json["series"]}
    for name, values in as_json["series"].items():
        assert archive[name].dtype == np.float64
        assert np.array_equal(archive[name], np.array(values)), name
    got = api.get(f"/api/v1/runs/{body['id']}", params={"format": "npz", "output_hz": 100})
    small = np.load(io.BytesIO(got.content))
    assert len(small["t_s"]) == len(as_json["series"]["t_s"][::10])


GENERATOR = shutil.which("openapi-python-client") or str(
    Path(sys.executable).with_name("openapi-python-client"))


def test_a_generated_client_calls_the_server(api: httpx.Client, tmp_path: Path) -> None:
    """openapi-python-client builds a typed client from /openapi.json; it runs a design and a
    run against the app and reads them back as its own models."""
    (tmp_path / "openapi.json").write_text(api.get("/openapi.json").text)
    done = subprocess.run([GENERATOR, "generate", "--path", "openapi.json", "--meta", "none",
                           "--output-path", "kdmr_generated"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert (tmp_path / "kdmr_generated" / "client.py").exists(), done.stdout + done.stderr
    sys.path.insert(0, str(tmp_path))
    try:
        generated = importlib.import_module("kdmr_generated")
        client = generated.Client(base_url="http://testserver").set_httpx_client(api)
        design_lqr = importlib.import_module("kdmr_generated.api.lqr.design_lqr")
        create_run = importlib.import_module("kdmr_generated.api.runs.create_run")
        models = importlib.import_module("kdmr_generated.models")
        design = design_lqr.sync(client=client, body=models.LqrRequest.from_dict(
            {"axis": "pitch", "preset": "fixed-zmp"}))
        rest = api.post("/api/v1/lqr", json={"axis": "pitch", "preset": "fixed-zmp"}).json()
        assert design.k == rest["K"]
        answer = create_run.sync_detailed(client=client,
                                          body=models.ScenarioIn.from_dict(SHORT))
        assert answer.status_code in (200, 201)
        assert answer.parsed.id == api.post("/api/v1/runs", json=SHORT).json()["id"]
        assert answer.parsed.metrics.pitch.peak_accel_g >= 0
    finally:
        sys.path.remove(str(tmp_path))
        for name in [m for m in sys.modules if m.startswith("kdmr_generated")]:
            del sys.modules[name]


@pytest.mark.parametrize("path", ["/api/v1/runs/{}/series.csv", "/api/v1/runs/{}/metrics.csv"])
def test_csv_is_immutable_content(api: httpx.Client, path: str) -> None:
    rid = api.post("/api/v1/runs", json=SHORT).json()["id"]
    a, b = api.get(path.format(rid)), api.get(path.format(rid))
    assert a.content == b.content and a.headers["etag"] == b.headers["etag"]
