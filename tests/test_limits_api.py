"""The real machine's limits over REST and the service: fields, series, metrics, ids, schema."""

from __future__ import annotations

from pathlib import Path

import httpx
import numpy as np
import pytest

from kdmr_core import limits
from kdmr_core.metric_catalog import METRIC_GROUPS
from kdmr_core.plant import Plant, linear_model
from kdmr_core.run import result_metrics, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.study.members import evaluate_member
from kdmr_core.study.paths import field_path
from server.metric_schemas import ADDED_IN_MODEL_3
from server.service import TunerService
from server.store import RunStore

RUNS = "/api/v1/runs"
LIMITED = {"preset": "paper-fig5-left", "duration_s": 3.0,
           "plant": {"pivot_height_m": 0.3, "wheel_friction": 0.9},
           "pitch": {"f_max_n": 500.0, "tau_max_nm": 50.0, "nonlinear": True},
           "roll": {"nonlinear": True}}


@pytest.mark.server
def test_a_limited_nonlinear_run_carries_its_series_and_metrics(api: httpx.Client) -> None:
    body = api.post(RUNS, json=LIMITED).json()
    series, n = body["series"], len(body["series"]["t_s"])
    for axis in ("pitch", "roll"):
        for name in ("zmp_floor_norm", "traction_ratio", "nonlinear.v_mps",
                     "nonlinear.phi_rad", "nonlinear.zmp_norm", "nonlinear.zmp_floor_norm"):
            assert len(series[f"{axis}.{name}"]) == n, (axis, name)
    assert len(series["zmp.x_floor_norm"]) == len(series["zmp.y_floor_norm"]) == n
    assert max(abs(f) for f in series["pitch.f_n"]) == 500.0  # clipped at the limit
    m = body["metrics"]["pitch"]
    assert m["saturated_time_s"] > 0 and m["saturated_time_f_s"] > 0
    assert m["status"] == "ok" and m["nonlinear_status"] == "ok"
    assert 0 < m["nonlinear_zmp_deviation"] < 0.1
    assert m["slip"] is True and m["traction_ratio_peak"] > 1
    assert m["zmp_floor_peak_norm"] > 10 * m["zmp_peak_norm"]
    assert body["metrics"]["arm"]["zmp_floor_peak_x_norm"] > body["metrics"]["arm"][
        "zmp_peak_x_norm"]
    sc = body["scenario"]
    assert sc["pitch"]["f_max_n"] == 500.0 and sc["roll"]["f_max_n"] is None
    assert sc["plant"]["cart_com_height_m"] is None  # derived: min(0.13 m, pivot height)
    assert api.get(f"{RUNS}/{body['id']}").json()["metrics"] == body["metrics"]


@pytest.mark.server
def test_defaults_spelled_out_give_the_same_run(api: httpx.Client) -> None:
    """The id hashes the complete scenario: the new fields' defaults, given or not, are the
    same run; a field that changes the physics is another run."""
    plain = api.post(RUNS, json={"duration_s": 1.0}).json()["id"]
    spelled = {"duration_s": 1.0,
               "plant": {"pivot_height_m": 0.28, "cart_com_height_m": None,
                         "wheel_friction": 0.8, "pendulum": "point_mass"},
               "pitch": {"f_max_n": None, "tau_max_nm": None, "nonlinear": False},
               "roll": {"nonlinear": False}}
    assert api.post(RUNS, json=spelled).json()["id"] == plain
    other = api.post(RUNS, json={"duration_s": 1.0, "plant": {"pivot_height_m": 0.0}})
    assert other.json()["id"] != plain


@pytest.mark.server
def test_the_new_limits_are_written_in_the_schema(api: httpx.Client) -> None:
    schemas = api.get("/openapi.json").json()["components"]["schemas"]

    def bounds(model: str, field: str) -> dict:
        prop = schemas[model]["properties"][field]
        return next(s for s in prop.get("anyOf", [prop]) if s.get("type") != "null")

    assert bounds("PlantIn", "pivot_height_m")["minimum"] == 0.0
    assert bounds("PlantIn", "pivot_height_m")["maximum"] == limits.HEIGHT_MAX_M
    assert bounds("PlantIn", "cart_com_height_m")["maximum"] == limits.HEIGHT_MAX_M
    assert bounds("PlantIn", "wheel_friction")["minimum"] == limits.FRICTION_MIN
    assert bounds("PlantIn", "wheel_friction")["maximum"] == limits.FRICTION_MAX
    assert set(bounds("PlantIn", "pendulum")["enum"]) == {"point_mass", "inertia_equivalent"}
    assert bounds("AxisIn", "f_max_n")["maximum"] == limits.FORCE_LIMIT_MAX_N
    assert bounds("AxisIn", "tau_max_nm")["maximum"] == limits.TORQUE_LIMIT_MAX_NM
    assert bounds("AxisIn", "tau_max_nm")["minimum"] == 0.0
    assert bounds("AxisIn", "nonlinear")["type"] == "boolean"
    axis_metrics = schemas["AxisMetricsOut"]["properties"]
    assert {"traction_ratio_peak", "slip", "saturated_time_s",
            "nonlinear_zmp_deviation"} <= set(axis_metrics)


