"""The design insight over REST: fields, margins against python-control, Bryson's rule, exports.

The gains export: a C header compiled by gcc computes the simulation's control; runs stored
before the insight fields existed are still served.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import control as ct
import httpx
import numpy as np
import pytest
import yaml

from server.store import RunStore

POLE_KEYS = {"re", "im", "damping", "natural_frequency_radps"}
MARGIN_KEYS = {"input", "gain_margin", "phase_margin_deg", "gain_crossover_radps",
               "phase_crossover_radps", "disk_margin"}
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2"]


def _loop(body: dict[str, Any], i: int) -> ct.TransferFunction:
    """L_i = K_i (sI - A + b_j K_j)^-1 b_i from the body's own A, B, K, by python-control."""
    A, B, K = (np.array(body[k]) for k in ("A", "B", "K"))
    j = 1 - i
    return ct.ss2tf(ct.ss(A - np.outer(B[:, j], K[j]), B[:, [i]], K[[i]], 0))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("preset", ["fixed-zmp", "relaxed-zmp"])
def test_lqr_body_reports_poles_zeros_and_margins(api: httpx.Client, axis: str,
                                                  preset: str) -> None:
    """The field names scripts rely on; every pole is an eigenvalue of the body's A - B K with
    zeta = -re/|p|; the margins are python-control's stability_margins of the loop rebuilt
    from A, B, K (an infinite one null); v/f has its RHP zero at +sqrt(g/l)."""
    body = api.post("/api/v1/lqr", json={"axis": axis, "preset": preset}).json()
    A, B, K = (np.array(body[k]) for k in ("A", "B", "K"))
    eig = np.linalg.eigvals(A - B @ K)
    assert all(set(p) == POLE_KEYS for p in body["poles"])
    for p in body["poles"]:
        lam = complex(p["re"], p["im"])
        assert np.min(np.abs(eig - lam)) < 1e-9 * abs(lam)
        assert p["damping"] == pytest.approx(-p["re"] / abs(lam), rel=1e-12)
        assert p["natural_frequency_radps"] == pytest.approx(abs(lam), rel=1e-12)
    plant = body["plant"]
    rhp = np.sqrt(plant["g_mps2"] / plant["l_m"])
    v_f = body["channel_zeros"][0]
    assert (v_f["output"], v_f["input"]) == ("v_mps", "f_n")
    assert v_f["rhp_zeros"] == [pytest.approx([rhp, 0.0], rel=1e-12)]
    assert [m["input"] for m in body["margins"]] == ["f", "tau"]
    for i, m in enumerate(body["margins"]):
        assert set(m) >= MARGIN_KEYS
        gms, pms, _, wpcs, wgcs, _ = ct.stability_margins(_loop(body, i), returnall=True)
        # every crossing python-control finds, but those at the cart's pole at the origin
        # (|L| infinite there: gain 0, not a margin; unsnapped coefficients put one at ~1e-16)
        real = [(g, w) for g, w in zip(gms, wpcs, strict=True) if np.isfinite(g) and g > 1e-9]
        if pms.size:
            k = int(np.argmin(np.abs(pms)))
            assert m["phase_margin_deg"] == pytest.approx(pms[k], rel=1e-8)
            assert m["gain_crossover_radps"] == pytest.approx(wgcs[k], rel=1e-8)
        else:
            assert m["phase_margin_deg"] is None
        if real:
            gm, wpc = min(real, key=lambda gw: abs(np.log(gw[0])))  # nearest 1 in ratio
            assert m["gain_margin"] == pytest.approx(gm, rel=1e-8)
            assert m["phase_crossover_radps"] == pytest.approx(wpc, rel=1e-8, abs=1e-12)
        else:
            assert m["gain_margin"] is None
        assert m["disk_margin"] >= 2.0 / 3.0  # the LQR's guarantee per channel
        # the LQR guarantees: PM >= 60 deg, gain reduction to 1/2, no upper end
        assert m["phase_margin_deg"] is None or m["phase_margin_deg"] >= 60.0
        assert m["gain_margin_upper"] is None
    assert len(body["loop_response"]) == 2 and body["loop_response"][0]["input"] == "f"


