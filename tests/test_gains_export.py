"""The gains document and its renderings: exact round trips, and the C header compiled by gcc."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from kdmr_core.discrete import design_discrete_axis
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.run import MODEL_VERSION
from kdmr_core.scenario import default_scenario
from server.gains_export import (
    EXPORT_FORMATS,
    SIGN_CONVENTION,
    GainsDocument,
    build_gains_document,
    render_c_header,
    render_json,
    render_matlab,
    render_ros2_params,
    render_yaml,
)

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2"]


@pytest.fixture(scope="module")
def doc(plant: Plant) -> GainsDocument:
    """The default scenario's controller: Model 1 on pitch, Model 2 on roll, 1 kHz."""
    arm = default_scenario().arm.model_dump()
    return build_gains_document(plant, {"pitch": (MODEL1_Q, MODEL1_R),
                                        "roll": (MODEL2_Q, MODEL2_R)},
                                1.0 / arm["control_rate_hz"], arm)


def _assert_same_numbers(parsed: dict[str, Any], doc: GainsDocument) -> None:
    """Every number of the document read back bit for bit (== on floats)."""
    assert parsed["control_period_s"] == doc.control_period_s
    assert parsed["plant"] == {k: float(v) for k, v in doc.plant.__dict__.items()}
    assert parsed["arm"] == dict(doc.arm)
    for g in doc.axes:
        axis = parsed["axes"][g.axis]
        for key in ("Q", "R", "K_continuous", "K_discrete"):
            assert np.array_equal(np.array(axis[key]), getattr(g, key)), (g.axis, key)


def test_document_holds_the_designs(doc: GainsDocument, plant: Plant) -> None:
    assert doc.model_version == MODEL_VERSION and doc.control_period_s == 1e-3
    for g, (Q, R) in zip(doc.axes, ((MODEL1_Q, MODEL1_R), (MODEL2_Q, MODEL2_R)), strict=True):
        np.testing.assert_array_equal(g.K_continuous, design_axis(plant, g.axis, Q, R).K)
        np.testing.assert_array_equal(
            g.K_discrete, design_discrete_axis(plant, g.axis, Q, R, 1e-3).K)
        assert not g.K_discrete.flags.writeable and not g.Q.flags.writeable
    d = doc.to_dict()
    assert d["sign_convention"] == SIGN_CONVENTION == "u = K (x_d - x), x_d = [v_des, 0, 0]"
    assert d["state_order"] == ["v_mps", "phi_rad", "phi_dot_radps"]
    assert d["input_order"] == ["f_n", "tau_nm"]
    assert d["gain_units"][0] == ["N/(m/s)", "N/rad", "N/(rad/s)"]
    assert dict(doc.arm)["kp_x"] == 200.0 and dict(doc.arm)["kv_wrist_pitch"] == 40.0


def test_json_and_yaml_read_back_exactly(doc: GainsDocument) -> None:
    for text in (render_json(doc), render_yaml(doc)):
        parsed = json.loads(text) if text.startswith("{") else yaml.safe_load(text)
        assert parsed == doc.to_dict()
        _assert_same_numbers(parsed, doc)


def test_ros2_parameters_read_back_as_flat_row_major_arrays(doc: GainsDocument) -> None:
    parsed = yaml.safe_load(render_ros2_params(doc, node_name="kdmr_lqr"))
    assert list(parsed) == ["kdmr_lqr"] and list(parsed["kdmr_lqr"]) == ["ros__parameters"]
    p = parsed["kdmr_lqr"]["ros__parameters"]
    assert p["matrix_layout"] == "row-major" and p["model_version"] == MODEL_VERSION
    for g in doc.axes:
        for key, shape in (("K_discrete", "K_shape"), ("K_continuous", "K_shape"),
                           ("Q", "Q_shape"), ("R", "R_shape")):
            flat = p[g.axis][key]
            assert all(type(v) is float for v in flat)  # ROS 2 double arrays, no ints
            assert np.array_equal(np.reshape(flat, p[shape]), getattr(g, key))
    assert p["control_period_s"] == doc.control_period_s
    assert p["plant"]["m_c_kg"] == doc.plant.m_c_kg and p["arm"] == dict(doc.arm)
    with pytest.raises(ParameterError) as err:
        render_ros2_params(doc, node_name="bad name")
    assert err.value.field == "node_name"


