"""The run store on real SQLite files: round trips, idempotency, refusal of foreign files,
concurrent writers and writers killed mid-write."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest
import zstandard
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from unusable_stores import UNUSABLE

from server.store import (
    APPLICATION_ID,
    SCHEMA_VERSION,
    SERIES_CODEC,
    RunConflictError,
    RunNotFoundError,
    RunStore,
    StoreError,
    decode_series,
    encode_series,
)
from server.store.codec import dumps, loads

ROOT = Path(__file__).resolve().parents[1]


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def synthetic(writer: int, i: int, n: int = 1000) -> dict:
    """A run's parts, reproducible from (writer, i); the series are generic names."""
    rng = np.random.default_rng([writer, i])
    series = {"t_s": np.arange(n) * 1e-3, "ee.x_m": rng.normal(size=n),
              "q.1_rad": rng.normal(size=n), "motor.1_v": rng.uniform(-48, 48, size=n)}
    return {"run_id": f"w{writer}i{i:06d}", "model_version": "test",
            "scenario": {"preset": None, "writer": writer, "i": i, "dt_s": 1e-3},
            "designs": {"lqr": {"pitch": {"K": rng.normal(size=(2, 3)).tolist()}}},
            "metrics": {"pitch": {"peak_accel_g": float(rng.uniform())},
                        "arm": {"tracking_rms_m": float(rng.uniform()), "steps": []}},
            "series": series}


def assert_same(store: RunStore, parts: dict) -> None:
    run = store.get(parts["run_id"])
    assert run is not None, parts["run_id"]
    assert (run.model_version, run.scenario, run.designs, run.metrics) == (
        parts["model_version"], parts["scenario"], parts["designs"], parts["metrics"])
    assert list(run.series) == list(parts["series"])
    for name, values in parts["series"].items():
        assert np.array_equal(bits(run.series[name]), bits(values)), name


@pytest.fixture()
def store(tmp_path: Path):
    s = RunStore(tmp_path / "runs.sqlite3")
    yield s
    s.close()


def test_series_round_trip_bit_for_bit(store: RunStore) -> None:
    """Signed zeros, subnormals, extremes, NaN payloads, unequal lengths and empty series."""
    odd = np.array([-0.0, 0.0, 5e-324, -2.2250738585072014e-308, 1.7976931348623157e308,
                    np.inf, -np.inf, np.pi, 1 / 3])
    nan = np.array([0x7FF8000000000001, 0xFFF0000000000F00], dtype=np.uint64).view(np.float64)
    series = {"t_s": np.linspace(0, 1, 9), "odd": odd, "nan_payloads": nan, "empty": np.array([]),
              "ünï.côde [m]": np.arange(3.0)}
    store.save("r1", "1", {"preset": None}, {}, {}, series)
    for run in (store.get("r1"),):
        assert run is not None
        assert list(run.series) == list(series)
        for name, values in series.items():
            assert np.array_equal(bits(run.series[name]), bits(values)), name
            assert run.series[name].dtype == np.float64
            assert not run.series[name].flags.writeable


@settings(max_examples=25, deadline=None)
@given(st.dictionaries(st.text(min_size=1, max_size=12),
                       arrays(np.float64, st.integers(0, 40),
                              elements=st.floats(allow_nan=True, allow_infinity=True)),
                       max_size=6))
def test_codec_inverts_itself(series: dict[str, np.ndarray]) -> None:
    """decode(encode(s)) gives every name, in order, and every float bit for bit."""
    names, lengths, blob = encode_series(series)
    back = decode_series(names, lengths, SERIES_CODEC, blob)
    assert list(back) == list(series)
    for name, values in series.items():
        assert np.array_equal(bits(back[name]), bits(values))


def test_runs_stored_with_the_first_codec_still_read() -> None:
    """Series written by the first version (shuffle + zlib) decode bit for bit."""
    values = np.sin(np.linspace(0, 7, 500))
    shuffled = values.astype("<f8").view(np.uint8).reshape(-1, 8).T.tobytes()
    back = decode_series('["s"]', "[500]", "f8le-shuffle-zlib", zlib.compress(shuffled, 6))
    assert np.array_equal(bits(back["s"]), bits(values))
    with pytest.raises(ValueError, match="codec"):
        decode_series('["s"]', "[500]", "f8le-other", b"")