def test_discrete_gain_is_dlqr_of_the_sampled_cost_and_its_poles_are_the_c2d_loops(
        api: httpx.Client) -> None:
    """K_discrete at 100 Hz: python-control's dlqr on the ZOH model and the Van Loan weights
    (quadrature of e^{F't} diag(Q, R) e^{Ft} by scipy), and discrete_poles = eig(Ad - Bd K_d)."""
    from scipy.integrate import quad_vec
    from scipy.linalg import expm

    body = api.post("/api/v1/lqr", json={"axis": "roll", "preset": "relaxed-zmp",
                                         "control_rate_hz": 100.0}).json()
    dt = body["dt_s"]
    assert dt == 0.01
    A, B, Q, R = (np.array(body[k]) for k in ("A", "B", "Q", "R"))
    F = np.block([[A, B], [np.zeros((2, 5))]])
    W = quad_vec(lambda t: expm(F.T * t) @ np.diag([*np.diag(Q), *np.diag(R)]) @ expm(F * t),
                 0.0, dt, epsabs=1e-14, epsrel=1e-12)[0]
    d = ct.c2d(ct.ss(A, B, np.eye(3), 0), dt, method="zoh")
    K, _, _ = ct.dlqr(d.A, d.B, W[:3, :3], W[3:, 3:], W[:3, 3:])
    np.testing.assert_allclose(body["K_discrete"], K, rtol=1e-8)
    z = np.linalg.eigvals(d.A - d.B @ np.array(body["K_discrete"]))
    for p in body["discrete_poles"]:
        assert np.min(np.abs(z - complex(p["re"], p["im"]))) < 1e-10
        assert p["magnitude"] < 1.0


def test_bryson_endpoint_on_a_hand_computed_case(api: httpx.Client) -> None:
    """|v err| 0.5 m/s, |phi| 0.1 rad, |f| 200 N, |tau| 50 N m: Q = diag(4, 100, 0),
    R = diag(1/40000, 1/2500); K is python-control's lqr of those weights."""
    body = api.post("/api/v1/lqr/bryson", json={
        "axis": "pitch", "v_error_max_mps": 0.5, "phi_max_rad": 0.1, "f_max_n": 200.0,
        "tau_max_nm": 50.0}).json()
    np.testing.assert_allclose(body["Q"], np.diag([4.0, 100.0, 0.0]), rtol=1e-15)
    np.testing.assert_allclose(body["R"], np.diag([1 / 40000, 1 / 2500]), rtol=1e-15)
    K, _, _ = ct.lqr(np.array(body["A"]), np.array(body["B"]), body["Q"], body["R"])
    np.testing.assert_allclose(body["K"], K, rtol=1e-8)
    assert body["margins"] and body["K_discrete"]
    bad = api.post("/api/v1/lqr/bryson", json={"axis": "pitch", "f_max_n": 200.0,
                                               "tau_max_nm": 50.0})
    assert bad.status_code == 422 and bad.json()["errors"][0]["field"] == "v_error_max_mps"
    zero = api.post("/api/v1/lqr/bryson", json={"axis": "pitch", "v_error_max_mps": 1.0,
                                                "f_max_n": 0.0, "tau_max_nm": 50.0})
    assert zero.status_code == 422 and zero.json()["errors"][0]["field"] == "f_max_n"
    huge = api.post("/api/v1/lqr/bryson", json={"axis": "pitch", "v_error_max_mps": 1e300,
                                                "f_max_n": 200.0, "tau_max_nm": 50.0})
    assert huge.status_code == 422  # its weight 1e-600 underflows: limits in [1e-6, 1e6]
    assert huge.json()["errors"][0]["field"] == "v_error_max_mps"


def test_bryson_limits_beyond_the_weights_range_are_named_by_the_core() -> None:
    """1 / x^2 must lie within the weights' +-1e12: x in [1e-6, 1e6] (a 1e300 limit would
    overflow x^2 before any check)."""
    from kdmr_core.bryson import BrysonLimits
    from kdmr_core.errors import ParameterError

    for field, value in (("f_max_n", 1e300), ("tau_max_nm", 1e-7), ("phi_max_rad", 2e6)):
        kwargs = {"v_error_max_mps": 1.0, "phi_max_rad": None, "phi_dot_max_radps": None,
                  "f_max_n": 100.0, "tau_max_nm": 10.0, field: value}
        with pytest.raises(ParameterError) as err:
            BrysonLimits(**kwargs)  # type: ignore[arg-type]
        assert err.value.field == field and "1e-06, 1e+06" in str(err.value)


