"""Physics failures are results, not crashes: any scenario the schema accepts either runs to
finite series and metrics (JSON without NaN) or is refused with a ParameterError naming a
field. Hypothesis draws plants, weights and commands over the whole schema ranges."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kdmr_core import limits
from kdmr_core.errors import NumericalError, ParameterError
from kdmr_core.lqr import _uncontrollable_unstable, design_lqr
from kdmr_core.plant import Plant, linear_model
from kdmr_core.run import check_finite, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve


def log_uniform(low: float, high: float) -> st.SearchStrategy[float]:
    return st.floats(math.log(low), math.log(high)).map(math.exp).map(
        lambda x: min(max(x, low), high))


def psd(n: int, definite: bool) -> st.SearchStrategy[list[list[float]]]:
    """Symmetric PSD (PD) matrices with entries over many decades, within the schema's bound."""
    scale = log_uniform(1e-6, 1e6)
    diag = st.lists(log_uniform(1e-12, 1e12) if definite else
                    st.one_of(st.just(0.0), log_uniform(1e-12, 1e12)), min_size=n, max_size=n)
    dense = st.tuples(st.lists(st.floats(-1, 1), min_size=n * n, max_size=n * n), scale).map(
        lambda a: (np.reshape(a[0], (n, n)) @ np.reshape(a[0], (n, n)).T * a[1]
                   + (np.eye(n) * 1e-3 * a[1] if definite else 0)).tolist())
    return st.one_of(diag.map(lambda d: np.diag(d).tolist()), dense)


plants = st.fixed_dictionaries({
    "m_c_kg": log_uniform(limits.MASS_MIN_KG, limits.MASS_MAX_KG),
    "m_p_kg": log_uniform(limits.MASS_MIN_KG, limits.MASS_MAX_KG),
    "l_m": log_uniform(limits.LENGTH_MIN_M, limits.LENGTH_MAX_M),
    "g_mps2": log_uniform(limits.G_MIN_MPS2, limits.G_MAX_MPS2),
    "half_span_pitch_m": log_uniform(limits.HALF_SPAN_MIN_M, limits.HALF_SPAN_MAX_M),
    "half_span_roll_m": log_uniform(limits.HALF_SPAN_MIN_M, limits.HALF_SPAN_MAX_M),
})
command = st.lists(st.tuples(st.floats(0, 0.3), st.floats(-limits.SPEED_MAX_MPS,
                                                           limits.SPEED_MAX_MPS)),
                   max_size=4).map(lambda pts: sorted({t: v for t, v in pts}.items()))
axes = st.fixed_dictionaries({"Q": psd(3, definite=False), "R": psd(2, definite=True),
                              "v_des": command})


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plants, axes, axes, st.sampled_from([1e-4, 1e-3, 1e-2, 0.1]))
def test_any_valid_scenario_runs_finite_or_is_refused_by_name(plant: dict, pitch: dict,
                                                              roll: dict, dt_s: float) -> None:
    request = ScenarioIn.model_validate({"plant": plant, "pitch": pitch, "roll": roll,
                                         "duration_s": 0.3, "dt_s": dt_s}, strict=False)
    scenario = resolve(request)
    try:
        result = run_scenario(scenario)
    except ParameterError as exc:
        assert exc.field.split(".")[0].split("[")[0] in {"plant", "pitch", "roll",
                                                         "duration_s"}, exc
        assert exc.rule
        return
    for name, values in result.series().items():
        assert np.all(np.isfinite(values)), name
    for axis in ("pitch", "roll"):
        run = result.axis(axis)
        assert run.design.is_stable
        json.dumps(run.metrics.as_json(), allow_nan=False)


def test_solver_failure_is_a_named_numerical_error(plant: Plant) -> None:
    """Weights 24 decades apart: the Riccati solver fails; the error names R and says why."""
    A, B = linear_model(plant, "pitch")
    with pytest.raises(NumericalError, match="orders of magnitude") as info:
        design_lqr(A, B, np.eye(3) * 1e12, np.eye(2) * 1e-12, "pitch.Q", "pitch.R")
    assert info.value.field == "pitch.R"


def test_plants_over_the_whole_range_are_stabilizable() -> None:
    """The cart + pendulum with force and torque is controllable for every plant the schema
    accepts; the PBH test must not call a badly scaled one unstabilizable."""
    corners = [limits.MASS_MIN_KG, limits.MASS_MAX_KG]
    for m_c in corners:
        for m_p in corners:
            for length in (limits.LENGTH_MIN_M, limits.LENGTH_MAX_M):
                for g in (limits.G_MIN_MPS2, limits.G_MAX_MPS2):
                    for axis in ("pitch", "roll"):
                        plant = Plant(m_c_kg=m_c, m_p_kg=m_p, l_m=length, g_mps2=g)
                        A, B = linear_model(plant, axis)
                        assert _uncontrollable_unstable(A, B) == [], (m_c, m_p, length, g)


def test_a_non_finite_response_is_refused_by_axis_and_series() -> None:
    """The last guard before JSON: a series with an infinity names the axis, series, instant."""
    result = run_scenario(resolve(ScenarioIn(duration_s=0.5)))
    response = result.roll.response
    check_finite(response)  # a real response passes
    broken = np.array(response.f_n)
    broken[123] = np.inf
    with pytest.raises(NumericalError, match=r"f_n is not finite from t = 0.123 s") as info:
        check_finite(dataclasses.replace(response, f_n=broken))
    assert info.value.field == "roll"
