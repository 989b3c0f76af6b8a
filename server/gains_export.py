"""Export of a tuned controller: one document, rendered as YAML, JSON, C, MATLAB and ROS 2.

The document is :class:`server.gains_document.GainsDocument` (its names are re-exported
here). The renderers only format it; numbers are written as Python's shortest round-trip
decimal (``repr``, at most 17 significant digits), so every format reads back to the same
doubles.
"""

from __future__ import annotations

import json
import re
import textwrap
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from kdmr_core.errors import ParameterError
from kdmr_core.plant import AXES, Axis
from server.gains_document import (
    DISCRETIZATION,
    FORMAT_NAME,
    FORMAT_VERSION,
    FRAMES,
    GAIN_UNITS,
    INPUT_UNITS,
    SIGN_CONVENTION,
    STATE_UNITS,
    AxisGains,
    DesignPlant,
    GainsDocument,
    build_gains_document,
    scenario_gains_document,
)

__all__ = [
    "DISCRETIZATION", "EXPORT_FORMATS", "FORMAT_NAME", "FORMAT_VERSION", "FRAMES",
    "GAINS_DESCRIPTIONS", "GAIN_UNITS", "INPUT_UNITS", "SIGN_CONVENTION", "STATE_UNITS",
    "AxisGains", "DesignPlant", "ExportFormat", "GainsDocument", "GainsFile",
    "build_gains_document", "gains_file", "render_c_header", "render_json", "render_matlab",
    "render_ros2_params", "render_yaml", "scenario_gains_document",
]
_ROS_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

def _num(x: float) -> str:
    """Shortest decimal that reads back to the same double (valid C, MATLAB and YAML)."""
    return repr(float(x))


def render_json(doc: GainsDocument) -> str:
    """The document as JSON (floats as ``repr``, no NaN or infinity)."""
    return json.dumps(doc.to_dict(), indent=2, allow_nan=False) + "\n"


def _header_lines(doc: GainsDocument) -> list[str]:
    """The conventions, as comment lines of at most 92 characters."""
    text = [
        f"KDMR Tuner LQR gains ({FORMAT_NAME} {FORMAT_VERSION}, model version "
        f"{doc.model_version}); generated, regenerate rather than edit.",
        f"Sign convention: {SIGN_CONVENTION}.",
        "State x = [v (m/s), phi (rad), phi_dot (rad/s)]; input u = [f (N), tau (N m)].",
        *(f"{axis}: {FRAMES[axis]}." for axis in AXES),
        f"Discrete gains: {DISCRETIZATION}.",
        *(f"{g.axis}: a given gain K, not designed from Q, R; its K_discrete is K itself, "
          "held at the control period." for g in doc.axes if g.gain == "given"),
    ]
    return [wrapped for line in text
            for wrapped in textwrap.wrap(line, 92, subsequent_indent="  ")]