def test_new_codec_keeps_the_documented_byte_layout() -> None:
    """The compiled shuffle writes what numpy's transpose of the float bytes is (the layout
    every stored run has), and a blob made that way decodes bit for bit."""
    values = np.random.default_rng(3).normal(size=777)
    planes = values.astype("<f8").view(np.uint8).reshape(-1, 8).T.tobytes()
    _, _, blob = encode_series({"s": values})
    assert zstandard.ZstdDecompressor().decompress(blob) == planes
    made = zstandard.ZstdCompressor().compress(planes)
    back = decode_series('["s"]', "[777]", SERIES_CODEC, made)
    assert np.array_equal(bits(back["s"]), bits(values))


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-2**53, 2**53) | st.text(max_size=8)
    | st.floats(allow_nan=False, allow_infinity=False),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                 max_size=4),
    max_leaves=20)


@settings(max_examples=60, deadline=None)
@given(JSON_VALUES)
def test_stored_json_reads_back_as_the_standard_library_reads_it(value: object) -> None:
    """The store's JSON text is JSON: the standard library reads it as the value written,
    and the store reads what the standard library writes (the rows of older versions)."""
    assert json.loads(dumps(value)) == value
    assert loads(json.dumps(value)) == value


@pytest.mark.parametrize("value", [float("nan"), {"K": [[1.0, float("inf")]]},
                                   [{"a": (0.0, -float("inf"))}], np.float64("nan")])
def test_stored_json_refuses_non_finite_floats(value: object) -> None:
    """NaN and infinities are refused, as ``json.dumps(allow_nan=False)`` refuses them
    (orjson alone would store them as null)."""
    with pytest.raises(ValueError, match="not JSON compliant"):
        dumps(value)
    with pytest.raises(ValueError):
        json.dumps(value, allow_nan=False, default=float)


def test_codec_is_compact_on_smooth_series() -> None:
    """Shuffled and compressed, smooth series take well under 8 bytes a float (not JSON)."""
    t = np.arange(6001) * 1e-3
    series = {"t_s": t, "v_mps": 3.5 * (1 - np.exp(-t)), "zmp_norm": 0.1 * np.sin(3 * t)}
    _, _, blob = encode_series(series)
    assert len(blob) < 0.75 * 8 * 3 * t.size


def test_same_id_is_stored_once(store: RunStore) -> None:
    """Saving an id again keeps the first row (first created_at) and returns it."""
    parts = synthetic(0, 1)
    first = store.save(**parts)
    again = store.save(**{**parts, "scenario": {**parts["scenario"], "preset": "fixed-zmp"}})
    assert again.created_at == first.created_at and again.preset is None
    assert [r.id for r in store.recent(10)] == [parts["run_id"]]
    assert_same(store, parts)


def test_same_id_with_other_physics_is_refused(store: RunStore) -> None:
    parts = synthetic(0, 1)
    store.save(**parts)
    with pytest.raises(RunConflictError, match="w0i000001"):
        store.save(**{**parts, "scenario": {**parts["scenario"], "dt_s": 2e-3}})
    with pytest.raises(RunConflictError):
        store.save(**{**parts, "model_version": "other"})
    assert_same(store, parts)


def test_recent_pages_newest_first(store: RunStore) -> None:
    saved = [store.save(**synthetic(0, i)).id for i in range(7)]
    pages, before = [], None
    while True:
        page = store.recent(3, before)
        if not page:
            break
        pages.append([r.id for r in page])
        before = page[-1].id
    assert pages == [saved[6:3:-1], saved[3:0:-1], saved[0:1]]
    assert store.recent(2)[0].metrics == synthetic(0, 6)["metrics"]
    with pytest.raises(RunNotFoundError, match="nope") as info:
        store.recent(3, "nope")
    assert info.value.field == "before"


def test_new_store_is_wal_full_sync_and_versioned(tmp_path: Path) -> None:
    path = tmp_path / "runs.sqlite3"
    path.touch()  # an empty file is a new store (schema version 0)
    store = RunStore(path)
    assert store.database.connection().execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
    store.save(**synthetic(0, 0))
    store.close()
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert db.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    db.close()
    reopened = RunStore(path)
    assert_same(reopened, synthetic(0, 0))
    reopened.close()


