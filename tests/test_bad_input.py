"""A corpus of bad input over a real ``kdmr serve``: each is refused with the right status, in
the one error shape, naming the field that was wrong; none is a 500.

To add a field to the schema, add its bad values to the table: (name, method, path, body,
status, field). ``body`` is JSON-encoded unless it is ``Raw`` text.
"""

from __future__ import annotations

from dataclasses import dataclass

import httpx
import pytest

from kdmr_core import limits
from server.schemas import ErrorOut

pytestmark = pytest.mark.server


@dataclass(frozen=True)
class Raw:
    """A body sent as it is (not valid JSON, or JSON the encoder would not write)."""

    text: str | bytes


def _diag(*values: float) -> list[list[float]]:
    return [[v if i == j else 0.0 for j in range(len(values))] for i, v in enumerate(values)]


RUNS, LQR = "/api/v1/runs", "/api/v1/lqr"
MANY = [[0.001 * i, 1.0] for i in range(limits.BREAKPOINTS_MAX + 1)]

#: (name, method, path, body, status, field named in errors[*].field)
CORPUS: list[tuple[str, str, str, object, int, str]] = [
    # NaN and infinities (JSON has none; Python's parser takes the literals)
    ("nan duration", "POST", RUNS, Raw('{"duration_s": NaN}'), 422, "duration_s"),
    ("inf mass", "POST", RUNS, Raw('{"plant": {"m_c_kg": Infinity}}'), 422, "plant.m_c_kg"),
    ("-inf in Q", "POST", RUNS, Raw('{"pitch": {"Q": [[-Infinity,0,0],[0,0,0],[0,0,0]]}}'),
     422, "pitch.Q[0][0]"),
    ("nan in R", "POST", RUNS, Raw('{"roll": {"R": [[1,0],[0,NaN]]}}'), 422, "roll.R[1][1]"),
    ("nan breakpoint time", "POST", RUNS, Raw('{"pitch": {"v_des": [[NaN, 1]]}}'), 422,
     "pitch.v_des[0][0]"),
    ("inf dt", "POST", RUNS, Raw('{"dt_s": Infinity}'), 422, "dt_s"),
    # masses, lengths, gravity, spans: positive, finite, physical
    ("zero cart mass", "POST", RUNS, {"plant": {"m_c_kg": 0}}, 422, "plant.m_c_kg"),
    ("negative pendulum mass", "POST", RUNS, {"plant": {"m_p_kg": -1}}, 422, "plant.m_p_kg"),
    ("subnormal pendulum mass", "POST", RUNS, {"plant": {"m_p_kg": 5e-324}}, 422,
     "plant.m_p_kg"),
    ("cart of a million tonnes", "POST", RUNS, {"plant": {"m_c_kg": 1e9}}, 422, "plant.m_c_kg"),
    ("zero length", "POST", RUNS, {"plant": {"l_m": 0}}, 422, "plant.l_m"),
    ("1e-300 m pendulum", "POST", RUNS, {"plant": {"l_m": 1e-300}}, 422, "plant.l_m"),
    ("100 m pendulum", "POST", RUNS, {"plant": {"l_m": 100}}, 422, "plant.l_m"),
    ("no gravity", "POST", RUNS, {"plant": {"g_mps2": 0}}, 422, "plant.g_mps2"),
    ("negative span", "POST", RUNS, {"plant": {"half_span_roll_m": -0.1}}, 422,
     "plant.half_span_roll_m"),
    ("LQR zero mass", "POST", LQR, {"axis": "pitch", "plant": {"m_p_kg": 0}}, 422,
     "plant.m_p_kg"),
    # the real machine's limits (docs/model.md 13-16): heights, friction, pendulum, inputs
    ("floor above the pivot", "POST", RUNS, {"plant": {"pivot_height_m": -0.1}}, 422,
     "plant.pivot_height_m"),
    ("pivot 11 m up", "POST", RUNS, {"plant": {"pivot_height_m": 11}}, 422,
     "plant.pivot_height_m"),
    ("cart under the floor", "POST", RUNS, {"plant": {"cart_com_height_m": -0.01}}, 422,
     "plant.cart_com_height_m"),
    ("pivot height a string", "POST", RUNS, {"plant": {"pivot_height_m": "0.3"}}, 422,
     "plant.pivot_height_m"),
    ("no friction", "POST", RUNS, {"plant": {"wheel_friction": 0}}, 422,
     "plant.wheel_friction"),
    ("friction of glue", "POST", RUNS, {"plant": {"wheel_friction": 50}}, 422,
     "plant.wheel_friction"),
    ("inf friction", "POST", RUNS, Raw('{"plant": {"wheel_friction": Infinity}}'), 422,
     "plant.wheel_friction"),
    ("unknown pendulum", "POST", RUNS, {"plant": {"pendulum": "rod"}}, 422, "plant.pendulum"),
    ("pendulum a number", "POST", LQR, {"axis": "roll", "plant": {"pendulum": 1}}, 422,
     "plant.pendulum"),
    ("negative force limit", "POST", RUNS, {"pitch": {"f_max_n": -1}}, 422, "pitch.f_max_n"),
    ("force limit of a rocket", "POST", RUNS, {"pitch": {"f_max_n": 1e7}}, 422,
     "pitch.f_max_n"),
    ("inf torque limit", "POST", RUNS, Raw('{"roll": {"tau_max_nm": Infinity}}'), 422,
     "roll.tau_max_nm"),
    ("nan torque limit", "POST", RUNS, Raw('{"pitch": {"tau_max_nm": NaN}}'), 422,
     "pitch.tau_max_nm"),
    ("torque limit a string", "POST", RUNS, {"roll": {"tau_max_nm": "none"}}, 422,
     "roll.tau_max_nm"),
    ("nonlinear a string", "POST", RUNS, {"pitch": {"nonlinear": "yes"}}, 422,
     "pitch.nonlinear"),
    ("nonlinear a number", "POST", RUNS, {"roll": {"nonlinear": 1}}, 422, "roll.nonlinear"),
    # Q symmetric PSD, R symmetric PD, the right shapes
    ("asymmetric Q", "POST", RUNS, {"pitch": {"Q": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}}, 422,
     "pitch.Q"),
    ("indefinite Q", "POST", RUNS, {"pitch": {"Q": _diag(1, -1, 0)}}, 422, "pitch.Q"),
    ("zero Q (undetectable)", "POST", RUNS, {"roll": {"Q": _diag(0, 0, 0)}}, 422, "roll.Q"),
    ("singular R", "POST", RUNS, {"roll": {"R": _diag(1, 0)}}, 422, "roll.R"),
    ("nearly singular R", "POST", RUNS, {"roll": {"R": _diag(1, 1e-13)}}, 422, "roll.R"),
    ("indefinite R", "POST", RUNS, {"pitch": {"R": [[1, 2], [2, 1]]}}, 422, "pitch.R"),
    ("asymmetric R", "POST", RUNS, {"pitch": {"R": [[1, 0.5], [0, 1]]}}, 422, "pitch.R"),
    ("Q 2x2", "POST", RUNS, {"pitch": {"Q": _diag(1, 1)}}, 422, "pitch.Q[0]"),
    ("Q 4x4", "POST", LQR, {"axis": "roll", "Q": _diag(1, 1, 1, 1)}, 422, "Q"),
    ("ragged Q", "POST", RUNS, {"pitch": {"Q": [[1, 0, 0], [0, 0], [0, 0, 0]]}}, 422,
     "pitch.Q[1]"),
    ("R 3x2", "POST", LQR, {"axis": "pitch", "R": [[1, 0], [0, 1], [0, 0]]}, 422, "R"),
    ("R a number", "POST", RUNS, {"roll": {"R": 1.0}}, 422, "roll.R"),
    ("huge weight", "POST", RUNS, {"pitch": {"Q": _diag(1e13, 0, 0)}}, 422, "pitch.Q[0][0]"),
    # valid weights the Riccati solver cannot handle: a reason, not a crash
    ("weights 24 decades apart", "POST", RUNS,
     {"pitch": {"Q": _diag(1e12, 1e12, 1e12), "R": _diag(1e-12, 1e-12)}}, 422, "pitch.R"),
    ("weights the other way", "POST", LQR,
     {"axis": "pitch", "Q": _diag(1e-12, 0, 0), "R": _diag(1e12, 1e12)}, 422, "R"),
    # types
    ("string number", "POST", RUNS, {"duration_s": "5"}, 422, "duration_s"),
    ("boolean number", "POST", RUNS, {"dt_s": True}, 422, "dt_s"),
    ("string in Q", "POST", RUNS, {"pitch": {"Q": [["1", 0, 0], [0, 0, 0], [0, 0, 0]]}}, 422,
     "pitch.Q[0][0]"),
    ("plant a list", "POST", RUNS, {"plant": [1, 2]}, 422, "plant"),
    ("body a list", "POST", RUNS, [1, 2, 3], 422, "body"),
    ("body a string", "POST", RUNS, "run it", 422, "body"),
    ("malformed JSON", "POST", RUNS, Raw("{"), 422, "body"),
    ("JSON nested 100k deep", "POST", RUNS, Raw("[" * 100_000 + "]" * 100_000), 422, "body"),
    ("not UTF-8", "POST", RUNS, Raw(b'{"preset": "\xff"}'), 422, "body"),
    ("LQR axis yaw", "POST", LQR, {"axis": "yaw"}, 422, "axis"),
    ("LQR no axis", "POST", LQR, {}, 422, "axis"),
    # durations and steps that bound a run's cost
    ("zero duration", "POST", RUNS, {"duration_s": 0}, 422, "duration_s"),
    ("a day", "POST", RUNS, {"duration_s": 86400}, 422, "duration_s"),
    ("nanosecond step", "POST", RUNS, {"dt_s": 1e-9}, 422, "dt_s"),
    ("one-second step", "POST", RUNS, {"dt_s": 1.0}, 422, "dt_s"),
    ("600k steps", "POST", RUNS, {"duration_s": 60, "dt_s": 1e-4}, 422, "duration_s"),
    ("not whole steps", "POST", RUNS, {"duration_s": 1.0, "dt_s": 0.03}, 422, "duration_s"),
    # velocity commands: ordered, bounded in number and magnitude
    ("unordered breakpoints", "POST", RUNS, {"pitch": {"v_des": [[2, 1], [1, 0]]}}, 422,
     "pitch.v_des[1]"),
    ("repeated time", "POST", RUNS, {"roll": {"v_des": [[1, 1], [1, 0]]}}, 422,
     "roll.v_des[1]"),
    ("negative time", "POST", RUNS, {"pitch": {"v_des": [[-1, 1]]}}, 422, "pitch.v_des[0][0]"),
    ("time after an hour", "POST", RUNS, {"pitch": {"v_des": [[1e5, 1]]}}, 422,
     "pitch.v_des[0][0]"),
    ("speed of sound", "POST", RUNS, {"pitch": {"v_des": [[1, 343]]}}, 422,
     "pitch.v_des[0][1]"),
    ("triple breakpoint", "POST", RUNS, {"roll": {"v_des": [[1, 1, 1]]}}, 422,
     "roll.v_des[0]"),
    ("breakpoint a number", "POST", RUNS, {"roll": {"v_des": [5]}}, 422, "roll.v_des[0]"),
    ("too many breakpoints", "POST", RUNS, {"pitch": {"v_des": MANY}}, 422, "pitch.v_des"),
    # unknown fields and names
    ("unknown field", "POST", RUNS, {"bogus": 1}, 422, "bogus"),
    ("unknown plant field", "POST", RUNS, {"plant": {"m_c": 1}}, 422, "plant.m_c"),
    ("unknown axis", "POST", RUNS, {"yaw": {}}, 422, "yaw"),
    ("unknown preset", "POST", RUNS, {"preset": "nope"}, 422, "preset"),
    ("traversal preset", "POST", RUNS, {"preset": "../../etc/passwd"}, 422, "preset"),
    ("preset a number", "POST", LQR, {"axis": "pitch", "preset": 5}, 422, "preset"),
    ("long preset", "POST", RUNS, {"preset": "x" * 10_000}, 422, "preset"),
    # ids: malformed is 422, unknown is 404, traversal never reaches a file
    ("unknown id", "GET", f"{RUNS}/aaaaaaaaaaaaaaaa", None, 404, "run_id"),
    ("upper-case id", "GET", f"{RUNS}/AAAAAAAAAAAAAAAA", None, 422, "run_id"),
    ("16-char traversal id", "GET", f"{RUNS}/..%2f..%2fetc%2fpa", None, 404, "path"),
    ("traversal id", "GET", f"{RUNS}/..%2F..%2Fetc%2Fpasswd", None, 404, "path"),
    ("traversal CSV", "GET", f"{RUNS}/..%2F..%2Fetc%2Fpasswd/series.csv", None, 404, "path"),
    ("traversal share", "GET", "/r/..%2F..%2Fetc%2Fpasswd", None, 404, "path"),
    ("dot-dot share id", "GET", "/r/................", None, 422, "run_id"),
    ("encoded dots", "GET", "/r/%2e%2e%2f%2e%2e%2fetc%2fpasswd", None, 404, "path"),
    ("traversal cursor", "GET", f"{RUNS}?before=../../etc/passwd", None, 422, "before"),
    ("NUL in id", "GET", f"{RUNS}/aaaaaaaaaaaaaaa%00", None, 422, "run_id"),
]


