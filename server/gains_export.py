"""Export of a tuned controller: one document, rendered as YAML, JSON, C, MATLAB and ROS 2.

:class:`GainsDocument` holds everything a controller needs to run the design elsewhere: K
continuous and discrete per axis, the sign convention ``u = K (x_d - x)``, the state and input
order with units, the control period, Q, R, the plant, the arm's CCT and wrist gains and the
model version. The renderers only format it; numbers are written as Python's shortest
round-trip decimal (``repr``, at most 17 significant digits), so every format reads back to
the same doubles.
"""

from __future__ import annotations

import json
import re
import textwrap
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from kdmr_core.arrays import frozen
from kdmr_core.discrete import check_period, design_discrete_axis
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.pendulum_equivalent import axis_plant
from kdmr_core.plant import AXES, INPUT_NAMES, STATE_NAMES, Axis, Plant
from kdmr_core.run import MODEL_VERSION

FORMAT_NAME = "kdmr-gains"
FORMAT_VERSION = 1
SIGN_CONVENTION = "u = K (x_d - x), x_d = [v_des, 0, 0]"
STATE_UNITS = ("m/s", "rad", "rad/s")
INPUT_UNITS = ("N", "N m")
GAIN_UNITS = tuple(tuple(f"{u}/({x})" if "/" in x else f"{u}/{x}" for x in STATE_UNITS)
                   for u in INPUT_UNITS)
DISCRETIZATION = ("zero-order hold at control_period_s; K_discrete minimizes the continuous "
                  "cost int x'Qx + u'Ru dt over the sampled-data loop (MATLAB's lqrd)")
#: What phi, f and tau are on each axis (kdmr_core.plant).
FRAMES: dict[Axis, str] = {
    "pitch": "phi = rotation about +y (positive tilts the pendulum toward +x); f = f_x, "
             "tau = tau_y",
    "roll": "phi = rotation about +x (positive tilts the pendulum toward -y); f = f_y, "
            "tau = tau_x",
}
_ARM_KEY = re.compile(r"^[a-z][a-z0-9_]*$")
_ROS_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: A model version goes into C and MATLAB strings and comments: keep it to these characters.
_VERSION = re.compile(r"^[A-Za-z0-9._+-]{1,64}$")


@dataclass(frozen=True)
class AxisGains:
    """One axis' weights and gains.

    Attributes:
        axis: ``"pitch"`` or ``"roll"``.
        Q: state weight (3 x 3); R: input weight (2 x 2).
        K_continuous: continuous LQR gain (2 x 3), eq. (21).
        K_discrete: the lqrd gain at the document's control period (2 x 3).
    """

    axis: Axis
    Q: np.ndarray
    R: np.ndarray
    K_continuous: np.ndarray
    K_discrete: np.ndarray


@dataclass(frozen=True)
class DesignPlant:
    """The plant's numbers the designs depend on: eq. (1)'s masses, length, g, the spans.

    The scenario's floor, friction and pendulum choice are not controller parameters (the
    gains of the inertia-equivalent pendulum are designed on its own plant, docs/model.md 16).
    """

    m_c_kg: float
    m_p_kg: float
    l_m: float
    g_mps2: float
    half_span_pitch_m: float
    half_span_roll_m: float

    @classmethod
    def of(cls, plant: Plant) -> DesignPlant:
        """The numbers of ``plant``."""
        return cls(plant.m_c_kg, plant.m_p_kg, plant.l_m, plant.g_mps2, plant.half_span_pitch_m,
                   plant.half_span_roll_m)


