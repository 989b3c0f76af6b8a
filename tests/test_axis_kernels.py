"""The compiled axis kernels equal their numpy references bit for bit.

References: the numpy ``_response`` of :mod:`kdmr_core.simulate` on the states of its
``_states_compiled`` recursion (the compiled path before the fused pass),
:func:`kdmr_core.floor.cart_pendulum_zmp_m` and :mod:`kdmr_core.traction`'s
``longitudinal_traction`` / ``lateral_traction`` with
:func:`kdmr_core.axis_run.traction_of`'s cap. Exact equality (``np.array_equal``), not a
tolerance: the runs' results must not move by a bit.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from kdmr_core.axis_run import (
    TRACTION_RATIO_CAP,
    check_finite,
    floor_and_traction,
    floor_zmp_m,
    traction_of,
)
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import NumericalError
from kdmr_core.floor import axis_sign, floor_of
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.simulate import (
    AxisResponse,
    _states_compiled,
    _zoh,
    closed_loop,
    simulate_axis,
    time_grid,
)
from kdmr_core.simulate import _response as _numpy_response


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return (a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
            and np.array_equal(np.signbit(a), np.signbit(b)))


COMMANDS = ([(0.5, 1.5), (1.2345, -0.7), (2.0, 0.0)],  # on and between samples
            [(0.0, 2.0)],  # at t = 0
            [],  # at rest
            [(0.30001, 1.0), (0.30002, -1.0), (0.30007, 0.5), (2.9995, -2.0)])  # 3 in one


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("weights", [(MODEL1_Q, MODEL1_R), (MODEL2_Q, MODEL2_R)])
@pytest.mark.parametrize("points", COMMANDS)
def test_fused_closed_loop_equals_the_recursion_and_numpy_series(plant: Plant, axis: str,
                                                                 weights: tuple,
                                                                 points: list) -> None:
    """simulate_axis's compiled series equal the numpy ``_response`` of ``_propagate``'s
    states (the previous compiled path) exactly, and ``VelocityCommand.sample`` for v_des;
    the states stay within rounding of the Python recursion's (compiled=False)."""
    design = design_axis(plant, axis, *weights)
    command = VelocityCommand.from_breakpoints(points)
    t = time_grid(3.0, 1e-3)
    fast, finite = closed_loop(plant, axis, design, command, t)
    assert finite
    A, B = linear_model(plant, axis)
    K = design.K
    Acl, b = A - B @ K, B @ K[:, 0]
    Phi, Gamma = _zoh(Acl, b, 1e-3)
    v_des = command.sample(t)
    x = _states_compiled(Acl, b, Phi, Gamma, command, t, v_des)
    ref = _numpy_response(plant, axis, A, B, K, t, v_des, x)
    for name in ("t_s", "v_mps", "v_des_mps", "accel_mps2", "phi_rad", "phi_dot_radps", "f_n",
                 "tau_nm", "zmp_m", "zmp_norm"):
        assert _same(getattr(fast, name), getattr(ref, name)), name
        assert not getattr(fast, name).flags.writeable, name
    slow = simulate_axis(plant, axis, design, command, t, compiled=False)
    assert np.allclose(fast.v_mps, slow.v_mps, rtol=0, atol=1e-12)
    assert _same(simulate_axis(plant, axis, design, command, t).v_mps, fast.v_mps)


def test_an_overflow_is_flagged_and_named(plant: Plant) -> None:
    """A gain that blows the loop up: the pass says "maybe not finite", and the exact check
    names the series and the instant, as before."""
    design = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R)
    bad = replace(design, K=-1e6 * design.K)  # positive feedback: diverges
    command = VelocityCommand.from_breakpoints([(0.1, 1.0)])
    with np.errstate(over="ignore", invalid="ignore"):
        response, finite = closed_loop(plant, "pitch", bad, command, time_grid(6.0, 1e-3))
    assert not finite
    with pytest.raises(NumericalError, match="not finite from t = ") as info:
        check_finite(response)
    assert info.value.field == "pitch"


def _response(t: np.ndarray, tau: np.ndarray, f: np.ndarray, accel: np.ndarray,
              axis: str) -> AxisResponse:
    z = np.zeros_like(t)
    return AxisResponse(axis, t, z, z, accel, z, z, f, tau, z, z)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("heights", [(0.28, None), (0.0, None), (0.5, 0.5), (0.3, 0.05)])
def test_floor_and_traction_equal_the_numpy_functions(axis: str, heights: tuple) -> None:
    """Random motions, some pushing the floor ZMP past the front edge (the driven axle
    unloaded: ratio inf, capped) and some with f = 0 exactly where nothing is available
    (ratio 0): the compiled pass gives floor_zmp_m / half and traction_of's arrays."""
    rng = np.random.default_rng(11)
    plant = Plant(m_c_kg=93.0, m_p_kg=21.0, l_m=0.45, pivot_height_m=heights[0],
                  cart_com_height_m=heights[1], wheel_friction=0.6)
    floor = floor_of(plant)
    t = time_grid(0.5, 1e-3)
    scale = plant.total_mass_kg * plant.g_mps2 * plant.half_span_m(axis)
    tau = rng.normal(size=t.size) * scale * rng.uniform(0.1, 3.0)
    f = rng.normal(size=t.size) * 400.0
    f[::7] = 0.0
    tau[::7] = axis_sign(axis) * 2 * scale  # far past the front edge, with f = 0
    tau[3::7] = axis_sign(axis) * 2 * scale  # and with f != 0
    accel = rng.normal(size=t.size) * 5.0
    response = _response(t, tau, f, accel, axis)
    zmp_floor_norm, traction = floor_and_traction(plant, axis, floor, t, response)
    zmp = floor_zmp_m(plant, axis, floor, tau, f, accel)
    ref = traction_of(plant, axis, t, f, zmp)
    assert _same(zmp_floor_norm, zmp / plant.half_span_m(axis))
    for name in ("t_s", "normal_load_n", "required_n", "available_n", "traction_ratio"):
        assert _same(getattr(traction, name), getattr(ref, name)), name
        assert not getattr(traction, name).flags.writeable, name
    assert traction.mu == ref.mu
    if axis == "pitch":  # the edge cases really occurred
        assert (traction.available_n == 0).any()
        assert (traction.traction_ratio == TRACTION_RATIO_CAP).any()
        assert ((traction.available_n == 0) & (traction.traction_ratio == 0)).any()