def _send(client: httpx.Client, method: str, path: str, body: object) -> httpx.Response:
    if isinstance(body, Raw):
        return client.request(method, path, content=body.text,
                              headers={"content-type": "application/json"})
    if body is None:
        return client.request(method, path)
    return client.request(method, path, json=body)


@pytest.mark.parametrize("name,method,path,body,status,field", CORPUS,
                         ids=[c[0] for c in CORPUS])
def test_bad_input_is_refused_naming_the_field(api: httpx.Client, name: str, method: str,
                                               path: str, body: object, status: int,
                                               field: str) -> None:
    r = _send(api, method, path, body)
    assert r.status_code == status, r.text
    answer = ErrorOut.model_validate(r.json())
    assert field in [e.field for e in answer.errors], answer
    assert field in answer.message
    assert "root:" not in r.text  # nothing of /etc/passwd, ever


def test_the_corpus_is_large_and_covers_every_kind() -> None:
    """The issue asks for at least 30 bad inputs; every status we promise is exercised."""
    assert len(CORPUS) >= 30
    assert {c[4] for c in CORPUS} == {404, 422}
    assert len({c[0] for c in CORPUS}) == len(CORPUS)


@pytest.mark.parametrize("path", ["/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd",
                                  "/docs/..%2F..%2Fetc%2Fpasswd", "/r/x/..%2F..%2Fpasswd",
                                  "/static/..%2F..%2Fetc%2Fpasswd", "/api/v1/../../etc/passwd"])
