"""Runs as team records in the store itself: the listing's filters, orders and pages against a
reference written in Python (Hypothesis), the v2 -> v3 migration of a real file, deletions
that survive SIGKILL, concurrent edits, and a read-only store that refuses edits clearly.
"""

from __future__ import annotations

import hashlib
import random
import signal
import sqlite3
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st

from kdmr_core.run import MODEL_VERSION, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve, run_id
from server.bodies import result_parts
from server.config import Settings
from server.main import create_app
from server.store import (
    FILENAME,
    SCHEMA_VERSION,
    RunFilter,
    RunGoneError,
    RunMeta,
    RunNotFoundError,
    RunStore,
    encode_series,
)
from server.store.codec import SERIES_CODEC, dumps
from server.store.schema import APPLICATION_ID, MIGRATIONS, TABLES
from tests.conftest import LiveServer
from tests.test_faults import READ_ONLY

ROOT = Path(__file__).resolve().parents[1]
NAMES = [None, "Soft launch", "soft LAUNCH two", "Prüfung", "PRÜFUNG groß", "straße", "floor"]
NOTES = [None, "tested on the floor", "FLOOR and launch", "", "notes only"]
TAGS = ["a", "b", "c", "floor-1"]
PRESETS = [None, "fixed-zmp", "paper-fig6"]
#: Metric values drawn from few choices, so ties and missing values are common.
ACCEL = [None, 0.1, 0.2, 0.2, 0.35, 1e-9]
VOLTAGE = ["missing", None, 4.5, 7.25, 7.25, 12.0]
STATUS = ["ok", "diverged", "ok", "missing"]
SORTS = ["created_at", "-created_at", "pitch.peak_accel_g", "-pitch.peak_accel_g",
         "arm.voltage_peak_v", "-arm.voltage_peak_v", "pitch.tipover", "-pitch.tipover",
         "arm.status", "-arm.status"]


def _runs(n: int = 40) -> list[dict[str, Any]]:
    """Synthetic runs (fixed seed): metadata and the metrics the sorts read."""
    rng = random.Random(20260613)
    runs = []
    for i in range(n):
        arm: dict[str, Any] = {}
        for key, choices in (("voltage_peak_v", VOLTAGE), ("status", STATUS)):
            value = rng.choice(choices)
            if value != "missing":
                arm[key] = value
        runs.append({"id": f"run{i:03d}", "preset": rng.choice(PRESETS),
                     "name": rng.choice(NAMES), "notes": rng.choice(NOTES),
                     "tags": rng.sample(TAGS, rng.randint(0, 3)),
                     "metrics": {"pitch": {"peak_accel_g": rng.choice(ACCEL),
                                           "tipover": rng.random() < 0.3}, "arm": arm}})
    return runs


RUNS = _runs()


@pytest.fixture(scope="module")
def listing_store(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunStore]:
    store = RunStore(tmp_path_factory.mktemp("listing") / FILENAME)
    for run in RUNS:
        store.save(run["id"], "test", {"preset": run["preset"], "i": run["id"]}, {},
                   run["metrics"], {"t_s": [0.0]})
        store.update_meta(run["id"], name=run["name"], notes=run["notes"], tags=run["tags"])
    yield store
    store.close()


def _value(run: dict[str, Any], name: str) -> Any:
    prefix, key = name.split(".")
    return run["metrics"][prefix].get(key)


def reference(tags: list[str], preset: str | None, q: str | None, sort: str) -> list[str]:
    """The documented listing, computed in Python from the runs as made above."""
    def keep(run: dict[str, Any]) -> bool:
        text = [(run[k] or "").casefold() for k in ("name", "notes")]
        return (all(t in run["tags"] for t in tags)
                and (preset is None or run["preset"] == preset)
                and (not q or any(q.casefold() in t for t in text)))

    newest = [r for r in reversed(RUNS) if keep(r)]  # stored in order: newest last
    key = sort.removeprefix("-")
    if key == "created_at":
        return [r["id"] for r in (newest if sort.startswith("-") else newest[::-1])]
    have = sorted((r for r in newest if _value(r, key) is not None),
                  key=lambda r: _value(r, key), reverse=sort.startswith("-"))  # stable
    return [r["id"] for r in have] + [r["id"] for r in newest if _value(r, key) is None]


@settings(max_examples=150, deadline=None)
@given(tags=st.lists(st.sampled_from(TAGS), max_size=2),
       preset=st.sampled_from(PRESETS),
       q=st.sampled_from([None, "launch", "LAUNCH", "prüfung", "STRASSE", "floor", "x"]),
       sort=st.sampled_from(SORTS), limit=st.integers(1, 9))
