"""Stored runs over a real ``kdmr serve``: ids, share links, restarts, CSV, listings, errors."""

from __future__ import annotations

import csv
import hashlib
import io
import re
import sqlite3
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest

from kdmr_core.scenario import RUN_ID_PATTERN
from server.schemas import RunPage, RunResponse
from server.store import FILENAME, RunStore
from tests.conftest import LiveServer

pytestmark = pytest.mark.server

SHORT = {"duration_s": 1.5, "pitch": {"v_des": [[0.5, 1.0]]}, "roll": {"v_des": [[0.5, 0.3]]}}


def post(api: httpx.Client, body: dict, **params: object) -> dict:
    r = api.post("/api/v1/runs", json=body, params=params)
    assert r.status_code in (200, 201), r.text  # new (201) or stored already (200)
    assert r.headers["location"] == f"/api/v1/runs/{r.json()['id']}"
    return r.json()


def bits(values: list[float]) -> np.ndarray:
    return np.array(values, dtype=np.float64).view(np.uint64)


def assert_same_run(a: dict, b: dict) -> None:
    """Equal JSON, and every series equal bit for bit (not merely close)."""
    assert a == b
    assert list(a["series"]) == list(b["series"])
    for name in a["series"]:
        assert np.array_equal(bits(a["series"][name]), bits(b["series"][name])), name


def test_post_answers_id_link_and_get_gives_the_same_body(live_api: httpx.Client,
                                                          live_server: LiveServer) -> None:
    api = live_api
    posted = post(api, SHORT)
    assert re.fullmatch(RUN_ID_PATTERN, posted["id"])
    assert posted["share_url"] == f"{live_server.url}/r/{posted['id']}"
    assert set(posted) >= {"id", "share_url", "created_at", "model_version", "scenario", "lqr",
                           "metrics", "series", "series_hz", "series_stride"}
    assert posted["series_stride"] == 1 and posted["series_hz"] == pytest.approx(1000.0)
    got = api.get(f"/api/v1/runs/{posted['id']}")
    assert got.status_code == 200
    assert_same_run(got.json(), posted)


def test_bodies_keep_the_declared_contract(api: httpx.Client) -> None:
    """The routes skip response validation for speed; the bodies must still fit the models."""
    posted = post(api, SHORT, output_hz=100)
    assert RunResponse.model_validate(posted).series_hz == 100.0
    RunResponse.model_validate(api.get(f"/api/v1/runs/{posted['id']}").json())
    page = RunPage.model_validate(api.get("/api/v1/runs", params={"limit": 3}).json())
    assert page.items[0].id == posted["id"]
    assert page.items[0].created_at.isoformat().replace("+00:00", "Z") == posted["created_at"]


def test_reposting_is_idempotent(api: httpx.Client) -> None:
    """Same scenario (spelled differently) -> same id, same stored run, one listing entry."""
    a = post(api, {**SHORT, "duration_s": 1.25})
    b = post(api, {**SHORT, "duration_s": 1.25, "dt_s": 0.001, "plant": {"g_mps2": 9.81}})
    assert a["id"] == b["id"]
    assert_same_run(a, b)
    listed = [item["id"] for item in api.get("/api/v1/runs", params={"limit": 100}).json()
              ["items"]]
    assert listed.count(a["id"]) == 1


def test_csv_round_trips_the_series(api: httpx.Client) -> None:
    posted = post(api, SHORT)
    r = api.get(f"/api/v1/runs/{posted['id']}/series.csv")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/csv")
    assert posted["id"] in r.headers["content-disposition"]
    rows = list(csv.reader(io.StringIO(r.text)))
    assert rows[0] == list(posted["series"])
    assert len(rows) - 1 == len(posted["series"]["t_s"]) == 1501
    columns = list(zip(*rows[1:], strict=True))
    for name, column in zip(rows[0], columns, strict=True):
        assert np.array_equal(bits([float(x) for x in column]), bits(posted["series"][name]))


def test_output_hz_decimates_json_but_not_csv(api: httpx.Client) -> None:
    full = post(api, SHORT)
    for hz, stride in ((100, 10), (300, 4), (1000, 1), (10000, 1), (0.001, 1000000)):
        for body in (post(api, SHORT, output_hz=hz),
                     api.get(f"/api/v1/runs/{full['id']}", params={"output_hz": hz}).json()):
            assert body["id"] == full["id"] and body["metrics"] == full["metrics"]
            assert body["series_stride"] == stride
            assert body["series_hz"] == pytest.approx(1000.0 / stride)
            for name, values in full["series"].items():
                assert body["series"][name] == values[::stride]
    text = api.get(f"/api/v1/runs/{full['id']}/series.csv").text
    assert text.count("\n") == 1 + len(full["series"]["t_s"])


