"""Wheel traction (kdmr_core.traction): load split, required over available, slip time."""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.axis_loop import simulate_axis_loop
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.floor import FloorGeometry
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant
from kdmr_core.presets import MODEL1_Q, MODEL1_R
from kdmr_core.simulate import time_grid
from kdmr_core.traction import axle_loads_n, lateral_traction, longitudinal_traction


def test_axle_loads_match_the_hand_calculation() -> None:
    """N = 1000 N, p = +0.05 m on a 0.3 m base: N_r = 1000 (0.15 - 0.05) / 0.3 = 333.3 N,
    N_f = 666.7 N; they add up to N and their moment about the pivot's projection is N p.
    """
    rear, front = axle_loads_n(0.05, 1000.0)
    assert float(rear) == pytest.approx(1000.0 / 3.0, rel=1e-12)
    assert float(front) == pytest.approx(2000.0 / 3.0, rel=1e-12)
    assert float(rear + front) == pytest.approx(1000.0)
    assert float(-0.15 * rear + 0.15 * front) == pytest.approx(1000.0 * 0.05)
    rear0, front0 = axle_loads_n(0.0, 1264.0)
    assert float(rear0) == float(front0) == pytest.approx(632.0)  # centred: even split
    rear_edge, _ = axle_loads_n(-0.15, 1264.0)
    assert float(rear_edge) == pytest.approx(1264.0)  # on the rear edge: all on the rear


def test_traction_ratio_matches_the_hand_calculation() -> None:
    """f = 200 N, mu = 0.8: at p = 0.05 m available 0.8 x 333.3 = 266.7 N, ratio 0.75; at
    p = 0.10 m available 133.3 N, ratio 1.5 (slipping); at p = 0.15 m (front edge) nothing
    is available: ratio inf.
    """
    t = np.array([0.0, 0.1, 0.2])
    r = longitudinal_traction(t, np.array([200.0, -200.0, 200.0]), np.array([0.05, 0.10, 0.15]),
                              1000.0, mu=0.8)
    np.testing.assert_allclose(r.available_n, [800.0 / 3.0, 400.0 / 3.0, 0.0], atol=1e-9)
    assert r.traction_ratio[0] == pytest.approx(0.75)
    assert r.traction_ratio[1] == pytest.approx(1.5)
    assert r.traction_ratio[2] == np.inf
    assert r.required_n[1] == 200.0  # the magnitude: braking needs friction too
    assert r.slip and r.slip_start_s == pytest.approx(0.1)
    assert r.traction_ratio_peak == np.inf


def test_slip_time_counts_the_intervals_that_start_slipping() -> None:
    """Left-endpoint count: samples 3, 4, 5 slip on a 0.1 s grid -> 0.3 s; a slipping last
    sample starts no interval and adds nothing.
    """
    t = np.arange(11) * 0.1
    f = np.full(11, 100.0)
    f[3:6] = 900.0
    f[10] = 900.0
    r = longitudinal_traction(t, f, np.zeros(11), 1264.0, mu=0.8)  # available 505.6 N
    assert r.slip_time_s == pytest.approx(0.3)
    assert r.slip_start_s == pytest.approx(0.3)
    assert r.traction_ratio_peak == pytest.approx(900.0 / 505.6)
    quiet = longitudinal_traction(t, np.full(11, 100.0), np.zeros(11), 1264.0, mu=0.8)
    assert not quiet.slip and quiet.slip_time_s == 0.0 and quiet.slip_start_s is None


def test_unloaded_driven_axle_without_force_is_not_slipping() -> None:
    r = longitudinal_traction(np.array([0.0, 1.0]), np.zeros(2), np.array([0.2, 0.2]), 1000.0)
    assert np.array_equal(r.traction_ratio, [0.0, 0.0])
    assert r.normal_load_n[0] < 0  # the ZMP is past the casters: the load is reported as is


def test_lateral_traction_uses_all_four_wheels() -> None:
    """|f_y| / (mu N): 400 N against 0.8 x 1000 N is 0.5 whatever the ZMP."""
    r = lateral_traction(np.array([0.0, 0.5]), np.array([400.0, -1000.0]), 1000.0, mu=0.8)
    np.testing.assert_allclose(r.traction_ratio, [0.5, 1.25])
    assert r.slip_time_s == pytest.approx(0.0) and r.slip_start_s == pytest.approx(0.5)


def test_model1_reverse_jolt_asks_more_than_the_rear_wheels_can_give(plant: Plant) -> None:
    """Fig. 5 left at the step: f = K_11 v_des backward while the ZMP moves forward.

    Hand calculation at t = 1 s: N_r = M g (0.15 - p) / 0.3 with p from the floor ZMP at the
    step (x = 0: p = (-tau - h_c (f - tau / l) - h_p tau / l) / (M g)); ratio |f| / (mu N_r).
    """
    design = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R)
    floor = FloorGeometry(0.28, 0.13)
    t = time_grid(3.0, 1e-3)
    r = simulate_axis_loop(plant, "pitch", design.K, VelocityCommand.from_breakpoints(
        [[1.0, 3.5]]), t, floor=floor)
    trac = longitudinal_traction(t, r.f_n, r.zmp_floor_m, r.vertical_force_n, mu=0.8)
    f, tau = design.K[0, 0] * 3.5, design.K[1, 0] * 3.5
    mg = plant.total_mass_kg * plant.g_mps2
    p = (-tau - 0.13 * (f - tau / plant.l_m) - 0.28 * tau / plant.l_m) / mg
    expected = abs(f) / (0.8 * mg * (0.15 - p) / 0.3)
    assert trac.traction_ratio[1000] == pytest.approx(expected, rel=1e-9)
    assert trac.traction_ratio_peak == pytest.approx(expected, rel=1e-9)  # the jolt is the peak
    assert expected > 2.0 and trac.slip
    assert 0.0 < trac.slip_time_s < 0.2  # a short slip at the jolt, not the whole push


@pytest.mark.parametrize("mu", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_friction_is_named(mu: float) -> None:
    with pytest.raises(ParameterError, match="wheel_friction"):
        lateral_traction(np.zeros(2), np.zeros(2), 1000.0, mu=mu)


def test_axle_order_is_checked() -> None:
    with pytest.raises(ParameterError, match="rear_x_m"):
        axle_loads_n(0.0, 1000.0, rear_x_m=0.2, front_x_m=0.1)