@pytest.mark.server
def test_lqr_of_the_inertia_equivalent_pendulum(api: httpx.Client) -> None:
    """POST /lqr designs on the axis model's plant, and says which: A is the equivalent's."""
    body = api.post("/api/v1/lqr", json={"axis": "roll", "preset": "relaxed-zmp",
                                         "plant": {"pendulum": "inertia_equivalent"}}).json()
    point = api.post("/api/v1/lqr", json={"axis": "roll", "preset": "relaxed-zmp"}).json()
    p = body["plant"]
    assert p["l_m"] > point["plant"]["l_m"] and p["m_p_kg"] < point["plant"]["m_p_kg"]
    assert p["m_c_kg"] + p["m_p_kg"] == pytest.approx(point["plant"]["m_c_kg"]
                                                      + point["plant"]["m_p_kg"], rel=1e-12)
    A, _ = linear_model(Plant.model_validate(p), "roll")
    np.testing.assert_allclose(body["A"], A, rtol=1e-12)


def test_a_run_stored_by_model_version_2_still_reads(tmp_path: Path) -> None:
    """Runs stored before these metrics existed lack them; their body still validates, with
    the new metrics null (ADDED_IN_MODEL_3)."""
    store = RunStore(tmp_path / "runs.sqlite3")
    try:
        service = TunerService(store, "http://example.org")
        fresh = service.create_run(ScenarioIn(duration_s=0.5))
        old = {group: {k: v for k, v in values.items()
                       if k not in ADDED_IN_MODEL_3["arm" if group == "arm" else "axis"]}
               for group, values in fresh.metrics.items()}
        rid = "aaaaaaaaaaaaaaab"
        store.save(rid, "2", fresh.scenario, fresh.designs, old,
                   {k: v for k, v in fresh.series.items() if "floor" not in k
                    and "traction" not in k})
        body = service.get_body(rid).model_dump(mode="json")
        assert body["model_version"] == "2"
        assert body["metrics"]["pitch"]["traction_ratio_peak"] is None
        assert body["metrics"]["arm"]["zmp_floor_peak_x_norm"] is None
        assert body["metrics"]["pitch"]["zmp_peak_norm"] == fresh.metrics["pitch"][
            "zmp_peak_norm"]
    finally:
        store.close()


def test_every_model_3_metric_is_declared() -> None:
    """The list of metrics old runs may lack names only metrics that exist."""
    keys = {g.name: {m.key for m in g.metrics()} for g in METRIC_GROUPS}
    for group, added in ADDED_IN_MODEL_3.items():
        assert added <= keys[group], added - keys[group]


def test_a_study_member_varies_the_new_fields() -> None:
    """Studies vary fields by path with the schema's limits: the nullable force limit varies
    as its number; a member's metrics are the run of the same request's."""
    paths = ("pitch.f_max_n", "plant.pivot_height_m", "plant.wheel_friction")
    assert [field_path(p).maximum for p in paths] == [limits.FORCE_LIMIT_MAX_N,
                                                      limits.HEIGHT_MAX_M, limits.FRICTION_MAX]
    base_request = {"preset": "paper-fig5-left", "duration_s": 2.0}
    base = resolve(ScenarioIn.model_validate(base_request)).model_dump(mode="json")
    row = evaluate_member(base_request, base, paths, (0, None, (500.0, 0.2, 1.2)))
    assert row["status"] == "ok"
    direct = run_scenario(resolve(ScenarioIn.model_validate(
        {**base_request, "pitch": {"f_max_n": 500.0},
         "plant": {"pivot_height_m": 0.2, "wheel_friction": 1.2}})))
    flat = {f"{g}.{k}": v for g, values in result_metrics(direct).items()
            for k, v in values.items()}
    for name in ("pitch.saturated_time_s", "pitch.traction_ratio_peak",
                 "pitch.zmp_floor_peak_norm", "arm.zmp_floor_peak_x_norm"):
        assert row["metrics"][name] == flat[name], name
    assert row["metrics"]["pitch.saturated_time_s"] > 0