@pytest.mark.parametrize("value", ["0", "-5", "abc", "nan", "inf", "1e9", "", "5e-324",
                                   "0.0009", "10000.5"])
def test_bad_output_hz_is_422(api: httpx.Client, value: str) -> None:
    rid = post(api, SHORT)["id"]
    for r in (api.post("/api/v1/runs", json=SHORT, params={"output_hz": value}),
              api.get(f"/api/v1/runs/{rid}", params={"output_hz": value})):
        assert r.status_code == 422, (value, r.text)
        assert [e["field"] for e in r.json()["errors"]] == ["output_hz"]
        assert "output_hz" in r.json()["message"]


UNKNOWN = "aaaaaaaaaaaaaaaa"  # well-formed, never made by run_id (vanishingly unlikely)


@pytest.mark.parametrize("path", ["/api/v1/runs/{}", "/api/v1/runs/{}/series.csv", "/r/{}",
                                  "/r/{}/summary"])
def test_unknown_id_is_404_naming_it(api: httpx.Client, path: str) -> None:
    r = api.get(path.format(UNKNOWN))
    assert r.status_code == 404
    assert UNKNOWN in r.json()["message"]
    assert r.json()["errors"][0]["field"] == "run_id"


@pytest.mark.parametrize("bad", ["abc", "A" * 16, "aaaaaaaaaaaaaaa1", "a" * 17,
                                 "aaaaaaaaaaaaaa%20", "aaaaaaaa-aaaaaaa"])
@pytest.mark.parametrize("path", ["/api/v1/runs/{}", "/api/v1/runs/{}/series.csv", "/r/{}"])
def test_malformed_id_is_422(api: httpx.Client, path: str, bad: str) -> None:
    r = api.get(path.format(bad))
    assert r.status_code == 422, r.text
    assert r.json()["errors"][0]["field"] == "run_id"
    assert "run_id" in r.json()["message"]


def test_listing_pages_newest_first(api: httpx.Client) -> None:
    ids = [post(api, {**SHORT, "duration_s": 0.5 + 0.1 * i})["id"] for i in range(3)]
    first = api.get("/api/v1/runs", params={"limit": 2}).json()
    assert [item["id"] for item in first["items"]] == ids[:0:-1]
    assert first["next_before"] == ids[1]
    seen, before = [], None
    while True:
        params = {"limit": 2, **({"before": before} if before else {})}
        page = api.get("/api/v1/runs", params=params).json()
        seen += page["items"]
        if page["next_before"] is None:
            break
        assert page["next_before"] == page["items"][-1]["id"]
        before = page["next_before"]
    listed = [item["id"] for item in seen]
    assert len(listed) == len(set(listed))
    assert listed[:3] == ids[::-1]
    times = [item["created_at"] for item in seen]
    assert times == sorted(times, reverse=True)
    item = seen[0]
    assert item["share_url"].endswith(f"/r/{item['id']}")
    assert set(item["metrics"]) == {"pitch", "roll", "arm"}
    assert set(item["metrics"]["pitch"]) == {"peak_accel_g", "undershoot_mps", "overshoot_pct",
                                             "settling_time_s", "zmp_peak_norm", "tipover"}
    assert set(item["metrics"]["arm"]) == {"ee_error_peak_x_m", "zmp_peak_x_norm",
                                           "zmp_peak_y_norm", "voltage_peak_v", "tipover"}


@pytest.mark.parametrize("params,field", [
    ({"limit": 0}, "limit"), ({"limit": 101}, "limit"), ({"limit": "x"}, "limit"),
    ({"before": "short"}, "before")])
def test_bad_listing_parameters_are_422(api: httpx.Client, params: dict, field: str) -> None:
    r = api.get("/api/v1/runs", params=params)
    assert r.status_code == 422
    assert [e["field"] for e in r.json()["errors"]] == [field]


def test_unknown_cursor_is_404(api: httpx.Client) -> None:
    r = api.get("/api/v1/runs", params={"before": UNKNOWN})
    assert r.status_code == 404
    assert UNKNOWN in r.json()["message"] and r.json()["errors"][0]["field"] == "before"