def _parse_matlab(text: str) -> dict[str, Any]:
    """Read the script's ``a.b.c = value;`` lines: numbers, [..; ..] matrices, 'strings',
    {'cells'}, true/false. No MATLAB here, so this is the reader."""
    out: dict[str, Any] = {}
    for line in text.splitlines():
        if not line or line.startswith("%") or line.endswith("struct();"):
            continue
        m = re.fullmatch(r"([A-Za-z]\w*(?:\.\w+)+) = (.*);", line)
        assert m, line
        path, value = m.group(1).split(".")[1:], m.group(2)
        parsed: Any
        if value.startswith("["):
            parsed = [[float(v) for v in row.split(",")] for row in value[1:-1].split(";")]
        elif value.startswith("{"):
            parsed = re.findall(r"'((?:[^']|'')*)'", value)
        elif value.startswith("'"):
            parsed = value[1:-1].replace("''", "'")
        elif value in ("true", "false"):
            parsed = value == "true"
        else:
            parsed = float(value)
        node = out
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = parsed
    return out


def test_matlab_script_reads_back_exactly(doc: GainsDocument) -> None:
    parsed = _parse_matlab(render_matlab(doc))
    parsed["axes"] = {a: parsed.pop(a) for a in ("pitch", "roll")}
    _assert_same_numbers(parsed, doc)
    assert parsed["sign_convention"] == SIGN_CONVENTION
    assert parsed["state_order"] == ["v_mps", "phi_rad", "phi_dot_radps"]
    assert parsed["model_version"] == MODEL_VERSION


_MAIN_C = r"""
#include <stdio.h>
#include "kdmr_gains.h"

double other_unit(double v_des);

static void print_matrix(const double k[2][3])
{
    int i, j;
    for (i = 0; i < 2; ++i) {
        for (j = 0; j < 3; ++j) {
            printf("%.17g\n", k[i][j]);
        }
    }
}

int main(void)
{
    double x[3], v_des, u[2];
    print_matrix(KDMR_PITCH_K_DISCRETE);
    print_matrix(KDMR_ROLL_K_DISCRETE);
    printf("%.17g\n%.17g\n", KDMR_CONTROL_PERIOD_S, other_unit(1.0));
    while (scanf("%lf %lf %lf %lf", &x[0], &x[1], &x[2], &v_des) == 4) {
        kdmr_pitch_control(x, v_des, u);
        printf("%.17g %.17g ", u[0], u[1]);
        kdmr_roll_control(x, v_des, u);
        printf("%.17g %.17g\n", u[0], u[1]);
    }
    return 0;
}
"""

_OTHER_C = r"""
#include "kdmr_gains.h"

double other_unit(double v_des);

double other_unit(double v_des)
{
    const double x[3] = {0.0, 0.0, 0.0};
    double u[2];
    kdmr_roll_control(x, v_des, u);
    return u[0];
}
"""


