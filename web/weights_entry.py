"""Exact Q and R typed as text (off-diagonals too), and Bryson's rule as a starting point.

The log10 sliders reach only the diagonal and only to their step; here every entry is typed
exactly (``1, 0, 0; 0, 0, 0; 0, 0, 0`` or ``[[1, 0, 0], ...]``) and checked by the core's
own rules (shape, symmetric, Q PSD, R PD) before it replaces the weights. The Bryson panel
turns the largest acceptable excursions into Q = diag(1/x_max^2), R = diag(1/u_max^2)
(:mod:`kdmr_core.bryson`). Both hand the weights to a callback; the controls apply them.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from typing import Any

import viser

from kdmr_core import AXES, ParameterError, Scenario, linear_model
from kdmr_core.bryson import BrysonLimits, bryson_weights, check_detectable
from kdmr_core.lqr import validate_weights

Matrix = list[list[float]]
#: Called with the axis and the new (Q, R).
OnWeights = Callable[[str, Matrix, Matrix], None]
#: Called with the axis and a given gain K (None: design K from Q, R again).
OnGain = Callable[[str, Matrix | None], None]


def format_matrix(m: Any, digits: int | None = None) -> str:
    """Rows joined by ``;``, entries by ``,``: each number's shortest exact decimal.

    With ``digits``, each to that many significant digits (for reading, not to type back).
    """
    def num(v: float) -> str:
        if digits is not None:
            return f"{float(v):.{digits}g}"
        text = repr(float(v))
        return text[:-2] if text.endswith(".0") else text

    return "; ".join(", ".join(num(v) for v in row) for row in m)


def parse_matrix(text: str, n: int, field: str, cols: int | None = None) -> Matrix:
    """An n x cols (default n x n) matrix from ``a, b, c; d, e, f; ...`` (or spaces) or JSON.

    Raises:
        ParameterError: naming ``field``: not numbers, or not n x cols.
    """
    cols = n if cols is None else cols
    try:
        if text.strip().startswith("["):
            rows = [[float(v) for v in row] for row in json.loads(text)]
        else:
            rows = [[float(v) for v in re.split(r"[,\s]+", row.strip()) if v]
                    for row in text.split(";") if row.strip()]
    except (ValueError, TypeError) as exc:
        raise ParameterError(field, f"must be numbers, rows separated by ';' ({exc})") from None
    if len(rows) != n or any(len(r) != cols for r in rows):
        raise ParameterError(field, f"must be {n}x{cols}: {n} rows of {cols} numbers "
                                    "separated by ';'")
    return rows


class ExactWeights:
    """One axis' Q and R as text, and the button that applies them; a given gain K too."""

    def __init__(self, gui: viser.GuiApi, axis: str, on_weights: OnWeights,
                 on_error: Callable[[Exception], None], on_gain: OnGain | None = None) -> None:
        self.axis = axis
        self.q = gui.add_text("Q exact", "", hint="3x3 on [v, φ, φ̇]: rows separated by ';'")
        self.r = gui.add_text("R exact", "", hint="2x2 on [f, τ]: rows separated by ';'")
        self.apply = gui.add_button("Apply exact Q, R", hint="replace the weights by these")
        self.apply.on_click(lambda _: self._apply(on_weights, on_error))
        self.k = gui.add_text("K given", "", hint="2x3 gain, [f, τ] from [v, φ, φ̇], run "
                                                 "instead of the LQR design; empty: the design")
        self.apply_k = gui.add_button("Run this K", hint="run the gain above (empty: design "
                                                         "K from Q, R again)")
        if on_gain is not None:
            self.apply_k.on_click(lambda _: self._apply_gain(on_gain, on_error))

    def show(self, Q: Any, R: Any, K: Any = None) -> None:  # noqa: N803
        """Show the weights in effect (and the given gain, if any)."""
        self.q.value, self.r.value = format_matrix(Q), format_matrix(R)
        self.k.value = "" if K is None else format_matrix(K)

    def _apply_gain(self, on_gain: OnGain, on_error: Callable[[Exception], None]) -> None:
        text = self.k.value.strip()
        try:
            K = None if not text else parse_matrix(text, 2, f"{self.axis}.K", cols=3)  # noqa: N806
        except ParameterError as exc:
            on_error(exc)
            return
        on_gain(self.axis, K)

    def _apply(self, on_weights: OnWeights, on_error: Callable[[Exception], None]) -> None:
        try:
            Q = parse_matrix(self.q.value, 3, f"{self.axis}.Q")  # noqa: N806
            R = parse_matrix(self.r.value, 2, f"{self.axis}.R")  # noqa: N806
            validate_weights(Q, R, 3, 2, f"{self.axis}.Q", f"{self.axis}.R")
        except ParameterError as exc:
            on_error(exc)
            return
        on_weights(self.axis, Q, R)


#: Bryson limit fields, their labels and Model 1's equivalents (0: not weighted).
BRYSON_INPUTS = (("v_error_max_mps", "|v error| max [m/s]", 1.0),
                 ("phi_max_rad", "|φ| max [rad] (0: free)", 0.0),
                 ("phi_dot_max_radps", "|φ̇| max [rad/s] (0: free)", 0.0),
                 ("f_max_n", "|f| max [N]", 182.574),
                 ("tau_max_nm", "|τ| max [N·m]", 0.1))


class BrysonPanel:
    """Bryson's rule: the largest acceptable excursions to Q, R of the chosen axis."""

    def __init__(self, gui: viser.GuiApi, scenario: Callable[[], Scenario],
                 on_weights: OnWeights, on_error: Callable[[Exception], None]) -> None:
        self.axis = gui.add_dropdown("axis", AXES, initial_value=AXES[0])
        self.limits = {name: gui.add_number(label, value, min=0.0, step=0.001)
                       for name, label, value in BRYSON_INPUTS}
        self.button = gui.add_button("Set Q, R from the limits")
        self._scenario = scenario
        self.button.on_click(lambda _: self.apply(on_weights, on_error))

    def apply(self, on_weights: OnWeights, on_error: Callable[[Exception], None]) -> None:
        """Check the limits, make the weights and hand them over (or report why not)."""
        axis = str(self.axis.value)
        values = {name: float(h.value) for name, h in self.limits.items()}
        try:
            limits = BrysonLimits(*(None if values[n] == 0 and n.endswith(("rad", "radps",
                                                                             "mps")) else
                                    values[n] for n, _, _ in BRYSON_INPUTS))
            check_detectable(limits, linear_model(self._scenario().plant, axis)[0])  # type: ignore[arg-type]
        except ParameterError as exc:
            on_error(exc)
            return
        Q, R = bryson_weights(limits)  # noqa: N806
        on_weights(axis, Q.tolist(), R.tolist())