def test_no_path_escapes_to_the_file_system(api: httpx.Client, path: str) -> None:
    """There is no static folder to escape: a traversal is a 404 (or 422) in our shape."""
    r = api.get(path)
    assert r.status_code in (404, 422), (path, r.status_code)
    assert "root:" not in r.text
    ErrorOut.model_validate(r.json())


def test_the_limits_are_written_in_the_schema(api: httpx.Client) -> None:
    """What /docs shows: bounds, shapes and the preset names, from the same constants."""
    schemas = api.get("/openapi.json").json()["components"]["schemas"]

    def bounds(model: str, field: str) -> dict:
        prop = schemas[model]["properties"][field]
        return next(s for s in prop.get("anyOf", [prop]) if s.get("type") != "null")

    assert bounds("PlantIn", "m_c_kg")["minimum"] == limits.MASS_MIN_KG
    assert bounds("PlantIn", "m_c_kg")["maximum"] == limits.MASS_MAX_KG
    assert bounds("PlantIn", "l_m")["minimum"] == limits.LENGTH_MIN_M
    assert bounds("ScenarioIn", "dt_s")["minimum"] == limits.DT_MIN_S
    assert bounds("ScenarioIn", "duration_s")["maximum"] == limits.DURATION_MAX_S
    assert str(limits.SAMPLES_MAX) in schemas["ScenarioIn"]["properties"]["duration_s"][
        "description"]
    q = bounds("AxisIn", "Q")
    assert (q["minItems"], q["maxItems"], q["items"]["minItems"]) == (3, 3, 3)
    assert q["items"]["items"]["maximum"] == limits.WEIGHT_ABS_MAX
    r = bounds("AxisIn", "R")
    assert (r["minItems"], r["maxItems"], r["items"]["maxItems"]) == (2, 2, 2)
    assert bounds("AxisIn", "v_des")["maxItems"] == limits.BREAKPOINTS_MAX
    names = {p["name"] for p in api.get("/api/v1/presets").json()}
    assert set(bounds("ScenarioIn", "preset")["enum"]) == names
    assert set(bounds("LqrRequest", "preset")["enum"]) == names
    for model in ("ScenarioIn", "PlantIn", "AxisIn", "LqrRequest"):
        assert schemas[model]["additionalProperties"] is False, model
