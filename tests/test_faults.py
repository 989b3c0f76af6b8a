"""Faults over real ``kdmr serve`` processes: SIGKILL during concurrent writes, a read-only
data folder, a full disk, and unusable store files at start-up.

The read-only folder and the full disk are real: the server runs in a private mount namespace
(``unshare --user --map-root-user --mount``, which works for root and for normal users alike)
on a read-only bind mount of its data folder, or on a 1 MiB tmpfs. The mounts vanish with the
process. (As root, ``chmod`` would restrict nothing.)
"""

from __future__ import annotations

import hashlib
import itertools
import re
import shutil
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import httpx
import numpy as np
import pytest
from unusable_stores import UNUSABLE

from server.schemas import ErrorOut, Health
from server.store import FILENAME, RunStore
from tests.conftest import LiveServer

pytestmark = pytest.mark.server

UNSHARE = shutil.which("unshare") or "/usr/bin/unshare"
#: Runs the rest of the command in a private user + mount namespace after the mount step in
#: ``script``, which gets the data folder as $1.
_NS = [UNSHARE, "--user", "--map-root-user", "--mount", "sh", "-c"]
READ_ONLY = [*_NS, 'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" && shift && '
                   'exec "$@"', "sh"]
TINY_DISK = [*_NS, 'mount -t tmpfs -o size=1m tmpfs "$1" && shift && exec "$@"', "sh"]


def bits(values: list[float]) -> np.ndarray:
    return np.array(values, dtype=np.float64).view(np.uint64)


def short(i: int, duration_s: float = 0.5) -> dict:
    """A distinct short run."""
    return {"duration_s": duration_s, "pitch": {"v_des": [[0.1, 0.01 * (i + 1)]]}}


def assert_stored_as_posted(store: RunStore, posted: dict) -> None:
    run = store.get(posted["id"])
    assert run is not None, posted["id"]
    assert (run.scenario, run.metrics, run.designs["lqr"]) == (
        posted["scenario"], posted["metrics"], posted["lqr"])
    assert list(run.series) == list(posted["series"])
    for name, values in posted["series"].items():
        assert np.array_equal(run.series[name].view(np.uint64), bits(values)), name


def test_sigkill_during_concurrent_writes_keeps_every_acknowledged_run(tmp_path: Path) -> None:
    """Two servers on one store, three clients each posting new runs; both servers are
    SIGKILLed while requests are in flight. Every run a client got a 201 for is in the store,
    bit for bit, and the file passes integrity_check."""
    servers = [LiveServer(tmp_path), LiveServer(tmp_path)]
    acked: list[dict] = []
    unexpected: list[str] = []
    lock = threading.Lock()
    counter = itertools.count()
    enough = threading.Event()
    stop = threading.Event()

    def client(server: LiveServer) -> None:
        with httpx.Client(base_url=server.url, timeout=60) as api:
            while not stop.is_set():
                try:
                    r = api.post("/api/v1/runs", json=short(next(counter)))
                except httpx.HTTPError:
                    return  # the server died under us: that request was not acknowledged
                with lock:
                    if r.status_code != 201:  # each is a new run: 201 Created
                        unexpected.append(r.text)
                        return
                    acked.append(r.json())
                    if len(acked) >= 12:
                        enough.set()

    threads = [threading.Thread(target=client, args=(s,)) for s in servers for _ in range(3)]
    try:
        for t in threads:
            t.start()
        assert enough.wait(timeout=120), f"too few runs acknowledged: {unexpected}"
        for s in servers:  # mid-flight: six clients are posting
            s.kill()
    finally:
        stop.set()
        for s in servers:
            s.stop()
        for t in threads:
            t.join()
    assert unexpected == []
    db = sqlite3.connect(tmp_path / FILENAME)
    assert db.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    db.close()
    store = RunStore(tmp_path / FILENAME)
    try:
        assert len({p["id"] for p in acked}) == len(acked) >= 12
        for posted in acked:
            assert_stored_as_posted(store, posted)
    finally:
        store.close()


