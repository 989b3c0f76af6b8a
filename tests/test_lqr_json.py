"""A run's design bodies kept by value (``server.bodies.lqr_json``) equal the body built anew.

Reference: ``lqr_body(...).model_dump(mode="json")`` of the same axis, design, plant and
axis settings (what every run stored before the bodies were kept), compared with ``==`` on
the JSON data; the settings the body depends on (Q, R, the control rate, the settling band)
each give their own body.
"""

from __future__ import annotations

import pytest

from kdmr_core.plant import AXES
from kdmr_core.run import RunResult, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from server import bodies


def run(**axis: object) -> RunResult:
    return run_scenario(resolve(ScenarioIn.model_validate(
        {"duration_s": 0.5, "pitch": axis} if axis else {"duration_s": 0.5})))


def direct(result: RunResult, axis: str) -> dict:
    a = result.axis(axis)
    return bodies.lqr_body(axis, a.design, a.plant,
                           getattr(result.scenario, axis)).model_dump(mode="json")


def kept(result: RunResult, axis: str) -> dict:
    a = result.axis(axis)
    return bodies.lqr_json(axis, a.design, a.plant, getattr(result.scenario, axis))


@pytest.mark.parametrize("change", [{}, {"Q": [[50.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]},
                                    {"R": [[1e-4, 0], [0, 1e-2]]}, {"control_rate_hz": 200.0},
                                    {"settling_band": 0.05},
                                    {"controller": "discrete", "control_rate_hz": 250.0}])
def test_kept_bodies_equal_the_body_built_anew(change: dict) -> None:
    result = run(**change)
    for axis in AXES:
        first, again = kept(result, axis), kept(result, axis)
        assert first == direct(result, axis) == again
        first["K"] = "changed by a caller"  # a copy: the next caller is not affected
        assert kept(result, axis) == direct(result, axis)


def test_settings_a_body_depends_on_each_give_their_own() -> None:
    base = kept(run(), "pitch")
    for change in ({"R": [[1e-4, 0], [0, 1e-2]]}, {"control_rate_hz": 200.0},
                   {"settling_band": 0.05}):
        other = run(**change)
        assert kept(other, "pitch") == direct(other, "pitch") != base
    assert kept(run(v_des=[[0.5, 2.0]]), "pitch") == base  # the command is not in a body