def test_a_runs_lqr_block_is_the_lqr_endpoints_design(api: httpx.Client) -> None:
    run = api.post("/api/v1/runs", json={"duration_s": 1.0, "roll": {
        "control_rate_hz": 250.0, "settling_band": 0.05}}, params={"output_hz": 10}).json()
    spec = run["scenario"]["roll"]
    design = api.post("/api/v1/lqr", json={"axis": "roll", "Q": spec["Q"], "R": spec["R"],
                                           "control_rate_hz": 250.0,
                                           "settling_band": 0.05}).json()
    assert run["lqr"]["roll"] == design
    assert run["lqr"]["roll"]["dt_s"] == 0.004 and design["step"]["settling_band"] == 0.05
    assert run["metrics"]["roll"]["settling_band"] == 0.05


def test_runs_stored_before_the_insight_fields_are_still_served(api: httpx.Client,
                                                                app_client: Any) -> None:
    """A run stored by the previous code (its lqr block and metrics without the new fields,
    its scenario without the axis controller fields) is served with those fields null, and
    its gains export works (the scenario's defaults fill the missing fields)."""
    new = api.post("/api/v1/runs", json={"duration_s": 0.5}).json()
    old_lqr = {a: {k: v for k, v in new["lqr"][a].items() if k in (
        "axis", "K", "S", "Q", "R", "closed_loop_poles", "zeros", "A", "B", "plant")}
        for a in ("pitch", "roll")}
    scenario = json.loads(json.dumps(new["scenario"]))
    for a in ("pitch", "roll"):
        for key in ("controller", "control_rate_hz", "settling_band"):
            del scenario[a][key]
    metrics = {g: {k: v for k, v in new["metrics"][g].items() if k != "settling_band"}
               for g in new["metrics"]}
    store: RunStore = app_client.app.state.service.runs
    series = {k: np.asarray(v, dtype=float) for k, v in new["series"].items()}
    store.save("oldoldoldoldold2", "2", scenario, {"lqr": old_lqr}, metrics, series)
    body = api.get("/api/v1/runs/oldoldoldoldold2").json()
    assert body["lqr"]["pitch"]["K"] == new["lqr"]["pitch"]["K"]
    assert body["lqr"]["pitch"]["margins"] is None and body["lqr"]["roll"]["K_discrete"] is None
    assert body["metrics"]["pitch"]["settling_band"] is None
    header = api.get("/api/v1/runs/oldoldoldoldold2/gains.h")
    assert header.status_code == 200 and "KDMR_PITCH_K_DISCRETE" in header.text


@pytest.mark.parametrize(("suffix", "media"), [
    (".yaml", "application/yaml"), (".json", "application/json"), (".h", "text/x-c"),
    (".m", "text/x-matlab"), (".ros2.yaml", "application/yaml")])
def test_gains_routes_name_their_files_and_types(api: httpx.Client, suffix: str,
                                                 media: str) -> None:
    rid = api.post("/api/v1/runs", json={"duration_s": 0.5}).json()["id"]
    r = api.get(f"/api/v1/runs/{rid}/gains{suffix}")
    assert r.status_code == 200 and r.headers["content-type"].split(";")[0] == media
    assert r.headers["content-disposition"] == (
        f'attachment; filename="kdmr-gains-{rid}{suffix}"')
    assert api.get(f"/api/v1/runs/aaaaaaaaaaaaaaaa/gains{suffix}").status_code == 404