def test_concurrent_posts_from_threads_all_land(live_api: httpx.Client,
                                                live_server: LiveServer) -> None:
    api = live_api
    bodies = [{"duration_s": 0.4, "pitch": {"v_des": [[0.1, 0.1 * (i + 1)]]}} for i in range(8)]

    def send(body: dict) -> dict:
        # 8 at once can exceed the server's 2 running + 4 queued: a refused post is told to
        # retry (503, Retry-After), and a script does so; every post must land in the end
        with httpx.Client(base_url=live_server.url, timeout=60.0) as client:
            for _ in range(20):
                r = client.post("/api/v1/runs", json=body)
                if r.status_code != 503:
                    break
                time.sleep(float(r.headers["Retry-After"]))
            assert r.status_code == 201, r.text  # each body is a new run
            return r.json()

    with ThreadPoolExecutor(max_workers=8) as pool:
        answers = list(pool.map(send, bodies))
    assert len({a["id"] for a in answers}) == 8
    for answer in answers:
        assert_same_run(api.get(f"/api/v1/runs/{answer['id']}").json(), answer)


def test_share_page_shows_the_run(live_api: httpx.Client) -> None:
    api = live_api
    posted = post(api, {**SHORT, "preset": "relaxed-zmp"})
    r = httpx.get(posted["share_url"] + "/summary")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    page = r.text
    assert posted["id"] in page and "relaxed-zmp" in page
    assert f"{posted['metrics']['pitch']['peak_accel_g']:.6g}" in page
    assert f"/api/v1/runs/{posted['id']}/series.csv" in page
    assert page.count("<polyline") == 6  # v_des, v and ZMP of both axes


def test_run_survives_restart_and_sigkill_bit_for_bit(tmp_path: Path) -> None:
    """A run survives a restart (now with a public URL) bit for bit; a run acknowledged right
    before a SIGKILL is in the store file, whole, and the file passes integrity_check."""
    server = LiveServer(tmp_path)
    try:
        with httpx.Client(base_url=server.url, timeout=60) as client:
            first = post(client, SHORT)
        server.stop()
        server = LiveServer(tmp_path, "--public-url", "https://kdmr.example.org/")
        with httpx.Client(base_url=server.url, timeout=60) as client:
            assert_same_run(client.get(f"/api/v1/runs/{first['id']}").json(),
                            {**first, "share_url": f"https://kdmr.example.org/r/{first['id']}"})
            assert client.get(f"/r/{first['id']}").status_code == 200
            second = post(client, {**SHORT, "preset": "fixed-zmp"})
        server.kill()
    finally:
        server.stop()
    assert second["share_url"] == f"https://kdmr.example.org/r/{second['id']}"
    db = sqlite3.connect(tmp_path / FILENAME)
    assert db.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    db.close()
    store = RunStore(tmp_path / FILENAME)
    try:
        for posted in (first, second):
            run = store.get(posted["id"])
            assert run is not None
            assert (run.scenario, run.metrics, run.designs["lqr"]) == (
                posted["scenario"], posted["metrics"], posted["lqr"])
            assert list(run.series) == list(posted["series"])
            for name, values in posted["series"].items():
                assert np.array_equal(run.series[name].view(np.uint64), bits(values)), name
    finally:
        store.close()


def test_server_refuses_a_foreign_store_and_leaves_it(tmp_path: Path) -> None:
    store = tmp_path / "runs.sqlite3"
    store.write_bytes(b"PK\x03\x04 this is a zip file, not ours" * 10)
    before = hashlib.sha256(store.read_bytes()).hexdigest()
    exe = Path(sys.executable).with_name("kdmr")
    done = subprocess.run([str(exe), "serve", "--port", "0", "--data-dir", str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode != 0
    assert str(store) in done.stderr and "not a SQLite database" in done.stderr
    assert "Traceback" not in done.stderr
    assert hashlib.sha256(store.read_bytes()).hexdigest() == before


def test_openapi_describes_every_field_and_parameter(api: httpx.Client) -> None:
    spec = api.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert "HTTPValidationError" not in schemas  # 422 is documented as our ErrorOut
    for name, schema in schemas.items():
        undocumented = [p for p, s in schema.get("properties", {}).items()
                        if "description" not in s and "$ref" not in s]
        assert undocumented == [], name
    for path in ("/api/v1/runs", "/api/v1/runs/{run_id}", "/api/v1/runs/{run_id}/series.csv",
                 "/r/{run_id}"):
        for operation in spec["paths"][path].values():
            for parameter in operation.get("parameters", []):
                assert parameter.get("description"), (path, parameter["name"])
    params = {p["name"]: p for p in spec["paths"]["/api/v1/runs/{run_id}"]["get"]["parameters"]}
    assert params["run_id"]["schema"]["pattern"] == RUN_ID_PATTERN
    assert "404" in spec["paths"]["/api/v1/runs/{run_id}"]["get"]["responses"]
