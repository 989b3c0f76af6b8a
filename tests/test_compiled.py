"""The compiled paths equal the readable numpy reference paths to 1e-9."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kdmr_core.arm.kernel_loop import simulate_compiled
from kdmr_core.arm.loop import simulate_reference
from kdmr_core.arm.run import arm_of
from kdmr_core.arm.settings import ArmScenario
from kdmr_core.arm.trajectory import arm_inputs
from kdmr_core.command import VelocityCommand
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant
from kdmr_core.presets import MODEL2_Q, MODEL2_R
from kdmr_core.run import arm_model, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.simulate import simulate_axis, time_grid

FIELDS = ("theta_rad", "theta_dot_radps", "tau_nm", "voltage_v", "x_m", "zmp_m")


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_linear_recursion_compiled_equals_reference(plant: Plant, axis: str) -> None:
    """Off-grid breakpoints, two in one sample, a step on a sample instant."""
    design = design_axis(plant, axis, MODEL2_Q, MODEL2_R)
    command = VelocityCommand.from_breakpoints(
        [[0.2345, 1.0], [0.2349, 2.0], [1.0, -0.5], [1.7777, 0.3]])
    t = time_grid(2.5, 0.01)
    a = simulate_axis(plant, axis, design, command, t)
    b = simulate_axis(plant, axis, design, command, t, compiled=False)
    for name in ("v_mps", "phi_rad", "phi_dot_radps", "accel_mps2", "tau_nm", "zmp_norm"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9)


CASES = {
    "matched": ArmScenario(),
    "mismatch": ArmScenario(mismatch_m=0.7, mismatch_v=1.3, mismatch_g=0.9, mismatch_drive=0.8),
    "saturated": ArmScenario(supply_v=6.0, saturate=True),
}


@pytest.mark.parametrize("case,stride,hold", [(c, 2, 1) for c in sorted(CASES)]
                         + [("matched", 1, 4)])
def test_arm_loop_compiled_equals_reference(case: str, stride: int, hold: int) -> None:
    """0.4 s of the default scenario around its first step (base and arm moving)."""
    scenario = resolve(ScenarioIn(duration_s=1.4,
                                  pitch={"v_des": [[1.0, 3.5]]}, roll={"v_des": [[1.0, 1.0]]}))
    result = run_scenario(scenario)
    params = CASES[case]
    inputs = arm_inputs(arm_model(), arm_of().nominal, scenario.plant, result.pitch.response,
                        result.roll.response, params.control_dt_s)
    window = slice(1000, 1401)
    inputs = dataclasses.replace(
        inputs, a_base_mps2=inputs.a_base_mps2[window], x_d_m=inputs.x_d_m[window],
        x_d_dot_mps=inputs.x_d_dot_mps[window], x_d_ddot_mps2=inputs.x_d_ddot_mps2[window])
    fast = simulate_compiled(arm_model(), params, 9.81, 93.05, inputs, stride, hold)
    slow = simulate_reference(arm_model(), params, 9.81, 93.05, inputs, stride, hold)
    assert fast.status == slow.status == 0
    assert np.abs(fast.x_m - inputs.x_d_m[::stride].T).max() > 1e-6  # the arm really worked
    for name in FIELDS:
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=0, atol=1e-9)
    assert fast.peak_demand_v == pytest.approx(slow.peak_demand_v, abs=1e-9)
    assert fast.over_limit_step == slow.over_limit_step
    if case == "saturated":
        assert fast.over_limit_step >= 0


def test_whole_run_compiled_equals_reference() -> None:
    scenario = resolve(ScenarioIn(duration_s=0.3, pitch={"v_des": [[0.1, 2.0]]},
                                  roll={"v_des": [[0.05, -1.0]]}))
    fast = run_scenario(scenario).series()
    slow = run_scenario(scenario, compiled=False).series()
    assert fast.keys() == slow.keys()
    for name in fast:
        np.testing.assert_allclose(fast[name], slow[name], rtol=0, atol=1e-9, err_msg=name)


def test_a_fresh_process_loads_the_kernels_from_the_cache() -> None:
    """cache=True: once compiled (here, by this process), a new process does not recompile."""
    import json
    import subprocess
    import sys

    run_scenario(resolve(ScenarioIn()))  # compiled and cached by now
    code = (
        "import json\n"
        "from kdmr_core.run import run_scenario\n"
        "from kdmr_core.scenario import ScenarioIn, resolve\n"
        "from kdmr_core import axis_kernels, step_kernel\n"
        "from kdmr_core.arm import kernel_inputs, kernel_loop\n"
        "run_scenario(resolve(ScenarioIn()))\n"
        "print(json.dumps({f.__name__: [sum(f.stats.cache_hits.values()),\n"
        "                               sum(f.stats.cache_misses.values())]\n"
        "                  for f in (kernel_loop.simulate, axis_kernels._closed_loop,\n"
        "                            axis_kernels._floor_traction, step_kernel._metrics,\n"
        "                            step_kernel._info, kernel_inputs._inputs)}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    for name, (hits, misses) in stats.items():  # every kernel a default run calls
        assert hits >= 1 and misses == 0, (name, hits, misses)