def test_every_page_of_every_listing_matches_the_reference(
        listing_store: RunStore, tags: list[str], preset: str | None, q: str | None,
        sort: str, limit: int) -> None:
    """Pages joined by their cursors give the reference listing, each run exactly once."""
    listing = RunFilter(tuple(tags), preset, q, sort)
    seen: list[str] = []
    before = None
    for _ in range(len(RUNS) + 1):  # bounded: a cursor that does not move fails, not hangs
        page = listing_store.recent(limit + 1, before, listing)
        seen += [r.id for r in page[:limit]]
        if len(page) <= limit:
            break
        before = page[limit - 1].id
    else:
        pytest.fail("the pages never ended")
    assert seen == reference(tags, preset, q, sort)
    for summary in listing_store.recent(3, None, listing):
        run = RUNS[int(summary.id[3:])]
        assert (summary.meta.name, summary.meta.notes, list(summary.meta.tags)) == (
            run["name"] or None, run["notes"] or None, run["tags"])


def test_the_synthetic_runs_cover_ties_nulls_and_missing_keys() -> None:
    accel = [_value(r, "pitch.peak_accel_g") for r in RUNS]
    volts = [r["metrics"]["arm"] for r in RUNS]
    assert None in accel and len(accel) > len(set(accel))  # nulls and ties
    assert any("voltage_peak_v" not in v for v in volts)  # the key missing
    assert any(v.get("voltage_peak_v", 0) is None for v in volts)  # present but null


def test_a_cursor_outside_the_filtered_listing_is_refused(listing_store: RunStore) -> None:
    outside = next(r["id"] for r in RUNS if "a" not in r["tags"])
    with pytest.raises(RunNotFoundError, match="not stored, deleted, or left out") as refused:
        listing_store.recent(5, outside, RunFilter(("a",)))
    assert refused.value.field == "before"
    with pytest.raises(ValueError, match="sort"):
        RunFilter(sort="pitch.nothing")


def _real_parts(i: int) -> tuple[str, tuple[Any, ...]]:
    scenario = resolve(ScenarioIn.model_validate(
        {"duration_s": 0.3, "pitch": {"v_des": [[0.1, 0.2 + 0.1 * i]]}}))
    return run_id(scenario, MODEL_VERSION), result_parts(run_scenario(scenario))


def _v2_file(path: Path, runs: list[tuple[str, tuple[Any, ...]]]) -> None:
    """A store as version 2 wrote it: the first two migrations only, runs in v1 columns."""
    db = sqlite3.connect(path, isolation_level=None)
    db.execute("BEGIN")
    for migrate in MIGRATIONS[:2]:
        migrate(db)
    db.execute("PRAGMA user_version = 2")
    for i, (rid, (scenario, designs, metrics, series)) in enumerate(runs):
        names, lengths, blob = encode_series(series)
        db.execute("INSERT INTO runs (id, created_at, model_version, preset, scenario_json, "
                   "designs_json, metrics_json, series_names, series_lengths, series_codec, "
                   "series_blob) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                   (rid, f"2025-01-0{i + 1}T00:00:00+00:00", MODEL_VERSION,
                    scenario.get("preset"), dumps(scenario), dumps(designs), dumps(metrics),
                    names, lengths, SERIES_CODEC, blob))
    db.execute("COMMIT")
    db.close()


def test_a_version_2_file_migrates_in_place_and_keeps_its_runs(tmp_path: Path) -> None:
    runs = [_real_parts(i) for i in range(3)]
    path = tmp_path / FILENAME
    _v2_file(path, runs)
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA user_version").fetchone()[0] == 2
    assert db.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    db.close()
    store = RunStore(path)
    try:
        db = sqlite3.connect(path)
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION == 3
        for table, columns in TABLES.items():
            assert tuple(r[1] for r in db.execute(f"PRAGMA table_info({table})")) == columns
        db.close()
        for rid, (scenario, designs, metrics, series) in runs:
            stored = store.get(rid)
            assert stored is not None
            assert (stored.scenario, stored.designs, stored.metrics) == (scenario, designs,
                                                                         metrics)
            assert all((stored.series[k] == v).all() for k, v in series.items())
            assert stored.meta == RunMeta()
        assert [r.id for r in store.recent(10)] == [rid for rid, _ in runs][::-1]
    finally:
        store.close()
    with TestClient(create_app(Settings(data_dir=tmp_path))) as api:
        rid = runs[1][0]
        body = api.get(f"/api/v1/runs/{rid}").json()
        assert [body[k] for k in ("name", "notes", "tags", "updated_at")] == [None, None, [],
                                                                              None]
        assert body["created_at"] == "2025-01-02T00:00:00.000000Z"
        assert api.patch(f"/api/v1/runs/{rid}", json={"name": "old run"}).json()[
            "name"] == "old run"
        assert [i["name"] for i in api.get("/api/v1/runs").json()["items"]] == [
            None, "old run", None]
        assert api.delete(f"/api/v1/runs/{runs[0][0]}").status_code == 204
        assert api.get(f"/api/v1/runs/{runs[0][0]}").status_code == 410


