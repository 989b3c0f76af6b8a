"""The inertia-equivalent pendulum (kdmr_core.pendulum_equivalent) against independent figures."""

from __future__ import annotations

import numpy as np
import pytest

from kdmr_core.defaults import calibrate_cart_mass
from kdmr_core.errors import ParameterError
from kdmr_core.lqr import design_axis
from kdmr_core.pendulum_equivalent import equivalent_plant, pivot_inertia, point_mass_plant
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import MODEL1_Q, MODEL1_R
from kdmr_core.run import arm_model, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve

MODEL = arm_model()
Q_NOM = np.asarray(MODEL.theta_nominal_rad)


def test_pitch_inertia_is_the_mass_matrix_entry_of_joint_2() -> None:
    """M(theta)[1, 1] is the inertia of everything joint 2 carries about its axis (y through
    S) with the other joints locked: links 2..5 and the payload, which is J_pitch."""
    for q in (Q_NOM, np.array([0.0, 0.3, -1.2, 0.5, 0.0])):
        J = pivot_inertia(MODEL, "pitch", q).inertia_kgm2
        assert J == pytest.approx(MODEL.mass_matrix(q)[1, 1], rel=1e-12)


def test_roll_inertia_is_joint_1s_mass_matrix_entry_less_link_1() -> None:
    """M[0, 0] is the inertia about the roll axis (x through S) of links 1..5 and the payload;
    link 1 lies on that axis, so it adds only its own I_1 (Table 1: 0.02 kg m^2)."""
    J = pivot_inertia(MODEL, "roll").inertia_kgm2
    assert J == pytest.approx(MODEL.mass_matrix(Q_NOM)[0, 0] - 0.02, rel=1e-12)


@pytest.mark.parametrize("axis,joint", [("pitch", 1), ("roll", 0)])
def test_first_moment_is_the_gravity_stiffness(axis: str, joint: int) -> None:
    """Turning the arm rigidly by theta about the axis through S: U = g sum m z(theta) and
    d^2U/dtheta^2 = -g m l at the nominal posture (CoM above S), by central differences."""
    g, h = 9.81, 1e-4
    step = np.zeros(5)
    step[joint] = h
    U = [MODEL.potential_energy(Q_NOM + k * step, g) for k in (-1, 0, 1)]
    curvature = (U[0] - 2 * U[1] + U[2]) / h**2
    inertia = pivot_inertia(MODEL, axis)
    assert inertia.first_moment_kgm == pytest.approx(-curvature / g, rel=1e-6)
    assert inertia.mass_kg == pytest.approx(35.8)
    assert inertia.com_height_m == pytest.approx(MODEL.com(Q_NOM)[2], rel=1e-12)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_equivalent_plant_is_the_rigid_arm_on_the_cart(plant: Plant, axis: str) -> None:
    """A rigid body (m, m l, J) pivoting on the cart, linearized (pitch form):
    (m_c + m) v' + m l phi'' = f,  m l v' + J phi'' - m g l phi = tau.
    Its A, B equal linear_model of the equivalent plant; the total mass is kept."""
    inertia = pivot_inertia(MODEL, axis)
    eq = equivalent_plant(plant, inertia)
    assert eq.total_mass_kg == pytest.approx(plant.total_mass_kg, rel=1e-14)
    ml, J, g = inertia.first_moment_kgm, inertia.inertia_kgm2, plant.g_mps2
    M = np.array([[plant.m_c_kg + inertia.mass_kg, ml], [ml, J]])
    Minv = np.linalg.inv(M)
    A = np.zeros((3, 3))
    A[1, 2] = 1.0
    A[[0, 2], 1] = Minv @ np.array([0.0, g * ml])
    B = np.zeros((3, 2))
    B[[0, 2], :] = Minv
    if axis == "roll":  # the sign flips of kdmr_core.plant
        T, P = np.diag([1.0, -1.0, -1.0]), np.diag([1.0, -1.0])
        A, B = T @ A @ T, T @ B @ P
    A_eq, B_eq = linear_model(eq, axis)
    np.testing.assert_allclose(A_eq, A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B_eq, B, rtol=1e-12, atol=1e-12)
    point = point_mass_plant(plant, inertia)
    assert point.l_m == pytest.approx(plant.l_m, rel=1e-12)  # the default is the point mass
    assert eq.l_m > point.l_m and eq.m_p_kg < point.m_p_kg  # J > m l^2: longer and lighter


@pytest.mark.parametrize("preset,axis,key", [("paper-fig5-left", "pitch", "x"),
                                             ("paper-fig5-right", "roll", "y")])
def test_equivalent_pendulum_brings_the_linear_zmp_closer_to_the_whole_system(
        plant: Plant, preset: str, axis: str, key: str) -> None:
    """On the Fig. 5 scenarios, with the arm in the loop: the peak |whole-system - linear|
    ZMP is smaller with the inertia-equivalent pendulum than with the point mass."""
    eq = equivalent_plant(plant, pivot_inertia(MODEL, axis))
    name = f"zmp_linear_diff_peak_{key}_norm"
    point = getattr(run_scenario(resolve(ScenarioIn(preset=preset))).arm.metrics, name)
    override = {"m_c_kg": eq.m_c_kg, "m_p_kg": eq.m_p_kg, "l_m": eq.l_m}
    equivalent = getattr(run_scenario(resolve(ScenarioIn(preset=preset, plant=override)))
                         .arm.metrics, name)
    assert equivalent < 0.8 * point


def test_calibration_is_a_statement_about_the_models_cart(plant: Plant) -> None:
    """The 0.7 g jolt is (B K)_11 v_des, set by the cart of the model. With the equivalent the
    cart grows by m - m_eq and the jolt falls; calibrating the equivalent's cart gives back
    ~93.05 kg, so the platform itself (+ link 1) is 93.05 - (m - m_eq) kg."""
    inertia = pivot_inertia(MODEL, "pitch")
    eq = equivalent_plant(plant, inertia)
    A, B = linear_model(eq, "pitch")
    jolt_g = abs((B @ design_axis(eq, "pitch", MODEL1_Q, MODEL1_R).K)[0, 0]) * 3.5 / 9.81
    assert jolt_g < 0.7 * plant.m_c_kg / eq.m_c_kg * 1.01
    assert jolt_g < 0.67
    recalibrated = calibrate_cart_mass(inertia.equivalent_mass_kg,
                                       inertia.equivalent_length_m)
    assert recalibrated == pytest.approx(plant.m_c_kg, rel=1e-4)


def test_equivalent_needs_the_arms_mass(plant: Plant) -> None:
    other = Plant(m_c_kg=plant.m_c_kg, m_p_kg=40.0, l_m=plant.l_m)
    with pytest.raises(ParameterError, match="m_p_kg"):
        equivalent_plant(other, pivot_inertia(MODEL, "pitch"))
    with pytest.raises(ParameterError, match="axis"):
        pivot_inertia(MODEL, "yaw")  # type: ignore[arg-type]