def test_yaml_and_json_exports_hold_both_gains_and_the_scenario(api: httpx.Client) -> None:
    run = api.post("/api/v1/runs", json={"duration_s": 0.5, "pitch": {
        "controller": "discrete", "control_rate_hz": 500.0}}).json()
    doc = yaml.safe_load(api.get(f"/api/v1/runs/{run['id']}/gains.yaml").text)
    assert doc == api.get(f"/api/v1/runs/{run['id']}/gains.json").json()
    assert doc["scenario"] == run["scenario"]
    assert doc["control_period_s"] is None  # pitch 500 Hz, roll 1 kHz
    for axis, dt in (("pitch", 0.002), ("roll", 0.001)):
        g = doc["axes"][axis]
        assert g["control_period_s"] == dt and g["K_continuous"] == run["lqr"][axis]["K"]
        assert g["K_discrete"] == run["lqr"][axis]["K_discrete"]
    assert doc["axes"]["pitch"]["controller"] == "discrete"
    assert doc["sign_convention"] == "u = K (x_d - x), x_d = [v_des, 0, 0]"
    assert doc["arm"]["kp_x"] == 200.0
    plant = run["scenario"]["plant"]  # the document keeps the numbers the designs depend on
    assert set(doc["plant"]) == {"m_c_kg", "m_p_kg", "l_m", "g_mps2", "half_span_pitch_m",
                                 "half_span_roll_m"}
    assert doc["plant"] == {k: plant[k] for k in doc["plant"]}


_MAIN_C = r"""
#include <stdio.h>
#include "kdmr_gains.h"

int main(void)
{
    double x[3], v_des, u[2];
    while (scanf("%lf %lf %lf %lf", &x[0], &x[1], &x[2], &v_des) == 4) {
        kdmr_pitch_control(x, v_des, u);
        printf("%.17g %.17g ", u[0], u[1]);
        kdmr_roll_control(x, v_des, u);
        printf("%.17g %.17g\n", u[0], u[1]);
    }
    return 0;
}
"""


def test_downloaded_c_header_computes_the_simulations_control(api: httpx.Client,
                                                              tmp_path: Path) -> None:
    """Both axes under the discrete controller at 200 Hz: the REST header, compiled by gcc
    (-Wall -Wextra -pedantic -Werror), fed the simulated state and command at every control
    instant, returns the f and tau the simulation held from that instant, within 1e-12 of
    the terms' size |K_d| |x_d - x|."""
    gcc = shutil.which("gcc")
    assert gcc, "Debian's gcc is part of the machine (notes/tools.md)"
    axis = {"controller": "discrete", "control_rate_hz": 200.0}
    run = api.post("/api/v1/runs", json={"duration_s": 2.0, "pitch": axis,
                                         "roll": axis}).json()
    (tmp_path / "kdmr_gains.h").write_text(api.get(f"/api/v1/runs/{run['id']}/gains.h").text)
    (tmp_path / "main.c").write_text(_MAIN_C)
    build = subprocess.run([gcc, *CFLAGS, "-o", "prog", "main.c"], cwd=tmp_path,
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    s = {k: np.array(v) for k, v in run["series"].items()}
    every = 5  # 200 Hz control, 1 kHz samples: the instants are every 5th sample
    got = {}
    for axis_name in ("pitch", "roll"):
        x = np.column_stack([s[f"{axis_name}.{n}"] for n in ("v_mps", "phi_rad",
                                                             "phi_dot_radps")])[::every]
        v_des = s[f"{axis_name}.v_des_mps"][::every]
        stdin = "".join(" ".join(repr(float(v)) for v in (*row, d)) + "\n"
                        for row, d in zip(x, v_des, strict=True))
        out = subprocess.run([str(tmp_path / "prog")], input=stdin, capture_output=True,
                             text=True, timeout=60, check=True).stdout
        u = np.array([[float(v) for v in line.split()] for line in out.splitlines()])
        col = 0 if axis_name == "pitch" else 2
        got[axis_name] = u[:, col:col + 2]
        K = np.array(run["lqr"][axis_name]["K_discrete"])
        e = np.column_stack([v_des - x[:, 0], -x[:, 1], -x[:, 2]])
        size = np.abs(e) @ np.abs(K).T
        held = np.column_stack([s[f"{axis_name}.f_n"], s[f"{axis_name}.tau_nm"]])[::every]
        assert np.all(np.abs(got[axis_name] - held) <= 1e-12 * size + 1e-300), axis_name
        assert np.abs(held).max() > 1.0  # the control did something
