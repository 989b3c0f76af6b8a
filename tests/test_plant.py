"""The linear models are the linearization of the nonlinear Lagrangian model; ZMP of eq. (3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kdmr_core.errors import ParameterError
from kdmr_core.plant import Plant, linear_model, nonlinear_derivative, zmp_m, zmp_normalized


def numeric_jacobians(plant: Plant, axis: str, h: float = 1e-6) -> tuple[np.ndarray, ...]:
    """Central differences of the nonlinear model about x = 0, u = 0."""
    A = np.zeros((3, 3))
    B = np.zeros((3, 2))
    for i in range(3):
        dx = np.zeros(3)
        dx[i] = h
        A[:, i] = (nonlinear_derivative(plant, axis, dx, np.zeros(2))
                   - nonlinear_derivative(plant, axis, -dx, np.zeros(2))) / (2 * h)
    for i in range(2):
        du = np.zeros(2)
        du[i] = h
        B[:, i] = (nonlinear_derivative(plant, axis, np.zeros(3), du)
                   - nonlinear_derivative(plant, axis, np.zeros(3), -du)) / (2 * h)
    return A, B


@pytest.mark.parametrize("axis", ["pitch", "roll"])
@pytest.mark.parametrize("params", [(93.0, 35.8, 0.39), (20.0, 60.0, 1.2), (5.0, 1.0, 0.1)])
def test_linear_model_is_linearization_of_nonlinear(axis: str, params: tuple) -> None:
    """A, B equal a finite-difference linearization of the nonlinear equations."""
    plant = Plant(**dict(zip(("m_c_kg", "m_p_kg", "l_m"), params, strict=True)))
    A, B = linear_model(plant, axis)
    A_fd, B_fd = numeric_jacobians(plant, axis)
    np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-9)


def test_pitch_matrices_match_eq1_with_mc_for_mt(plant: Plant) -> None:
    """Eq. (1) term by term, reading the printed (m_p + m_t) as (m_p + m_c)."""
    mc, mp, ln, g = plant.m_c_kg, plant.m_p_kg, plant.l_m, plant.g_mps2
    A, B = linear_model(plant, "pitch")
    assert A[0, 1] == pytest.approx(-mp * g / mc)
    assert A[2, 1] == pytest.approx((mp + mc) * g / (mc * ln))
    assert B[0].tolist() == pytest.approx([1 / mc, -1 / (mc * ln)])
    assert B[2].tolist() == pytest.approx([-1 / (mc * ln), (mp + mc) / (mp * mc * ln**2)])


def energy(plant: Plant, x: np.ndarray, position: float) -> float:
    """T + V of the cart + point-mass pendulum (pitch convention), from first principles."""
    v, phi, w = x
    vx_bob = v + plant.l_m * np.cos(phi) * w
    vz_bob = -plant.l_m * np.sin(phi) * w
    kinetic = 0.5 * plant.m_c_kg * v**2 + 0.5 * plant.m_p_kg * (vx_bob**2 + vz_bob**2)
    return float(kinetic + plant.m_p_kg * plant.g_mps2 * plant.l_m * np.cos(phi))


def test_unforced_nonlinear_model_conserves_energy() -> None:
    """With f = tau = 0 the nonlinear pendulum falls through large angles at constant energy."""
    plant = Plant(m_c_kg=10.0, m_p_kg=5.0, l_m=0.5)
    x0 = np.array([0.3, 0.2, 0.0])

    def rhs(_: float, y: np.ndarray) -> np.ndarray:
        return nonlinear_derivative(plant, "pitch", y, np.zeros(2))

    sol = solve_ivp(rhs, (0, 3), x0, rtol=1e-11, atol=1e-12, dense_output=True)
    energies = [energy(plant, sol.sol(t), 0) for t in np.linspace(0, 3, 50)]
    assert np.ptp(energies) < 1e-7 * abs(energies[0])
    assert np.max(np.abs(sol.y[1])) > 2.0  # it really fell over, so the large-angle terms acted


def test_unforced_model_conserves_horizontal_momentum() -> None:
    """No horizontal force: (m_c + m_p) v + m_p l cos(phi) phi_dot stays constant."""
    plant = Plant(m_c_kg=10.0, m_p_kg=5.0, l_m=0.5)
    sol = solve_ivp(lambda _t, y: nonlinear_derivative(plant, "roll", y, np.zeros(2)),
                    (0, 2), [0.1, -0.3, 0.5], rtol=1e-11, atol=1e-12)
    v, phi, w = sol.y
    # roll convention: the bob sits at y - l sin(phi_x), so its velocity is v - l cos(phi) w
    momentum = plant.total_mass_kg * v - plant.m_p_kg * plant.l_m * np.cos(phi) * w
    assert np.ptp(momentum) < 1e-8


@pytest.mark.parametrize("axis,sign", [("pitch", -1.0), ("roll", 1.0)])
def test_zmp_matches_moment_balance_of_the_nonlinear_model(plant: Plant, axis: str,
                                                          sign: float) -> None:
    """At the upright state, eq. (3) equals the ZMP from the bodies' accelerations.

    ZMP = sum m (y (z'' + g) - z y'') / sum m (z'' + g), cart at height 0, bob at
    (l sin, l cos) in pitch and (-l sin, l cos) in roll, relative to the cart.
    """
    tau = 37.0
    f = -12.0
    x = np.zeros(3)
    v_dot, _, phi_ddot = nonlinear_derivative(plant, axis, x, np.array([f, tau]))
    lateral_sign = 1.0 if axis == "pitch" else -1.0
    bob_acc = v_dot + lateral_sign * plant.l_m * phi_ddot  # bob horizontal acceleration at phi=0
    g = plant.g_mps2
    zmp_rel = (plant.m_p_kg * (0.0 * g - plant.l_m * bob_acc)) / (plant.total_mass_kg * g)
    # the ZMP relative to the pivot includes the cart's own acceleration term (at z = 0: none)
    assert float(zmp_m(plant, axis, tau)) == pytest.approx(zmp_rel, rel=1e-12)
    assert float(zmp_m(plant, axis, tau)) == pytest.approx(sign * tau / (plant.total_mass_kg * g))


def test_zmp_normalized_by_half_spans(plant: Plant) -> None:
    """0.15 m front-rear, 0.25 m left-right half spans."""
    tau = plant.total_mass_kg * plant.g_mps2 * 0.075
    assert float(zmp_normalized(plant, "pitch", tau)) == pytest.approx(-0.5)
    assert float(zmp_normalized(plant, "roll", tau)) == pytest.approx(0.3)


@pytest.mark.parametrize("field", ["m_c_kg", "m_p_kg", "l_m", "g_mps2"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_plant_rejects_nonpositive_or_nonfinite(field: str, value: float) -> None:
    kwargs = {"m_c_kg": 1.0, "m_p_kg": 1.0, "l_m": 1.0, "g_mps2": 9.81, field: value}
    with pytest.raises(ParameterError, match=field):
        Plant(**kwargs)
