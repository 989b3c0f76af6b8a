"""Default plant: m_p and l from Table 1 and the nominal posture, m_c from the paper's 0.7 g."""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.arm.params import TABLE1, ArmParams
from kdmr_core.defaults import calibrate_cart_mass, default_plant, model1_peak_accel_g
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R
from kdmr_core.scenario import default_scenario


def test_pendulum_mass_is_links_2_to_5_plus_payload() -> None:
    assert ArmParams().pendulum_mass_kg == pytest.approx(8 + 4.8 + 8.5 + 8.5 + 6)


def test_nominal_posture_meets_its_defining_conditions() -> None:
    """End-effector 0.48 m above the base, tool level, CoM over the pivot, elbow bent."""
    arm = ArmParams()
    p = arm.nominal
    assert p.tool_m[1] == pytest.approx(0.48, abs=1e-9)
    assert p.tool_m[1] == pytest.approx(p.wrist_m[1], abs=1e-12)  # tool axis level
    assert p.com_m[0] == pytest.approx(0.0, abs=1e-9)
    # link lengths of Table 1 are respected
    assert np.linalg.norm(p.elbow_m) == pytest.approx(TABLE1[1].link_length_m)
    assert np.linalg.norm(p.wrist_m - p.elbow_m) == pytest.approx(TABLE1[2].link_length_m)
    # far from the elbow singularity (straight or folded arm: sin(theta3) = 0)
    assert abs(np.sin(p.theta3_rad)) > 0.5
    # the CoM height is the mass-weighted mean of the link midpoints, computed by hand
    masses = np.array([8, 4.8, 8.5, 8.5, 6])
    heights = np.array([p.elbow_m[1] / 2, (p.elbow_m[1] + 0.48) / 2, 0.48, 0.48, 0.48])
    assert arm.pendulum_length_m == pytest.approx(masses @ heights / masses.sum(), rel=1e-12)


def test_impossible_height_is_reported() -> None:
    with pytest.raises(ParameterError, match="ee_height_m"):
        _ = ArmParams(ee_height_m=0.9).nominal


def test_default_cart_mass_gives_the_papers_peak(plant: Plant) -> None:
    assert model1_peak_accel_g(plant) == pytest.approx(0.7, rel=1e-6)
    assert 50 < plant.m_c_kg < 200  # a platform heavier than its arm, as built


def test_calibration_agrees_with_the_analytic_jolt(plant: Plant) -> None:
    """Peak = |(B K)_11| v / g; solve that fixed point by iteration, independently of brentq."""
    m_c = 50.0
    for _ in range(50):
        p = Plant(m_c_kg=m_c, m_p_kg=plant.m_p_kg, l_m=plant.l_m)
        A, B = linear_model(p, "pitch")
        K = design_axis(p, "pitch", MODEL1_Q, MODEL1_R).K
        jolt_per_mc = abs((B @ K)[0, 0]) * m_c  # ~ |K_11|, nearly independent of m_c
        m_c = jolt_per_mc * 3.5 / (0.7 * 9.81)
    assert plant.m_c_kg == pytest.approx(m_c, rel=1e-6)
    assert calibrate_cart_mass(plant.m_p_kg, plant.l_m) == pytest.approx(m_c, rel=1e-6)


def test_default_scenario_uses_the_default_plant_and_papers_weights(plant: Plant) -> None:
    s = default_scenario()
    assert s.plant.m_c_kg == plant.m_c_kg
    assert s.pitch.R == [[3e-5, 0.0], [0.0, 1e2]]
    assert s.roll.R == [[1e-5, 0.0], [0.0, 1e-5]]
    assert default_plant() is default_plant()