def test_read_only_data_dir_serves_reads_and_refuses_writes_clearly(tmp_path: Path) -> None:
    writer = LiveServer(tmp_path)
    try:
        with httpx.Client(base_url=writer.url, timeout=60) as api:
            posted = [api.post("/api/v1/runs", json=short(i)).json() for i in range(2)]
    finally:
        writer.stop()
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in tmp_path.iterdir()}

    server = LiveServer(tmp_path, prefix=[*READ_ONLY, str(tmp_path)])
    try:
        with httpx.Client(base_url=server.url, timeout=60) as api:
            assert Health.model_validate(api.get("/healthz").json()).store == "read-only"
            for p in posted:  # reads: the same bodies (the link base is the new port)
                got = api.get(f"/api/v1/runs/{p['id']}").json()
                assert got == {**p, "share_url": got["share_url"]}
                assert api.get(f"/api/v1/runs/{p['id']}/series.csv").status_code == 200
                again = api.post("/api/v1/runs", json=short(posted.index(p)))
                assert again.status_code == 200 and again.json()["id"] == p["id"]
            listed = [i["id"] for i in api.get("/api/v1/runs").json()["items"]]
            assert listed == [p["id"] for p in reversed(posted)]
            r = api.post("/api/v1/runs", json=short(99))
            assert r.status_code == 503, r.text
            assert r.headers["content-type"] == "application/problem+json"
            error = ErrorOut.model_validate(r.json())
            assert error.errors[0].field == "store" and "read-only" in error.message
            assert "Retry-After" in r.headers
    finally:
        server.stop()
    after = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in tmp_path.iterdir()}
    assert after == before


def test_read_only_empty_dir_stops_the_server_with_a_clear_message(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("kdmr")
    done = subprocess.run([*READ_ONLY, str(tmp_path), str(exe), "serve", "--port", "0",
                           "--data-dir", str(tmp_path)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode != 0
    assert "read-only" in done.stderr and str(tmp_path / FILENAME) in done.stderr
    assert "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_full_disk_is_a_clear_503_and_reads_keep_working(tmp_path: Path) -> None:
    server = LiveServer(tmp_path, prefix=[*TINY_DISK, str(tmp_path)])
    try:
        with httpx.Client(base_url=server.url, timeout=60) as api:
            stored, refusal = [], None
            for i in range(60):  # ~100 kB a run: 1 MiB fills within a dozen
                r = api.post("/api/v1/runs", json=short(i, duration_s=2.0))
                if r.status_code != 201:
                    refusal = r
                    break
                stored.append(r.json())
            assert refusal is not None, "the tiny disk never filled"
            assert refusal.status_code == 503, refusal.text
            error = ErrorOut.model_validate(refusal.json())
            assert error.errors[0].field == "store" and "disk is full" in error.message
            assert len(stored) >= 1
            assert api.get("/healthz").status_code == 200
            for posted in stored:  # every acknowledged run reads back whole
                got = api.get(f"/api/v1/runs/{posted['id']}")
                assert got.status_code == 200 and got.json() == posted
            listed = {i["id"] for i in api.get("/api/v1/runs", params={"limit": 100}).json()
                      ["items"]}
            assert listed == {p["id"] for p in stored}
            r = api.post("/api/v1/runs", json=short(0, duration_s=2.0))  # stored: a read
            assert r.status_code == 200 and r.json()["id"] == stored[0]["id"]
    finally:
        server.stop()


@pytest.mark.parametrize("make,words", UNUSABLE)
def test_unusable_store_stops_start_up_and_is_never_written(tmp_path: Path, make,
                                                            words: str) -> None:
    path = tmp_path / FILENAME
    make(path)
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    exe = Path(sys.executable).with_name("kdmr")
    done = subprocess.run([str(exe), "serve", "--port", "0", "--data-dir", str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode != 0
    assert str(path) in done.stderr and re.search(words, done.stderr), done.stderr
    assert "Traceback" not in done.stderr
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [FILENAME]
