"""The REST contract, over a real ``kdmr serve`` process."""

from __future__ import annotations

import math

import httpx
import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from kdmr_core.plant import Plant, linear_model

pytestmark = pytest.mark.server


def test_healthz(api: httpx.Client) -> None:
    r = api.get("/healthz")
    assert r.status_code == 200
    assert r.json()["status"] == "ok"


def test_presets_and_defaults(api: httpx.Client) -> None:
    names = {p["name"] for p in api.get("/api/v1/presets").json()}
    assert {"fixed-zmp", "relaxed-zmp", "paper-fig5-left", "paper-fig5-right",
            "paper-fig6"} <= names
    d = api.get("/api/v1/defaults").json()
    assert set(d["plant"]) >= {"m_c_kg", "m_p_kg", "l_m", "g_mps2"}
    assert d["pitch"]["R"] == [[3e-5, 0.0], [0.0, 100.0]]
    assert d["duration_s"] > 0 and d["dt_s"] > 0


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_lqr_matches_scipy_for_model1(api: httpx.Client, axis: str) -> None:
    Q = [[1, 0, 0], [0, 0, 0], [0, 0, 0]]
    R = [[3e-5, 0], [0, 1e2]]
    body = api.post("/api/v1/lqr", json={"axis": axis, "Q": Q, "R": R}).json()
    assert set(body) >= {"K", "S", "closed_loop_poles", "zeros", "plant"}
    plant = Plant(**body["plant"])
    A, B = linear_model(plant, axis)
    S = solve_continuous_are(A, B, np.array(Q, float), np.array(R, float))
    K = np.linalg.solve(np.array(R, float), B.T @ S)
    np.testing.assert_allclose(body["K"], K, rtol=1e-6)
    assert np.array(body["K"]).shape == (2, 3)
    assert all(re < 0 for re, _ in body["closed_loop_poles"])
    zeros = sorted(re for re, _ in body["zeros"])
    root = math.sqrt(plant.g_mps2 / plant.l_m)
    assert zeros == pytest.approx([-root, root], rel=1e-9)


def test_lqr_with_custom_plant(api: httpx.Client) -> None:
    body = api.post("/api/v1/lqr", json={"axis": "roll", "preset": "relaxed-zmp",
                                         "plant": {"l_m": 0.8}}).json()
    assert body["plant"]["l_m"] == 0.8
    assert body["R"] == [[1e-5, 0.0], [0.0, 1e-5]]
    zeros = sorted(re for re, _ in body["zeros"])
    assert zeros[1] == pytest.approx(math.sqrt(body["plant"]["g_mps2"] / 0.8))


SERIES = ["v_mps", "v_des_mps", "accel_mps2", "phi_rad", "f_n", "tau_nm", "zmp_norm"]


def test_default_run_has_the_contract_fields(api: httpx.Client) -> None:
    r = api.post("/api/v1/runs", json={})
    assert r.status_code in (200, 201)  # new, or posted by an earlier test of this session
    body = r.json()
    assert body["id"] and body["scenario"]["plant"]["m_c_kg"] > 0
    for axis in ("pitch", "roll"):
        m = body["metrics"][axis]
        assert set(m) >= {"peak_accel_g", "undershoot_mps", "zmp_peak_norm", "settling_time_s"}
        for name in SERIES:
            assert len(body["series"][f"{axis}.{name}"]) == len(body["series"]["t_s"])
    assert body["metrics"]["pitch"]["peak_accel_g"] == pytest.approx(0.7, rel=0.05)
    assert body["metrics"]["pitch"]["undershoot_mps"] > 0.1
    assert body["metrics"]["roll"]["undershoot_mps"] == pytest.approx(0.0, abs=1e-9)


def test_same_scenario_same_id_and_overrides_change_it(api: httpx.Client) -> None:
    a = api.post("/api/v1/runs", json={"duration_s": 2.0}).json()
    b = api.post("/api/v1/runs", json={"duration_s": 2.0, "dt_s": 0.001}).json()
    c = api.post("/api/v1/runs", json={"duration_s": 2.0, "pitch": {"v_des": [[0.5, 1]]}}).json()
    assert a["id"] == b["id"] != c["id"]
    assert a["series"] == b["series"]


def test_preset_then_override(api: httpx.Client) -> None:
    body = api.post("/api/v1/runs", json={"preset": "paper-fig6",
                                          "roll": {"v_des": [[1.0, 0.5]]}}).json()
    assert body["scenario"]["duration_s"] == 8.0
    assert body["scenario"]["pitch"]["v_des"] == [[1.0, 3.6], [4.0, 0.0]]
    assert body["scenario"]["roll"]["v_des"] == [[1.0, 0.5]]
    assert max(body["series"]["roll.v_mps"]) == pytest.approx(0.5, rel=0.01)