_DELETE_THEN_WAIT = """
import sys, time
from pathlib import Path
from server.store import RunStore
store = RunStore(Path(sys.argv[1]))
store.delete(sys.argv[2])
store.update_meta(sys.argv[3], name="renamed", tags=["kept"])
print("done", flush=True)
time.sleep(600)
"""


def test_a_delete_and_an_edit_survive_sigkill_right_after_they_return(tmp_path: Path) -> None:
    path = tmp_path / FILENAME
    store = RunStore(path)
    for i in range(2):
        store.save(f"run{i}", "test", {"i": i}, {}, {}, {"t_s": [0.0, 1.0]})
    store.close()
    proc = subprocess.Popen([sys.executable, "-c", _DELETE_THEN_WAIT, str(path), "run0",
                             "run1"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "done"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    store = RunStore(path)
    try:
        assert store.get("run0") is None
        gone = store.missing("run0")
        assert isinstance(gone, RunGoneError) and gone.deleted_at is not None
        meta = store.meta("run1")
        assert (meta.name, meta.tags) == ("renamed", ("kept",)) and meta.updated_at is not None
        assert type(store.missing("never")) is RunNotFoundError  # unknown, not gone
        with pytest.raises(RunGoneError):
            store.delete("run0")
        store.save("run0", "test", {"i": 0}, {}, {}, {"t_s": [0.0, 1.0]})  # back again
        assert store.get("run0") is not None
        assert type(store.missing("run0")) is RunNotFoundError  # the tombstone went
    finally:
        store.close()


def test_concurrent_edits_of_different_fields_lose_nothing(tmp_path: Path) -> None:
    """Each edit reads and writes inside one write transaction: no edit undoes another."""
    store = RunStore(tmp_path / FILENAME)
    try:
        store.save("run", "test", {}, {}, {}, {"t_s": [0.0]})
        edits = {"name": [f"name {i}" for i in range(40)],
                 "notes": [f"notes {i}" for i in range(40)],
                 "tags": [[f"t{i}"] for i in range(40)]}

        def edit(field: str) -> None:
            for value in edits[field]:
                store.update_meta("run", **{field: value})

        threads = [threading.Thread(target=edit, args=(f,)) for f in edits]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        meta = store.meta("run")
        assert (meta.name, meta.notes, meta.tags) == ("name 39", "notes 39", ("t39",))
    finally:
        store.close()


@pytest.mark.server
def test_a_read_only_store_refuses_edits_and_deletions_clearly_and_changes_nothing(
        tmp_path: Path) -> None:
    store = RunStore(tmp_path / FILENAME)
    rid, parts = _real_parts(7)
    store.insert(rid, MODEL_VERSION, *parts)
    store.update_meta(rid, name="as it was", tags=["kept"])
    store.close()
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in tmp_path.iterdir()}
    server = LiveServer(tmp_path, prefix=[*READ_ONLY, str(tmp_path)])
    try:
        with httpx.Client(base_url=server.url, timeout=60) as api:
            body = api.get(f"/api/v1/runs/{rid}").json()
            for method, kwargs, refused in (
                    ("PATCH", {"json": {"name": "changed"}}, "cannot be changed"),
                    ("DELETE", {}, "not deleted")):
                r = api.request(method, f"/api/v1/runs/{rid}", **kwargs)
                assert r.status_code == 503, r.text
                problem = r.json()
                assert problem["type"] == "urn:kdmr:problem:store_error"
                assert problem["errors"][0]["field"] == "store"
                assert "read-only" in problem["detail"] and refused in problem["detail"]
                assert str(tmp_path / FILENAME) in problem["detail"]
            after = api.get(f"/api/v1/runs/{rid}").json()
            assert after == body and after["name"] == "as it was"
            assert [i["id"] for i in api.get("/api/v1/runs", params={"tag": "kept"}).json()[
                "items"]] == [rid]
    finally:
        server.stop()
    assert {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in tmp_path.iterdir()} == before

