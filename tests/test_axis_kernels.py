"""The compiled axis kernels equal their numpy references bit for bit.

References: :func:`kdmr_core.simulate.simulate_axis` with ``compiled=False`` (the numpy
``_response`` from the Python recursion), :func:`kdmr_core.floor.cart_pendulum_zmp_m` and
:mod:`kdmr_core.traction`'s ``longitudinal_traction`` / ``lateral_traction`` with
:func:`kdmr_core.axis_run.traction_of`'s cap. Exact equality (``np.array_equal``), not a
tolerance: the runs' results must not move by a bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.axis_kernels import closed_loop_series
from kdmr_core.axis_run import TRACTION_RATIO_CAP, floor_and_traction, floor_zmp_m, traction_of
from kdmr_core.command import VelocityCommand
from kdmr_core.floor import axis_sign, floor_of
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model, zmp_m
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.simulate import AxisResponse, simulate_axis, time_grid
from kdmr_core.simulate import _response as _numpy_response


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return (a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
            and np.array_equal(np.signbit(a), np.signbit(b)))


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("weights", [(MODEL1_Q, MODEL1_R), (MODEL2_Q, MODEL2_R)])
def test_compiled_closed_loop_equals_the_numpy_reference(plant: Plant, axis: str,
                                                         weights: tuple) -> None:
    """simulate_axis's compiled series equal the numpy ``_response`` of the same states
    exactly (breakpoints on and between samples, so both the plain and the split steps run),
    and the states themselves stay within rounding of the Python recursion's."""
    design = design_axis(plant, axis, *weights)
    command = VelocityCommand.from_breakpoints([(0.5, 1.5), (1.2345, -0.7), (2.0, 0.0)])
    t = time_grid(3.0, 1e-3)
    fast = simulate_axis(plant, axis, design, command, t)
    A, B = linear_model(plant, axis)
    x = np.stack([fast.v_mps, fast.phi_rad, fast.phi_dot_radps], axis=1)
    ref = _numpy_response(plant, axis, A, B, design.K, t, command.sample(t), x)
    for name in ("t_s", "v_mps", "v_des_mps", "accel_mps2", "phi_rad", "phi_dot_radps", "f_n",
                 "tau_nm", "zmp_m", "zmp_norm"):
        assert _same(getattr(fast, name), getattr(ref, name)), name
        assert not getattr(fast, name).flags.writeable, name
    slow = simulate_axis(plant, axis, design, command, t, compiled=False)
    assert np.allclose(fast.v_mps, slow.v_mps, rtol=0, atol=1e-12)


def test_closed_loop_series_on_random_states(plant: Plant) -> None:
    """Random states and gains: the kernel's u, a and ZMP are numpy's expressions exactly."""
    rng = np.random.default_rng(3)
    A, B = linear_model(plant, "pitch")
    for _ in range(5):
        x = rng.normal(size=(257, 3)) * rng.uniform(1e-3, 1e3, size=3)
        v_des = rng.normal(size=257)
        K = rng.normal(size=(2, 3)) * 10 ** rng.uniform(-3, 4, size=(2, 3))
        v, phi, phi_dot, f, tau, accel, zmp, zmp_norm = closed_loop_series(
            x, v_des, K, A, B, axis_sign("pitch"), plant.total_mass_kg * plant.g_mps2,
            plant.half_span_pitch_m)
        f_ref = K[0, 0] * (v_des - x[:, 0]) - K[0, 1] * x[:, 1] - K[0, 2] * x[:, 2]
        tau_ref = K[1, 0] * (v_des - x[:, 0]) - K[1, 1] * x[:, 1] - K[1, 2] * x[:, 2]
        accel_ref = (A[0, 0] * x[:, 0] + A[0, 1] * x[:, 1] + A[0, 2] * x[:, 2]
                     + B[0, 0] * f_ref + B[0, 1] * tau_ref)
        zmp_ref = zmp_m(plant, "pitch", tau_ref)
        for got, want in ((v, x[:, 0]), (phi, x[:, 1]), (phi_dot, x[:, 2]), (f, f_ref),
                          (tau, tau_ref), (accel, accel_ref), (zmp, zmp_ref),
                          (zmp_norm, zmp_ref / plant.half_span_pitch_m)):
            assert _same(got, want)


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