BAD = [
    ("/api/v1/lqr", {"axis": "yaw"}, "axis"),
    ("/api/v1/lqr", {"axis": "pitch", "Q": [[1, 0, 0], [1, 0, 0], [0, 0, 0]]}, "Q"),
    ("/api/v1/lqr", {"axis": "pitch", "R": [[1, 0], [0, -1]]}, "R"),
    ("/api/v1/lqr", {"axis": "pitch", "R": [[1, 0], [0, 1], [0, 0]]}, "R"),
    ("/api/v1/lqr", {"axis": "pitch", "plant": {"m_p_kg": 0}}, "plant.m_p_kg"),
    ("/api/v1/runs", {"pitch": {"Q": [[-1, 0, 0], [0, 0, 0], [0, 0, 0]]}}, "pitch.Q"),
    ("/api/v1/runs", {"roll": {"v_des": [[2, 1], [1, 0]]}}, "roll.v_des[1]"),
    ("/api/v1/runs", {"roll": {"v_des": [[1, 1, 1]]}}, "roll.v_des[0]"),
    ("/api/v1/runs", {"duration_s": -1}, "duration_s"),
    ("/api/v1/runs", {"duration_s": 1e6}, "duration_s"),
    ("/api/v1/runs", {"dt_s": 0}, "dt_s"),
    ("/api/v1/runs", {"preset": "nope"}, "preset"),
    ("/api/v1/runs", {"plant": {"l_m": "long"}}, "plant.l_m"),
    ("/api/v1/runs", {"bogus": 1}, "bogus"),
    ("/api/v1/runs", {"plant": {"m_c": 1}}, "plant.m_c"),
    ("/api/v1/runs", {"arm": {"kp_x": 0}}, "arm.kp_x"),
    ("/api/v1/runs", {"arm": {"kv_y": -1}}, "arm.kv_y"),
    ("/api/v1/runs", {"arm": {"mismatch_m": 11}}, "arm.mismatch_m"),
    ("/api/v1/runs", {"arm": {"supply_v": 0}}, "arm.supply_v"),
    ("/api/v1/runs", {"arm": {"control_rate_hz": 1500}}, "arm.control_rate_hz"),
    ("/api/v1/runs", {"arm": {"control_rate_hz": 50}}, "arm.control_rate_hz"),
    ("/api/v1/runs", {"arm": {"gain": 1}}, "arm.gain"),
]


@pytest.mark.parametrize("path,body,field", BAD)
def test_bad_input_is_422_naming_the_field(api: httpx.Client, path: str, body: dict,
                                           field: str) -> None:
    r = api.post(path, json=body)
    assert r.status_code == 422, r.text
    answer = r.json()
    assert field in [e["field"] for e in answer["errors"]]
    assert field in answer["message"]


def test_nan_and_infinity_literals_are_422(api: httpx.Client) -> None:
    for text in ('{"duration_s": NaN}', '{"plant": {"m_c_kg": Infinity}}',
                 '{"pitch": {"R": [[NaN, 0], [0, 1]]}}'):
        r = api.post("/api/v1/runs", content=text, headers={"content-type": "application/json"})
        assert r.status_code == 422, text


def test_malformed_json_is_422(api: httpx.Client) -> None:
    r = api.post("/api/v1/runs", content="{", headers={"content-type": "application/json"})
    assert r.status_code == 422


ARM_SERIES = (["ee.x_m", "ee.y_m", "ee.z_m", "ee.x_des_m", "ee.y_des_m", "ee.z_des_m",
               "zmp.x_norm", "zmp.y_norm"] + [f"q.{i}_rad" for i in range(1, 6)]
              + [f"tau.{i}_nm" for i in range(1, 6)] + [f"motor.{i}_v" for i in range(1, 6)])


def test_run_carries_the_arm_in_the_loop(api: httpx.Client) -> None:
    body = api.post("/api/v1/runs", json={"arm": {"kp_x": 200, "kv_x": 20}}).json()
    n = len(body["series"]["t_s"])
    for name in ARM_SERIES:
        assert len(body["series"][name]) == n, name
    arm = body["metrics"]["arm"]
    assert arm["status"] == "ok"
    assert arm["ee_error_peak_x_m"] < 2e-3
    assert set(arm) >= {"ee_error_peak_y_m", "ee_error_peak_z_m", "zmp_peak_x_norm",
                        "zmp_margin_min_norm", "voltage_peak_v", "voltage_limit_exceeded"}
    assert body["scenario"]["arm"]["kp_y"] == 30.0 and body["model_version"] == "3"


def test_mismatch_shows_up_in_the_tracking_error(api: httpx.Client) -> None:
    good = api.post("/api/v1/runs", json={"duration_s": 3.0}).json()["metrics"]["arm"]
    bad = api.post("/api/v1/runs", json={"duration_s": 3.0,
                                         "arm": {"mismatch_g": 0.5}}).json()["metrics"]["arm"]
    assert bad["ee_error_peak_z_m"] > 10 * good["ee_error_peak_z_m"]


def test_robot_urdf_is_served_and_loads(api: httpx.Client) -> None:
    import io

    import yourdfpy

    r = api.get("/api/v1/robot.urdf")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("application/xml")
    robot = yourdfpy.URDF.load(io.StringIO(r.text))
    assert len(robot.actuated_joint_names) == 5
