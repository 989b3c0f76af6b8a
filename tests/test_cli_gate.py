"""``kdmr run`` gates a CI job: exit statuses on healthy, diverging, tipping and over-voltage
scenarios, ``--check`` on registry metrics, ``--set`` equal to the same change in the file,
stdin, ``--json``, ``-o`` formats, ``kdmr runs`` and ``--server``. In-process (``main``)."""

from __future__ import annotations

import io
import json
from importlib.metadata import version
from pathlib import Path

import httpx
import pytest
from conftest import LiveServer

from server.cli import main
from server.cli.exits import BAD_INPUT, CHECK_FAILED, OK, UNAVAILABLE

SHORT = "duration_s: 2\n"


def kdmr(*argv: str, stdin: str | None = None, monkeypatch: pytest.MonkeyPatch | None = None,
         capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """Run ``kdmr argv`` in this process; its exit status, stdout and stderr."""
    if stdin is not None:
        assert monkeypatch is not None
        monkeypatch.setattr("sys.stdin", io.StringIO(stdin))
    with pytest.raises(SystemExit) as done:
        main(list(argv))
    out, err = capsys.readouterr()
    return int(done.value.code or 0), out, err


def test_version_is_the_package_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = kdmr("--version", capsys=capsys)
    assert code == 0 and out.strip() == f"kdmr {version('kdmr-tuner')}"


@pytest.mark.parametrize("scenario,code,failed", [
    (SHORT, OK, None),
    # Kv dt = 3 > 2: the sampled Cartesian loop is unstable (tests/test_arm_run.py)
    ("duration_s: 2\narm: {kp_x: 1.0e5, kv_x: 3000}\n", CHECK_FAILED, "arm.status==ok"),
    # a 1 cm half span: Model 1's floor ZMP (0.44 of 0.15 m) lies far outside it
    ("duration_s: 2\nplant: {half_span_pitch_m: 0.01}\n", CHECK_FAILED, "pitch.tipover==false"),
    # the arm's motors need ~9.6 V at the paper's stop: a 3 V supply is exceeded
    ("duration_s: 2\narm: {supply_v: 3.0}\n", CHECK_FAILED, "arm.voltage_limit_exceeded==false"),
    # Model 1 needs ~640 N at its jolt (>= 402 N to catch the pendulum): 300 N loses it
    ("preset: paper-fig5-left\nduration_s: 3\npitch: {f_max_n: 300}\n", CHECK_FAILED,
     "pitch.status==ok"),
])
def test_exit_status_follows_the_default_checks(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        scenario: str, code: int, failed: str | None) -> None:
    got, out, err = kdmr("run", "-", "--data-dir", str(tmp_path), stdin=scenario,
                         monkeypatch=monkeypatch, capsys=capsys)
    assert got == code, err
    assert "run " in out
    if failed is None:
        assert "check failed" not in err
    else:
        assert f"check failed: {failed}" in err
        again, _, _ = kdmr("run", "-", "--data-dir", str(tmp_path), "--no-default-checks",
                           stdin=scenario, monkeypatch=monkeypatch, capsys=capsys)
        assert again == OK


def test_a_check_on_a_registry_metric_gates(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """The paper's Model 1 stop jolts the robot by 0.7 g (the calibration of m_c)."""
    args = ("run", "-", "--data-dir", str(tmp_path))
    code, _, err = kdmr(*args, "--check", "pitch.peak_accel_g<=0.5", stdin=SHORT,
                        monkeypatch=monkeypatch, capsys=capsys)
    assert code == CHECK_FAILED and "check failed: pitch.peak_accel_g<=0.5 (got " in err
    assert float(err.split("(got ")[1].rstrip(")\n")) == pytest.approx(0.7, abs=1e-9)
    code, _, err = kdmr(*args, "--check", "pitch.peak_accel_g <= 0.75", "--check",
                        "arm.status==ok", stdin=SHORT, monkeypatch=monkeypatch, capsys=capsys)
    assert code == OK, err
    for bad, named in (("pitch.bogus>1", "unknown metric 'pitch.bogus'"),
                       ("pitch.peak_accel_g", "METRIC OP VALUE"),
                       ("arm.status>=ok", "compares numbers")):
        code, _, err = kdmr(*args, "--check", bad, stdin=SHORT, monkeypatch=monkeypatch,
                            capsys=capsys)
        assert code == BAD_INPUT and named in err and "Traceback" not in err


def test_json_output_equals_the_rest_body(tmp_path: Path, api: httpx.Client,
                                          monkeypatch: pytest.MonkeyPatch,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = kdmr("run", "-", "--data-dir", str(tmp_path), "--json",
                        "--check", "roll.peak_accel_g<1",
                        stdin='{"duration_s": 2, "preset": "paper-fig6"}',
                        monkeypatch=monkeypatch, capsys=capsys)
    assert code == OK
    printed = json.loads(out)
    rest = api.post("/api/v1/runs", json={"duration_s": 2, "preset": "paper-fig6"}).json()
    assert printed["id"] == rest["id"] and printed["metrics"] == rest["metrics"]
    assert printed["passed"] is True and printed["share_url"] is None  # no --public-url
    first = printed["checks"][0]
    assert first == {"check": "roll.peak_accel_g<1", "passed": True,
                     "value": rest["metrics"]["roll"]["peak_accel_g"]}


def test_set_equals_the_same_change_in_the_file(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    base = tmp_path / "base.yaml"
    base.write_text("duration_s: 2\npitch: {R: [[3.0e-5, 0], [0, 100]]}\n")
    changed = tmp_path / "changed.yaml"
    changed.write_text("duration_s: 2\npitch: {R: [[1.0e-4, 0], [0, 100]], "
                       "Q: [[1, 0.5, 0], [0.5, 1, 0], [0, 0, 0]]}\narm: {payload_kg: 8}\n")

    def run_id(*argv: str) -> str:
        code, out, err = kdmr("run", *argv, "--data-dir", str(tmp_path), "--json",
                              "--no-default-checks", capsys=capsys)
        assert code == OK, err
        return str(json.loads(out)["id"])

    expected = run_id(str(changed))
    # Q's off-diagonal entry sets its mirror (Q stays symmetric), as in the file
    assert run_id(str(base), "--set", "pitch.R[0][0]=1e-4", "--set", "pitch.Q[0][1]=0.5",
                  "--set", "pitch.Q[1][1]=1",
                  "--set", "arm.payload_kg=8") == expected
    assert run_id(str(base), "--set", "pitch.R[0][0]=2e-4") != expected
    for bad, named in (("pitch.R[0][0]=-1", "pitch.R: must be positive definite"),
                       ("bogus=1", "bogus"), ("pitch.R[0][0]", "PATH=VALUE"),
                       ("pitch.R[0][0]=yes", "a number")):
        code, _, err = kdmr("run", str(base), "--data-dir", str(tmp_path), "--set", bad,
                            capsys=capsys)
        assert code == BAD_INPUT and named in err, (bad, err)


def test_an_unknown_output_suffix_is_refused_before_running(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "s.yaml").write_text(SHORT)
    code, _, err = kdmr("run", str(tmp_path / "s.yaml"), "--data-dir", str(tmp_path / "d"),
                        "-o", str(tmp_path / "out.txt"), capsys=capsys)
    assert code == BAD_INPUT and "unknown suffix '.txt'" in err and ".html" in err
    assert not (tmp_path / "d").exists()  # nothing ran, nothing was stored


def test_runs_ls_show_and_export_on_the_local_store(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    store = ("--data-dir", str(tmp_path / "d"))
    code, out, _ = kdmr("run", "-", *store, "--json", "-o", str(tmp_path / "run.csv"),
                        stdin=SHORT, monkeypatch=monkeypatch, capsys=capsys)
    rid = json.loads(out)["id"]
    code, out, _ = kdmr("runs", "ls", *store, "--json", capsys=capsys)
    assert code == OK and [i["id"] for i in json.loads(out)["items"]] == [rid]
    code, out, _ = kdmr("runs", "show", rid, *store, capsys=capsys)
    assert code == OK and f"run {rid}" in out and "peak |a| [g]" in out
    code, _, _ = kdmr("runs", "export", rid, *store, "-o", str(tmp_path / "again.csv"),
                      capsys=capsys)
    assert (tmp_path / "again.csv").read_bytes() == (tmp_path / "run.csv").read_bytes()
    code, _, _ = kdmr("export", rid, *store, "-o", str(tmp_path / "run.html"), capsys=capsys)
    page = (tmp_path / "run.html").read_text()
    assert code == OK and rid in page and "<iframe" in page  # the offline copy
    code, _, err = kdmr("runs", "show", "aaaaaaaaaaaaaaaa", *store, capsys=capsys)
    assert code == UNAVAILABLE and "aaaaaaaaaaaaaaaa" in err


def test_server_option_posts_and_reads_over_rest(
        tmp_path: Path, live_server: LiveServer, live_api: httpx.Client,
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    remote = ("--server", live_server.url)
    code, out, err = kdmr("run", "-", *remote, "--json", stdin="duration_s: 1.5\n",
                          monkeypatch=monkeypatch, capsys=capsys)
    assert code == OK, err
    printed = json.loads(out)
    assert printed["share_url"] == f"{live_server.url}/r/{printed['id']}"
    assert live_api.get(f"/api/v1/runs/{printed['id']}").json()["metrics"] == printed["metrics"]
    code, out, _ = kdmr("runs", "ls", *remote, "--json", "--limit", "100", capsys=capsys)
    assert printed["id"] in [i["id"] for i in json.loads(out)["items"]]
    code, _, _ = kdmr("export", printed["id"], *remote, "-o", str(tmp_path / "s.csv"),
                      capsys=capsys)
    assert (tmp_path / "s.csv").read_bytes() == live_api.get(
        f"/api/v1/runs/{printed['id']}/series.csv").content
    code, _, err = kdmr("run", "-", *remote, stdin="duration_s: -1\n",
                        monkeypatch=monkeypatch, capsys=capsys)
    assert code == BAD_INPUT and "duration_s" in err
    code, _, err = kdmr("runs", "ls", "--server", "http://127.0.0.1:9", capsys=capsys)
    assert code == UNAVAILABLE and "cannot reach http://127.0.0.1:9" in err


def test_runs_edit_ls_filters_and_rm(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    store = ("--data-dir", str(tmp_path))
    ids = []
    for payload in (2, 4, 6):
        _, out, _ = kdmr("run", "-", *store, "--json", stdin=f"duration_s: 1\narm: "
                         f"{{payload_kg: {payload}}}\n", monkeypatch=monkeypatch, capsys=capsys)
        ids.append(json.loads(out)["id"])
    kdmr("runs", "edit", ids[0], *store, "--name", "Light payload", "--tag", "lab",
         "--tag", "v2", capsys=capsys)
    kdmr("runs", "edit", ids[2], *store, "--notes", "the heavy one", "--tag", "lab",
         capsys=capsys)

    def listed(*filters: str) -> list[str]:
        code, out, _ = kdmr("runs", "ls", *store, "--json", *filters, capsys=capsys)
        assert code == OK
        return [i["id"] for i in json.loads(out)["items"]]

    assert listed() == ids[::-1]  # newest first
    assert listed("--tag", "lab") == [ids[2], ids[0]]
    assert listed("--tag", "lab", "--tag", "v2") == [ids[0]]
    assert listed("-q", "HEAVY") == [ids[2]] and listed("-q", "light") == [ids[0]]
    peaks = {}
    for rid in ids:
        _, out, _ = kdmr("runs", "show", rid, *store, "--json", capsys=capsys)
        peaks[rid] = json.loads(out)["metrics"]["arm"]["voltage_peak_v"]
    assert listed("--sort=-arm.voltage_peak_v") == sorted(ids, key=lambda r: -peaks[r])
    code, out, _ = kdmr("runs", "show", ids[0], *store, capsys=capsys)
    assert "name:  Light payload" in out and "tags:  lab, v2" in out
    code, _, err = kdmr("runs", "ls", *store, "--sort", "pitch.bogus", capsys=capsys)
    assert code == BAD_INPUT and "sort" in err
    assert kdmr("runs", "rm", ids[1], *store, capsys=capsys)[0] == OK
    assert listed() == [ids[2], ids[0]]
    code, _, err = kdmr("runs", "show", ids[1], *store, capsys=capsys)
    assert code == UNAVAILABLE and "deleted" in err
