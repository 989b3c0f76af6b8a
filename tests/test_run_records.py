"""Runs as team records over the REST API: PATCH a run's name, notes and tags (its content
never changes), filter and sort the listing, page through it, DELETE with 410 afterwards.

Each test stores runs of its own (its own roll command, its own tags) in the session's app,
so the other tests' runs never enter its listings. Expected listings are computed here, in
Python, from the metadata the test sent and from each run's own body, never from the
listing's answer.
"""

from __future__ import annotations

import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from test_openapi import check

from server.config import Settings
from server.main import create_app
from server.schemas import RunPatch

pytestmark = pytest.mark.server

META = ("name", "notes", "tags", "updated_at")


def scenario(family: int, i: int, duration_s: float = 0.6, pitch_mps: float | None = None,
             **extra: Any) -> dict[str, Any]:
    """A short run, distinct for each (family, i): family is the test's own roll command."""
    return {"duration_s": duration_s,
            "pitch": {"v_des": [[0.1, 0.2 + 0.1 * i if pitch_mps is None else pitch_mps]]},
            "roll": {"v_des": [[0.1, 0.0101 * family + 0.0003 * i]]}, **extra}


def post(api: httpx.Client, body: dict[str, Any], status: int = 201) -> dict[str, Any]:
    r = api.post("/api/v1/runs", json=body)
    assert r.status_code == status, r.text[:300]
    return r.json()


def patch(api: httpx.Client, rid: str, body: Any) -> dict[str, Any]:
    r = api.patch(f"/api/v1/runs/{rid}", json=body)
    assert r.status_code == 200, r.text[:300]
    return r.json()


def listed(api: httpx.Client, **params: Any) -> list[dict[str, Any]]:
    """Every item of a listing, page after page."""
    items: list[dict[str, Any]] = []
    before = None
    for _ in range(1000):  # bounded: a cursor that does not move fails, not hangs
        r = api.get("/api/v1/runs", params={"limit": 100, **params,
                                            **({"before": before} if before else {})})
        assert r.status_code == 200, r.text[:300]
        items += r.json()["items"]
        before = r.json()["next_before"]
        if before is None:
            return items
    pytest.fail("the pages never ended")