class _Dumper(yaml.SafeDumper):
    """Block-style maps, flow-style lists of scalars (one matrix row or vector a line)."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    flat = all(not isinstance(v, (list, dict)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat)


_Dumper.add_representer(list, _represent_list)


def _dump(data: dict[str, Any]) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                     width=100)


def render_yaml(doc: GainsDocument) -> str:
    """The document as YAML (same structure as JSON; ``yaml.safe_load`` reads it back)."""
    comments = "".join(f"# {line}\n" for line in _header_lines(doc))
    return comments + _dump(doc.to_dict())


def render_ros2_params(doc: GainsDocument, node_name: str = "kdmr_controller") -> str:
    """A ROS 2 parameters file: ``node_name: {ros__parameters: {...}}``.

    Matrices are flat row-major double arrays (ROS 2 parameters have no 2-D arrays), with
    their shape beside them (``K_shape``); nested maps become dotted parameter names
    (``pitch.K_discrete``).
    """
    if not _ROS_NAME.match(node_name):
        raise ParameterError("node_name", "must be a ROS 2 node name ([A-Za-z_][A-Za-z0-9_]*)")
    d = doc.to_dict()
    params: dict[str, Any] = {
        "format": FORMAT_NAME, "format_version": FORMAT_VERSION,
        "model_version": doc.model_version, "sign_convention": SIGN_CONVENTION,
        "state_order": d["state_order"], "input_order": d["input_order"],
        "matrix_layout": "row-major", "K_shape": [2, 3], "Q_shape": [3, 3], "R_shape": [2, 2],
        "control_period_s": doc.control_period_s,
    }
    if doc.control_period_s is None:  # the axes' own periods below
        del params["control_period_s"]
    for g in doc.axes:
        params[g.axis] = {name: [float(v) for v in getattr(g, name).ravel()]
                          for name in ("K_discrete", "K_continuous", "Q", "R")}
        params[g.axis]["control_period_s"] = g.control_period_s
        params[g.axis]["controller"] = g.controller
    params["plant"] = d["plant"]
    params["arm"] = d["arm"]
    comments = "".join(f"# {line}\n" for line in _header_lines(doc))
    return comments + _dump({node_name: {"ros__parameters": params}})


def _c_matrix(name: str, m: np.ndarray) -> str:
    rows = ",\n".join("    {" + ", ".join(_num(v) for v in row) + "}" for row in m)
    return f"static const double {name}[{m.shape[0]}][{m.shape[1]}] = {{\n{rows}\n}};\n"


def _c_control(axis: Axis) -> str:
    k = f"KDMR_{axis.upper()}_K_DISCRETE"
    return (
        f"/* u = K_d (x_d - x), x_d = [v_des, 0, 0]: the {axis} controller, called every\n"
        f" * KDMR_{axis.upper()}_CONTROL_PERIOD_S with the sampled state; hold u until the next "
        "call. */\n"
        f"static inline void kdmr_{axis}_control(const double x[3], double v_des, "
        f"double u[2])\n"
        "{\n"
        "    const double e[3] = {v_des - x[0], -x[1], -x[2]};\n"
        "    int i;\n"
        "    for (i = 0; i < 2; ++i) {\n"
        f"        u[i] = {k}[i][0] * e[0] + {k}[i][1] * e[1] + {k}[i][2] * e[2];\n"
        "    }\n"
        "}\n"
    )


def render_c_header(doc: GainsDocument) -> str:
    """A C99 header: ``static const double`` arrays and the two control functions.

    ``kdmr_pitch_control`` and ``kdmr_roll_control`` are ``static inline`` so that the header
    can be included in several files and an unused one draws no warning.
    """
    intro = "/*\n" + "".join(f" * {line}\n" for line in _header_lines(doc)) + " */\n"
    parts = [intro, "#ifndef KDMR_GAINS_H\n#define KDMR_GAINS_H\n\n",
             "#define KDMR_N_STATES 3\n#define KDMR_N_INPUTS 2\n\n",
             f'static const char KDMR_MODEL_VERSION[] = "{_c_string(doc.model_version)}";\n']
    if doc.control_period_s is not None:  # both axes at one rate
        parts.append(f"static const double KDMR_CONTROL_PERIOD_S = "
                     f"{_num(doc.control_period_s)};\n")
    parts.append("\n")
    for g in doc.axes:
        a = g.axis.upper()
        parts.append(f"/* {g.axis}: {FRAMES[g.axis]} */\n")
        parts.append(f"static const double KDMR_{a}_CONTROL_PERIOD_S = "
                     f"{_num(g.control_period_s)};\n")
        for name in ("K_discrete", "K_continuous", "Q", "R"):
            parts.append(_c_matrix(f"KDMR_{a}_{name.upper()}", getattr(g, name)))
        parts.append("\n")
    parts.append("/* plant */\n")
    parts += [f"static const double KDMR_PLANT_{k.upper()} = {_num(v)};\n"
              for k, v in doc.plant.__dict__.items()]
    parts.append("\n/* arm: CCT and wrist gains and the other settings */\n")
    for k, v in doc.arm:
        if isinstance(v, bool):
            parts.append(f"static const int KDMR_ARM_{k.upper()} = {int(v)};\n")
        else:
            parts.append(f"static const double KDMR_ARM_{k.upper()} = {_num(v)};\n")
    parts.append("\n")
    parts += [_c_control(axis) + "\n" for axis in AXES]
    parts.append("#endif /* KDMR_GAINS_H */\n")
    return "".join(parts)


def _c_string(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"')


def _m_string(s: str) -> str:
    return "'" + s.replace("'", "''") + "'"


def _m_matrix(m: np.ndarray) -> str:
    return "[" + "; ".join(", ".join(_num(v) for v in row) for row in m) + "]"


def render_matlab(doc: GainsDocument, name: str = "kdmr") -> str:
    """A MATLAB script that builds the struct ``name`` (``kdmr.pitch.K_discrete``, ...)."""
    if not _ROS_NAME.match(name):
        raise ParameterError("name", "must be a MATLAB identifier")
    d = doc.to_dict()
    lines = [f"% {line}" for line in _header_lines(doc)]
    lines += [f"% Use: u = {name}.pitch.K_discrete * ([v_des; 0; 0] - x)", "",
              f"{name} = struct();",
              f"{name}.format = {_m_string(FORMAT_NAME)};",
              f"{name}.format_version = {FORMAT_VERSION};",
              f"{name}.model_version = {_m_string(doc.model_version)};",
              f"{name}.sign_convention = {_m_string(SIGN_CONVENTION)};"]
    for key in ("state_order", "state_units", "input_order", "input_units"):
        lines.append(f"{name}.{key} = {{" + ", ".join(_m_string(s) for s in d[key]) + "};")
    if doc.control_period_s is not None:
        lines.append(f"{name}.control_period_s = {_num(doc.control_period_s)};")
    for g in doc.axes:
        lines.append(f"{name}.{g.axis}.frame = {_m_string(FRAMES[g.axis])};")
        lines.append(f"{name}.{g.axis}.control_period_s = {_num(g.control_period_s)};")
        lines.append(f"{name}.{g.axis}.controller = {_m_string(g.controller)};")
        for key in ("K_discrete", "K_continuous", "Q", "R"):
            lines.append(f"{name}.{g.axis}.{key} = {_m_matrix(getattr(g, key))};")
    lines += [f"{name}.plant.{k} = {_num(v)};" for k, v in doc.plant.__dict__.items()]
    for k, v in doc.arm:
        value = ("true" if v else "false") if isinstance(v, bool) else _num(v)
        lines.append(f"{name}.arm.{k} = {value};")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class ExportFormat:
    """One rendering: its media type, file name suffix and renderer."""

    media_type: str
    suffix: str
    render: Callable[[GainsDocument], str]


#: Every export format by name (one declaration for the API, the CLI and the dashboard).
EXPORT_FORMATS: dict[str, ExportFormat] = {
    "yaml": ExportFormat("application/yaml", ".yaml", render_yaml),
    "json": ExportFormat("application/json", ".json", render_json),
    "c": ExportFormat("text/x-c", ".h", render_c_header),
    "matlab": ExportFormat("text/x-matlab", ".m", render_matlab),
    "ros2": ExportFormat("application/yaml", ".ros2.yaml", render_ros2_params),
}
#: What each format is, in words (the routes' and the CLI's help).
GAINS_DESCRIPTIONS = {"yaml": "YAML (kdmr run reads it back)", "json": "JSON",
                      "c": "a C99 header", "matlab": "a MATLAB script",
                      "ros2": "a ROS 2 parameters file"}


@dataclass(frozen=True)
class GainsFile:
    """One rendered export: its file name, media type and text."""

    filename: str
    media_type: str
    text: str


def gains_file(doc: GainsDocument, fmt: str, stem: str) -> GainsFile:
    """``doc`` rendered as ``fmt`` (a key of :data:`EXPORT_FORMATS`), named ``stem + suffix``.

    Raises:
        ParameterError: an unknown format (named ``format``).
    """
    if fmt not in EXPORT_FORMATS:
        raise ParameterError("format", f"must be one of {', '.join(EXPORT_FORMATS)}, "
                                       f"got {fmt!r}")
    f = EXPORT_FORMATS[fmt]
    return GainsFile(stem + f.suffix, f.media_type, f.render(doc))