@pytest.mark.parametrize("make,message", UNUSABLE)
def test_unusable_file_is_refused_and_left_untouched(tmp_path: Path, make, message: str) -> None:
    path = tmp_path / "runs.sqlite3"
    make(path)
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    with pytest.raises(StoreError, match=message) as info:
        RunStore(path)
    assert str(path) in str(info.value)
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before


def test_threads_writing_at_once_all_land(store: RunStore) -> None:
    errors: list[BaseException] = []

    def write(writer: int) -> None:
        try:
            for i in range(5):
                store.save(**synthetic(writer, i))
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(w,)) for w in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert len(store.recent(100)) == 40
    for w in range(8):
        for i in range(5):
            assert_same(store, synthetic(w, i))


def test_threads_saving_one_id_at_once_store_it_once(store: RunStore) -> None:
    """The race of two identical POSTs: every saver gets the one stored row back."""
    parts = synthetic(3, 3)
    barrier = threading.Barrier(6)
    results: list = []

    def save() -> None:
        barrier.wait()
        results.append(store.save(**parts))

    threads = [threading.Thread(target=save) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 6 and len({r.created_at for r in results}) == 1
    assert [r.id for r in store.recent(10)] == [parts["run_id"]]


WRITER = """
import sys
from pathlib import Path
sys.path.insert(0, {tests!r})
from test_store import synthetic
from server.store import RunStore
store = RunStore(Path({path!r}), busy_timeout_s=60)
writer, i = int(sys.argv[1]), 0
while True:
    store.save(**synthetic(writer, i, n=20000))
    print(i, flush=True)  # acknowledged: save() returned after the commit
    i += 1
"""


def test_writers_killed_mid_write_lose_no_acknowledged_run(tmp_path: Path) -> None:
    """Two processes write at once; SIGKILL both while they write; every run either of them
    acknowledged is intact, nothing stored is damaged, and the file passes integrity_check."""
    path = tmp_path / "runs.sqlite3"
    RunStore(path).close()
    code = WRITER.format(tests=str(ROOT / "tests"), path=str(path))
    procs = [subprocess.Popen([sys.executable, "-c", code, str(w)], cwd=ROOT,
                              stdout=subprocess.PIPE, text=True) for w in range(2)]
    acked: dict[int, list[int]] = {0: [], 1: []}
    try:
        for w, proc in enumerate(procs):
            assert proc.stdout is not None
            while len(acked[w]) < 8:
                line = proc.stdout.readline()
                assert line, f"writer {w} died (exit {proc.poll()})"
                acked[w].append(int(line))
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGKILL)
    for w, proc in enumerate(procs):
        out, _ = proc.communicate()
        acked[w] += [int(line) for line in out.split()]  # printed before the kill: acked too
        assert proc.returncode == -signal.SIGKILL

    db = sqlite3.connect(path)
    assert db.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
    db.close()
    store = RunStore(path)
    for w, done in acked.items():
        assert done == list(range(len(done)))
        for i in done:
            assert_same(store, synthetic(w, i, n=20000))
    for summary in store.recent(1000):  # at most one more per writer, and whole if there
        w, i = int(summary.id[1]), int(summary.id[3:])
        assert i <= len(acked[w])
        assert_same(store, synthetic(w, i, n=20000))
    store.close()


def _open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="counts /proc/self/fd")
def test_the_connections_of_ended_threads_are_closed(store: RunStore) -> None:
    """Each thread reads through its own connection (a study's, a dashboard session's
    worker); 50 threads that read once and end leave the process' descriptors as they
    were, give or take the last one's, while a live thread's connection keeps working."""
    db = store.database
    db.connection().execute("SELECT 1").fetchall()
    release, reading = threading.Event(), threading.Event()

    def live_reader() -> None:
        db.connection().execute("SELECT COUNT(*) FROM runs").fetchall()
        reading.set()
        release.wait(30)
        db.connection().execute("SELECT COUNT(*) FROM runs").fetchall()  # still open

    live = threading.Thread(target=live_reader)
    live.start()
    reading.wait(30)
    before = _open_fds()
    for _ in range(50):
        t = threading.Thread(
            target=lambda: db.connection().execute("SELECT COUNT(*) FROM runs").fetchall())
        t.start()
        t.join()
    # one connection is two descriptors (the file and its WAL): 50 of them were 100 more
    assert _open_fds() - before <= 4
    release.set()
    live.join(30)
    assert not live.is_alive()