def without(body: dict[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    return {k: v for k, v in body.items() if k not in keys}


def test_patch_changes_only_the_fields_sent_and_never_the_content(api: httpx.Client) -> None:
    """Each step sends some fields; the expected metadata after it is written by hand.

    ``updated_at`` is null before the first change, later with every change, and stays
    when a PATCH changes nothing; the content (id, scenario, designs, metrics, series,
    created_at) stays equal to the stored body read before any PATCH."""
    posted = post(api, scenario(1, 0))
    rid = posted["id"]
    assert [posted[k] for k in META] == [None, None, [], None]
    before = api.get(f"/api/v1/runs/{rid}").json()
    steps = [
        ({"name": "soft launch"}, ["soft launch", None, []]),
        ({"notes": "on the lab floor"}, ["soft launch", "on the lab floor", []]),
        ({"tags": ["floor", "v2", "floor", "Floor"]}, ["soft launch", "on the lab floor",
                                                       ["floor", "v2", "Floor"]]),
        ({"name": None}, [None, "on the lab floor", ["floor", "v2", "Floor"]]),
        ({"notes": ""}, [None, None, ["floor", "v2", "Floor"]]),
        ({"tags": None}, [None, None, []]),
        ({"name": "R x4", "notes": "ok", "tags": ["b", "a"]}, ["R x4", "ok", ["b", "a"]]),
        ({"name": "R x4"}, ["R x4", "ok", ["b", "a"]]),  # the same value: no change
        ({}, ["R x4", "ok", ["b", "a"]]),
    ]
    stamps = []
    for sent, expected in steps:
        summary = patch(api, rid, sent)
        assert summary["id"] == rid and summary["share_url"].endswith(f"/r/{rid}")
        assert [summary[k] for k in META[:3]] == expected, sent
        body = api.get(f"/api/v1/runs/{rid}").json()
        assert [body[k] for k in META[:3]] == expected, sent
        assert without(body, META) == without(before, META), sent
        assert body["updated_at"] == summary["updated_at"]
        stamps.append(body["updated_at"])
    assert all(stamps)
    changed = stamps[:-2]
    assert changed == sorted(changed) and len(set(changed)) == len(changed)
    assert stamps[-1] == stamps[-2] == stamps[-3]
    item = listed(api, tag="b")
    assert [(i["id"], i["name"], i["notes"], i["tags"]) for i in item] == [
        (rid, "R x4", "ok", ["b", "a"])]
    again = post(api, scenario(1, 0), status=200)  # the same run again: as stored now
    assert [again[k] for k in META[:3]] == ["R x4", "ok", ["b", "a"]]


@pytest.fixture(scope="module")
def record(app_client: httpx.Client) -> str:
    """A run with some metadata, for the refused PATCH bodies."""
    rid = post(app_client, scenario(2, 0))["id"]
    patch(app_client, rid, {"name": "kept", "notes": "kept too", "tags": ["kept"]})
    return rid


@pytest.mark.parametrize("body,field", [
    ({"name": "x" * 201}, "name"),
    ({"notes": "x" * 10_001}, "notes"),
    ({"tags": [f"t{i}" for i in range(33)]}, "tags"),
    ({"tags": ["-leading-dash"]}, "tags[0]"),
    ({"tags": ["ok", "has space"]}, "tags[1]"),
    ({"tags": ["x" * 41]}, "tags[0]"),
    ({"tags": ["é"]}, "tags[0]"),
    ({"tags": "floor"}, "tags"),
    ({"name": 5}, "name"),
    ({"colour": "red"}, "colour"),
    ({"name": "fine", "id": "aaaaaaaaaaaaaaaa"}, "id"),
    ([], "body"),
])
def test_bad_patch_bodies_are_422_naming_the_field_and_change_nothing(
        api: httpx.Client, record: str, body: Any, field: str) -> None:
    before = api.get(f"/api/v1/runs/{record}").json()
    r = api.patch(f"/api/v1/runs/{record}", json=body)
    assert r.status_code == 422, r.text[:300]
    assert r.headers["content-type"] == "application/problem+json"
    assert field in [e["field"] for e in r.json()["errors"]], r.json()["errors"]
    assert api.get(f"/api/v1/runs/{record}").json() == before


def test_the_limits_themselves_are_accepted(api: httpx.Client, record: str) -> None:
    """name of exactly 200 characters, notes of 10 000, 32 tags, a tag of 40 characters."""
    tags = ["A" + "b" * 39, *(f"t.{i}_x-y" for i in range(31))]
    summary = patch(api, record, {"name": "n" * 200, "notes": "m" * 10_000, "tags": tags})
    assert (summary["name"], summary["notes"], summary["tags"]) == ("n" * 200, "m" * 10_000,
                                                                    tags)
    patch(api, record, {"name": "kept", "notes": "kept too", "tags": ["kept"]})


def test_the_run_etag_follows_the_metadata_and_the_exports_stay_immutable(
        api: httpx.Client) -> None:
    rid = post(api, scenario(3, 0))["id"]
    path = f"/api/v1/runs/{rid}"
    exports = [f"{path}/series.csv", f"{path}/metrics.csv", f"{path}/scenario.yaml"]
    first = api.get(path).headers["etag"]
    assert api.get(path, headers={"if-none-match": first}).status_code == 304
    fixed = {e: api.get(e).headers["etag"] for e in exports}
    patch(api, rid, {"notes": "retuned"})
    renamed = api.get(path, headers={"if-none-match": first})
    assert renamed.status_code == 200 and renamed.json()["notes"] == "retuned"
    second = renamed.headers["etag"]
    assert second != first
    assert api.get(path, headers={"if-none-match": second}).status_code == 304
    patch(api, rid, {"notes": "retuned"})  # no change: the same tag
    assert api.get(path).headers["etag"] == second
    patch(api, rid, {"tags": ["x"]})
    assert api.get(path).headers["etag"] not in (first, second)
    for export in exports:
        r = api.get(export, headers={"if-none-match": fixed[export]})
        assert r.status_code == 304 and "immutable" in r.headers["cache-control"], export


def _matches(meta: dict[str, Any], preset: str | None, tags: list[str], want_preset: str | None,
             q: str | None) -> bool:
    """The filter's meaning, written out: every tag, the preset, q folded in name or notes."""
    text = [(meta.get(k) or "").casefold() for k in ("name", "notes")]
    return (all(t in meta.get("tags", []) for t in tags)
            and (want_preset is None or preset == want_preset)
            and (q is None or any(q.casefold() in t for t in text)))


def test_the_listing_filters_by_every_tag_the_preset_and_text_in_name_or_notes(
        api: httpx.Client) -> None:
    own = "rec-filters"
    records = [
        (scenario(4, 0), {"name": "Soft Launch", "tags": [own, "rf-a"]}),
        (scenario(4, 1, preset="fixed-zmp"), {"notes": "tested on the lab FLOOR",
                                              "tags": [own, "rf-a", "rf-b"]}),
        (scenario(4, 2, preset="fixed-zmp"), {"name": "Prüfung ÄRGER straße",
                                              "tags": [own, "rf-b"]}),
        (scenario(4, 3), {"tags": [own]}),
        (scenario(4, 4), {"name": "launch, no tag of ours"}),
    ]
    ids, metas, presets = [], [], []
    for body, meta in records:
        ids.append(post(api, body)["id"])
        patch(api, ids[-1], meta)
        metas.append(meta)
        presets.append(body.get("preset"))
    queries: list[tuple[list[str], str | None, str | None]] = [
        ([own], None, None), ([own, "rf-a"], None, None), ([own, "rf-a", "rf-b"], None, None),
        (["rf-b", own], None, None), ([own], "fixed-zmp", None), ([own], None, "LAUNCH"),
        ([own], None, "floor"), ([own], None, "ärger"), ([own], None, "STRASSE"),
        ([own], None, "rf-a"), ([own], "fixed-zmp", "floor"), ([own], "paper-fig6", None),
        ([], None, "no tag of ours"),
    ]
    for tags, preset, q in queries:
        expected = [rid for rid, meta, p in zip(ids, metas, presets, strict=True)
                    if _matches(meta, p, tags, preset, q)][::-1]  # newest first
        params = {"tag": tags, **({"preset": preset} if preset else {}), **({"q": q} if q else {})}
        got = [i["id"] for i in listed(api, **params)]
        if not tags:  # every run of the session: keep those of this test
            got = [rid for rid in got if rid in ids]
        assert got == expected, (tags, preset, q)
    assert len([i for i in listed(api, tag=own, preset="fixed-zmp")]) == 2
    assert all(i["preset"] == "fixed-zmp" for i in listed(api, tag=own, preset="fixed-zmp"))


@pytest.mark.parametrize("params,field", [
    ({"preset": "no-such-preset"}, "preset"), ({"tag": "-x"}, "tag"), ({"q": ""}, "q"),
    ({"sort": "pitch.nothing"}, "sort"), ({"sort": "--created_at"}, "sort"),
    ({"sort": "pitch"}, "sort"), ({"q": "x" * 201}, "q")])
def test_bad_listing_filters_are_422_naming_them(api: httpx.Client, params: dict[str, str],
                                                 field: str) -> None:
    r = api.get("/api/v1/runs", params=params)
    assert r.status_code == 422, r.text[:300]
    fields = [e["field"] for e in r.json()["errors"]]
    assert len(fields) == 1 and fields[0].split("[")[0] == field, fields
    if field == "sort":  # says what is allowed
        message = r.json()["detail"]
        assert "created_at" in message and "pitch.settling_time_s" in message
        assert "arm.voltage_peak_v" in message


def _value(body: dict[str, Any], name: str) -> Any:
    prefix, key = name.split(".", 1)
    return body["metrics"][prefix].get(key)


def reference_order(bodies: list[dict[str, Any]], sort: str) -> list[str]:
    """The documented order, from the runs' own bodies: by the value (either direction), runs
    without it last, ties newest first (two stable sorts: newest first, then by value)."""
    newest = sorted(bodies, key=lambda b: b["created_at"], reverse=True)
    key = sort.removeprefix("-")
    if key == "created_at":
        return [b["id"] for b in (newest if sort.startswith("-") else newest[::-1])]
    have = [b for b in newest if _value(b, key) is not None]
    lacking = [b for b in newest if _value(b, key) is None]
    have = sorted(have, key=lambda b: _value(b, key), reverse=sort.startswith("-"))
    return [b["id"] for b in have + lacking]


@pytest.fixture(scope="module")
def sorted_runs(app_client: httpx.Client) -> tuple[str, list[dict[str, Any]]]:
    """Seven runs with one tag: pitch steps of 0.3..1.5 m/s, 2.5 s long (a rise time) or 1 s
    (none); two share a pitch step and length (a tie in every pitch metric)."""
    own = "rec-sorted"
    steps = [(0.3, 2.5), (0.9, 1.0), (0.6, 2.5), (1.5, 2.5), (0.6, 2.5), (1.2, 1.0), (0.45, 1.0)]
    ids = []
    for i, (pitch_mps, duration_s) in enumerate(steps):
        ids.append(post(app_client, scenario(5, i, duration_s, pitch_mps))["id"])
        patch(app_client, ids[-1], {"tags": [own], "name": f"sorted run {i}"})
    return own, [app_client.get(f"/api/v1/runs/{rid}").json() for rid in ids]


SORTS = ["pitch.peak_accel_g", "-pitch.peak_accel_g", "pitch.rise_time_s", "-pitch.rise_time_s",
         "arm.voltage_peak_v", "-arm.voltage_peak_v", "created_at", "-created_at",
         "roll.overshoot_pct", "-pitch.tipover"]


def test_the_runs_have_ties_and_missing_values(
        sorted_runs: tuple[str, list[dict[str, Any]]]) -> None:
    """The sort tests below see both cases the rule is about."""
    bodies = sorted_runs[1]
    assert _value(bodies[2], "pitch.peak_accel_g") == _value(bodies[4], "pitch.peak_accel_g")
    rise = [_value(b, "pitch.rise_time_s") for b in bodies]
    assert None in rise and len({r for r in rise if r is not None}) >= 1


@pytest.mark.parametrize("sort", SORTS)
def test_sorting_matches_the_runs_own_metric_values(
        api: httpx.Client, sorted_runs: tuple[str, list[dict[str, Any]]], sort: str) -> None:
    own, bodies = sorted_runs
    got = [i["id"] for i in listed(api, tag=own, sort=sort)]
    assert got == reference_order(bodies, sort)


@pytest.mark.parametrize("sort", ["-arm.voltage_peak_v", "pitch.rise_time_s", "created_at",
                                  "-created_at"])
@pytest.mark.parametrize("limit", [1, 2, 3])
def test_pages_of_a_filtered_sorted_listing_hold_every_run_once(
        api: httpx.Client, sorted_runs: tuple[str, list[dict[str, Any]]], sort: str,
        limit: int) -> None:
    own, bodies = sorted_runs
    seen, before, pages = [], None, 0
    while pages <= len(bodies):  # bounded: a cursor that does not move fails, not hangs
        params = {"tag": own, "q": "SORTED run", "sort": sort, "limit": limit,
                  **({"before": before} if before else {})}
        page = api.get("/api/v1/runs", params=params).json()
        assert 0 < len(page["items"]) <= limit
        seen += [i["id"] for i in page["items"]]
        pages += 1
        before = page["next_before"]
        if before is None:
            break
        assert before == page["items"][-1]["id"]
    assert seen == reference_order(bodies, sort)
    assert len(seen) == len(set(seen)) == len(bodies) and pages == -(-len(bodies) // limit)


def test_a_cursor_outside_the_listing_is_404_naming_before(
        api: httpx.Client, sorted_runs: tuple[str, list[dict[str, Any]]], record: str) -> None:
    r = api.get("/api/v1/runs", params={"tag": sorted_runs[0], "before": record})
    assert r.status_code == 404
    assert r.json()["errors"][0]["field"] == "before" and record in r.json()["detail"]


def _deleted_at(detail: str) -> datetime:
    stamp = re.search(r"deleted at (\S+Z)", detail)
    assert stamp, detail
    return datetime.fromisoformat(stamp.group(1).replace("Z", "+00:00"))


def test_delete_is_204_then_every_form_is_410_until_it_is_stored_again(
        api: httpx.Client) -> None:
    body = scenario(6, 0)
    rid = post(api, body)["id"]
    patch(api, rid, {"name": "to go", "tags": ["rec-deleted"]})
    start = datetime.now(UTC).replace(microsecond=0)
    r = api.delete(f"/api/v1/runs/{rid}")
    end = datetime.now(UTC)
    assert r.status_code == 204 and r.content == b""
    api_forms = [f"/api/v1/runs/{rid}", f"/api/v1/runs/{rid}?format=npz",
                 f"/api/v1/runs/{rid}/series.csv", f"/api/v1/runs/{rid}/metrics.csv",
                 f"/api/v1/runs/{rid}/scenario.yaml"]
    for path in api_forms:
        gone = api.get(path)
        assert gone.status_code == 410, path
        assert gone.headers["content-type"] == "application/problem+json"
        problem = gone.json()
        assert problem["type"] == "urn:kdmr:problem:gone" and problem["status"] == 410
        assert problem["errors"][0]["field"] == "run_id" and rid in problem["detail"]
        assert start <= _deleted_at(problem["detail"]) <= end, path
    for path in (f"/r/{rid}", f"/r/{rid}/summary", f"/r/{rid}/offline.html"):
        page = api.get(path, headers={"host": "tools.example.org"})
        assert page.status_code == 410, path
        assert page.headers["content-type"].startswith("text/html")
        assert "was deleted" in page.text and rid in page.text
        assert f"{end:%Y-%m-%d}" in page.text  # when
        assert 'href="http://tools.example.org/"' in page.text  # home, at the reader's address
    assert listed(api, tag="rec-deleted") == []
    assert rid not in [i["id"] for i in listed(api)]
    assert api.delete(f"/api/v1/runs/{rid}").status_code == 410  # twice: gone
    assert api.patch(f"/api/v1/runs/{rid}", json={"name": "x"}).status_code == 410
    again = post(api, body, status=201)  # stored again: a new record of the same content
    assert again["id"] == rid and [again[k] for k in META] == [None, None, [], None]
    assert datetime.fromisoformat(again["created_at"].replace("Z", "+00:00")) > end
    assert api.get(f"/api/v1/runs/{rid}").status_code == 200
    assert api.get(f"/r/{rid}/summary").status_code == 200
    assert api.delete(f"/api/v1/runs/{rid}").status_code == 204  # its tombstone was removed


def test_deleting_an_unknown_run_is_404_and_a_malformed_id_422(api: httpx.Client) -> None:
    r = api.delete("/api/v1/runs/aaaaaaaaaaaaaaaa")
    assert r.status_code == 404 and r.json()["errors"][0]["field"] == "run_id"
    assert api.patch("/api/v1/runs/aaaaaaaaaaaaaaaa", json={}).status_code == 404
    assert api.delete("/api/v1/runs/NOT-AN-ID").status_code == 422


def test_the_new_answers_fit_the_openapi_schema(api: httpx.Client) -> None:
    spec = api.get("/openapi.json").json()
    rid = post(api, scenario(7, 0))["id"]
    check(spec, "/api/v1/runs/{run_id}", "patch",
          api.patch(f"/api/v1/runs/{rid}", json={"name": "n", "tags": ["t"]}))
    check(spec, "/api/v1/runs/{run_id}", "patch",
          api.patch(f"/api/v1/runs/{rid}", json={"tags": ["-"]}))
    check(spec, "/api/v1/runs", "get",
          api.get("/api/v1/runs", params={"tag": "t", "sort": "-arm.voltage_peak_v"}))
    check(spec, "/api/v1/runs", "get", api.get("/api/v1/runs", params={"sort": "x"}))
    deleted = api.delete(f"/api/v1/runs/{rid}")
    assert "204" in spec["paths"]["/api/v1/runs/{run_id}"]["delete"]["responses"]
    assert deleted.status_code == 204
    check(spec, "/api/v1/runs/{run_id}", "delete", api.delete(f"/api/v1/runs/{rid}"))
    for template in ("/api/v1/runs/{run_id}", "/api/v1/runs/{run_id}/series.csv",
                     "/api/v1/runs/{run_id}/metrics.csv", "/api/v1/runs/{run_id}/scenario.yaml",
                     "/r/{run_id}", "/r/{run_id}/summary", "/r/{run_id}/offline.html"):
        check(spec, template, "get", api.get(template.replace("{run_id}", rid)))
    params = {p["name"]: p for p in spec["paths"]["/api/v1/runs"]["get"]["parameters"]}
    assert {"tag", "preset", "q", "sort"} <= set(params)
    assert all(params[n]["description"] for n in ("tag", "preset", "q", "sort"))
    assert "-pitch.settling_time_s" in params["sort"]["schema"]["enum"]
    body = spec["components"]["schemas"]["RunPatch"]
    assert body["additionalProperties"] is False
    assert set(body["properties"]) == {"name", "notes", "tags"}
    for model in ("RunResponse", "RunSummary"):
        fields = spec["components"]["schemas"][model]["properties"]
        assert all(fields[k].get("description") for k in META), model


def test_the_service_methods_give_what_rest_gives(api: httpx.Client) -> None:
    """The dashboard and the CLI will call the service directly: the same answers."""
    service = api.app.state.service  # type: ignore[attr-defined]
    rid = post(api, scenario(8, 0))["id"]
    summary = service.update_run_meta(rid, RunPatch(name="svc", tags=["rec-svc"]),
                                      "http://testserver")
    assert summary.name == "svc" and summary.tags == ["rec-svc"]
    page = service.recent_runs(10, None, "http://testserver", tags=["rec-svc"],
                               sort="-arm.voltage_peak_v")
    assert [i.model_dump(mode="json") for i in page.items] == listed(
        api, tag="rec-svc", sort="-arm.voltage_peak_v")
    service.delete_run(rid)
    assert api.get(f"/api/v1/runs/{rid}").status_code == 410


def test_a_configured_browser_origin_may_patch_and_delete(tmp_path: Path) -> None:
    """CORS preflights for the new methods pass for the configured origin only."""
    settings = Settings(data_dir=tmp_path, cors_origins=["https://tools.example.org"])
    with TestClient(create_app(settings, dashboard=False)) as client:
        for method in ("PATCH", "DELETE"):
            ok = client.options("/api/v1/runs/aaaaaaaaaaaaaaaa", headers={
                "origin": "https://tools.example.org", "access-control-request-method": method,
                "access-control-request-headers": "content-type"})
            assert ok.status_code == 200, method
            assert method in ok.headers["access-control-allow-methods"]
            evil = client.options("/api/v1/runs/aaaaaaaaaaaaaaaa", headers={
                "origin": "https://evil.example", "access-control-request-method": method})
            assert evil.status_code == 400, method


def test_a_read_only_key_can_neither_edit_nor_delete_its_run(tmp_path: Path) -> None:
    """Keys open GETs of their one run; PATCH and DELETE want the team's token."""
    token = "team-token-0123456789abcdef"
    bearer = {"Authorization": f"Bearer {token}"}
    settings = Settings(data_dir=tmp_path, auth_token=[token], share_keys=True)
    with TestClient(create_app(settings, dashboard=False)) as client:
        body = client.post("/api/v1/runs", json=scenario(9, 0), headers=bearer).json()
        rid, key = body["id"], body["read_only_url"].split("?key=")[1]
        assert client.get(f"/api/v1/runs/{rid}?key={key}").status_code == 200
        assert client.patch(f"/api/v1/runs/{rid}?key={key}",
                            json={"name": "x"}).status_code == 401
        assert client.delete(f"/api/v1/runs/{rid}?key={key}").status_code == 401
        assert client.get(f"/api/v1/runs/{rid}", headers=bearer).json() == body
        assert client.patch(f"/api/v1/runs/{rid}", json={"name": "x"},
                            headers=bearer).status_code == 200
