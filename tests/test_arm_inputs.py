"""The arm's inputs made in one compiled pass equal the numpy reference bit for bit.

Reference: :func:`kdmr_core.arm.trajectory.arm_inputs` with ``compiled=False``
(:func:`~kdmr_core.arm.trajectory.pendulum_motion` and
:func:`~kdmr_core.arm.trajectory.desired_trajectory` in numpy). Exact equality, signs of
zeros included: the arm loop must see the same inputs to the last bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.arm.run import arm_of
from kdmr_core.arm.trajectory import arm_inputs
from kdmr_core.pendulum_equivalent import axis_plant
from kdmr_core.run import run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.simulate import AxisResponse


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return (a.shape == b.shape and np.array_equal(a, b)
            and np.array_equal(np.signbit(a), np.signbit(b)))


def _check(inputs_fast, inputs_ref) -> None:  # noqa: ANN001
    for name in ("a_base_mps2", "x_d_m", "x_d_dot_mps", "x_d_ddot_mps2", "theta0_rad"):
        assert _same(getattr(inputs_fast, name), getattr(inputs_ref, name)), name
    assert inputs_fast.dt_s == inputs_ref.dt_s


@pytest.mark.parametrize("fields", [{}, {"plant": {"pendulum": "inertia_equivalent"}},
                                    {"preset": "paper-fig6", "arm": {"payload_kg": 9.0}}])
def test_compiled_inputs_equal_numpy_on_runs(fields: dict) -> None:
    """The inputs of real runs (the point mass, the inertia-equivalent pendulum whose two
    axes have different plants, a payload and the Fig. 6 commands)."""
    scenario = resolve(ScenarioIn.model_validate(fields))
    run = run_scenario(scenario)
    arm = arm_of(scenario.arm.arm_params)
    plants = tuple(axis_plant(scenario.plant, a, scenario.arm.arm_params)
                   for a in ("pitch", "roll"))
    args = (arm.model, arm.nominal, plants, run.pitch.response, run.roll.response, 1e-3)
    _check(arm_inputs(*args), arm_inputs(*args, compiled=False))


def test_compiled_inputs_equal_numpy_on_random_motion(plant) -> None:  # noqa: ANN001
    """Random axis motions with exact zeros (the +0.0 offsets of the derivatives) and large
    values: every element as numpy computes it."""
    rng = np.random.default_rng(5)
    arm = arm_of()
    n = 999
    t = np.arange(n) * 1e-3

    def response(axis: str) -> AxisResponse:
        s = [rng.normal(size=n) * 10 ** rng.uniform(-3, 3) for _ in range(10)]
        for a in s:
            a[::5] = 0.0
            a[1::5] = -0.0
        return AxisResponse(axis, t, *s)

    args = (arm.model, arm.nominal, plant, response("pitch"), response("roll"), 1e-3)
    _check(arm_inputs(*args), arm_inputs(*args, compiled=False))