@dataclass(frozen=True)
class GainsDocument:
    """A tuned controller, ready to render (see the module docstring).

    Attributes:
        model_version: :data:`kdmr_core.run.MODEL_VERSION` of the models used.
        control_period_s: period of the discrete gains [s].
        plant: the plant's numbers (:class:`DesignPlant`).
        pitch, roll: each axis' weights and gains.
        arm: the arm's settings (CCT and wrist gains, ...) as sorted (name, value) pairs.
    """

    model_version: str
    control_period_s: float
    plant: DesignPlant
    pitch: AxisGains
    roll: AxisGains
    arm: tuple[tuple[str, float | bool], ...]

    @property
    def axes(self) -> tuple[AxisGains, AxisGains]:
        """(pitch, roll)."""
        return self.pitch, self.roll

    def to_dict(self) -> dict[str, Any]:
        """The document as plain Python values (the JSON and YAML structure)."""
        return {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "model_version": self.model_version,
            "sign_convention": SIGN_CONVENTION,
            "state_order": list(STATE_NAMES),
            "state_units": list(STATE_UNITS),
            "input_order": list(INPUT_NAMES),
            "input_units": list(INPUT_UNITS),
            "gain_units": [list(row) for row in GAIN_UNITS],
            "control_period_s": self.control_period_s,
            "discretization": DISCRETIZATION,
            "plant": {k: float(v) for k, v in self.plant.__dict__.items()},
            "axes": {g.axis: {"frame": FRAMES[g.axis], "Q": g.Q.tolist(), "R": g.R.tolist(),
                              "K_continuous": g.K_continuous.tolist(),
                              "K_discrete": g.K_discrete.tolist()} for g in self.axes},
            "arm": dict(self.arm),
        }


def _arm_settings(arm: Mapping[str, object]) -> tuple[tuple[str, float | bool], ...]:
    out: list[tuple[str, float | bool]] = []
    for key, value in arm.items():
        if not isinstance(key, str) or not _ARM_KEY.match(key):
            raise ParameterError(f"arm.{key}", "must be a lower-case identifier "
                                               "([a-z][a-z0-9_]*)")
        if isinstance(value, bool):
            out.append((key, value))
        elif isinstance(value, (int, float, np.integer, np.floating)) and np.isfinite(value):
            out.append((key, float(value)))
        else:
            raise ParameterError(f"arm.{key}", f"must be a finite number or a boolean, "
                                               f"got {value!r}")
    return tuple(sorted(out))


def build_gains_document(plant: Plant, weights: Mapping[str, tuple[object, object]],
                         control_period_s: float, arm: Mapping[str, object],
                         model_version: str = MODEL_VERSION) -> GainsDocument:
    """Design both axes (continuous and discrete) and collect the document.

    Args:
        plant: the plant parameters.
        weights: ``{"pitch": (Q, R), "roll": (Q, R)}``.
        control_period_s: the controller's period [s] (e.g. 1 / the arm's control rate).
        arm: the arm's settings as a plain dict, e.g. ``ArmScenario(...).model_dump()``.
        model_version: the models' version.

    Raises:
        ParameterError: a missing axis, bad weights or period, a bad arm setting or model
            version.
    """
    dt = check_period(control_period_s, "control_period_s")
    if not isinstance(model_version, str) or not _VERSION.match(model_version):
        raise ParameterError("model_version", "must be 1-64 characters of [A-Za-z0-9._+-]")
    axes = []
    for axis in AXES:
        if axis not in weights:
            raise ParameterError(axis, "the weights (Q, R) of both axes are needed")
        Q, R = weights[axis]
        model = axis_plant(plant, axis)
        design = design_axis(model, axis, Q, R)
        discrete = design_discrete_axis(model, axis, Q, R, dt, field_dt="control_period_s")
        axes.append(AxisGains(axis, frozen(np.asarray(Q, dtype=float)),
                              frozen(np.asarray(R, dtype=float)), design.K, discrete.K))
    return GainsDocument(model_version, dt, DesignPlant.of(plant), axes[0], axes[1],
                         _arm_settings(arm))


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
    for g in doc.axes:
        params[g.axis] = {name: [float(v) for v in getattr(g, name).ravel()]
                          for name in ("K_discrete", "K_continuous", "Q", "R")}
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
        f" * KDMR_CONTROL_PERIOD_S with the sampled state; hold u until the next call. */\n"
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
             f'static const char KDMR_MODEL_VERSION[] = "{_c_string(doc.model_version)}";\n',
             f"static const double KDMR_CONTROL_PERIOD_S = {_num(doc.control_period_s)};\n\n"]
    for g in doc.axes:
        a = g.axis.upper()
        parts.append(f"/* {g.axis}: {FRAMES[g.axis]} */\n")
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
    lines.append(f"{name}.control_period_s = {_num(doc.control_period_s)};")
    for g in doc.axes:
        lines.append(f"{name}.{g.axis}.frame = {_m_string(FRAMES[g.axis])};")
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