def test_c_header_compiles_and_computes_python_u(doc: GainsDocument, tmp_path: Path) -> None:
    """gcc -std=c99 -Wall -Wextra -pedantic -Werror -O2, the header in two translation units (so
    it must not define external symbols); the compiled arrays equal K_d bit for bit and
    u = K_d (x_d - x) equals numpy's within 1e-12 of the terms' size |K_d| |x_d - x|."""
    gcc = shutil.which("gcc")
    assert gcc, "Debian's gcc is part of the machine (notes/tools.md)"
    (tmp_path / "kdmr_gains.h").write_text(render_c_header(doc))
    (tmp_path / "main.c").write_text(_MAIN_C)
    (tmp_path / "other.c").write_text(_OTHER_C)
    build = subprocess.run([gcc, *CFLAGS, "-o", str(tmp_path / "prog"), "main.c", "other.c"],
                           capture_output=True, text=True, cwd=tmp_path)
    assert build.returncode == 0, build.stderr
    rng = np.random.default_rng(20240611)
    n = 300
    x = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-0.3, 0.3, n),
                         rng.uniform(-3, 3, n)])
    v_des = rng.uniform(-4, 4, n)
    stdin = "".join(" ".join(repr(float(v)) for v in (*row, d)) + "\n"
                    for row, d in zip(x, v_des, strict=True))
    run = subprocess.run([str(tmp_path / "prog")], input=stdin, capture_output=True, text=True,
                         timeout=60, check=True)
    lines = run.stdout.split("\n")
    header = [float(v) for v in lines[:14]]
    assert np.array_equal(np.reshape(header[:6], (2, 3)), doc.pitch.K_discrete)
    assert np.array_equal(np.reshape(header[6:12], (2, 3)), doc.roll.K_discrete)
    assert header[12] == doc.control_period_s
    assert header[13] == pytest.approx(doc.roll.K_discrete[0, 0], rel=1e-15)  # other unit
    got = np.array([[float(v) for v in line.split()] for line in lines[14:] if line])
    assert got.shape == (n, 4)
    e = np.column_stack([v_des - x[:, 0], -x[:, 1], -x[:, 2]])
    for k, K in ((0, doc.pitch.K_discrete), (2, doc.roll.K_discrete)):
        expected = e @ K.T  # u = K_d (x_d - x), row by row
        size = np.abs(e) @ np.abs(K).T
        assert np.all(np.abs(got[:, k:k + 2] - expected) <= 1e-12 * size)


def test_c_header_is_guarded_and_names_the_conventions(doc: GainsDocument) -> None:
    text = render_c_header(doc)
    assert text.count("#ifndef KDMR_GAINS_H") == 1 and text.rstrip().endswith("#endif "
                                                                            "/* KDMR_GAINS_H */")
    assert "void kdmr_pitch_control(const double x[3], double v_des, double u[2])" in text
    assert "void kdmr_roll_control(const double x[3], double v_des, double u[2])" in text
    assert SIGN_CONVENTION in text and "static const double KDMR_PITCH_K_DISCRETE[2][3]" in text
    for name in ("pitch", "roll"):
        assert f"static const double KDMR_{name.upper()}_K_CONTINUOUS[2][3]" in text


def test_registry_renders_every_format(doc: GainsDocument) -> None:
    assert set(EXPORT_FORMATS) == {"yaml", "json", "c", "matlab", "ros2"}
    for fmt in EXPORT_FORMATS.values():
        text = fmt.render(doc)
        assert text.endswith("\n") and repr(float(doc.pitch.K_discrete[0, 0])) in text


def test_bad_input_is_named(plant: Plant) -> None:
    weights = {"pitch": (MODEL1_Q, MODEL1_R), "roll": (MODEL2_Q, MODEL2_R)}
    cases: list[tuple[dict[str, Any], str]] = [
        ({"weights": {"pitch": weights["pitch"]}}, "roll"),
        ({"control_period_s": 0.0}, "control_period_s"),
        ({"control_period_s": float("nan")}, "control_period_s"),
        ({"arm": {"kp_x": float("inf")}}, "arm.kp_x"),
        ({"arm": {"kp_x": "200"}}, "arm.kp_x"),
        ({"arm": {"Kp X": 1.0}}, "arm.Kp X"),
        ({"model_version": "2 */ int x;"}, "model_version"),
        ({"weights": {**weights, "roll": (np.diag([0.0, 1.0, 1.0]), MODEL2_R)}}, "roll.Q"),
    ]
    for change, field in cases:
        args: dict[str, Any] = {"plant": plant, "weights": weights, "control_period_s": 1e-3,
                                "arm": {"kp_x": 200.0}, **change}
        with pytest.raises(ParameterError) as err:
            build_gains_document(**args)
        assert err.value.field == field, change
