"""The compiled axis loop (kdmr_core.axis_loop) against exact and reference solutions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bang_phase import bang_phase
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from kdmr_core.axis_loop import nonlinear_zmp_deviation, rhs, simulate_axis_loop
from kdmr_core.command import VelocityCommand
from kdmr_core.errors import ParameterError
from kdmr_core.floor import FloorGeometry
from kdmr_core.lqr import design_axis
from kdmr_core.plant import Plant, linear_model, nonlinear_derivative
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.simulate import simulate_axis, time_grid

FLOOR = FloorGeometry(0.28, 0.13)
STATES = ("v_mps", "phi_rad", "phi_dot_radps")


def gains(plant: Plant, axis: str, model: int) -> np.ndarray:
    Q, R = (MODEL1_Q, MODEL1_R) if model == 1 else (MODEL2_Q, MODEL2_R)
    return np.asarray(design_axis(plant, axis, Q, R).K)


def reference(plant: Plant, axis: str, K: np.ndarray, command: VelocityCommand,
              t: np.ndarray, f_max: float = math.inf, tau_max: float = math.inf,
              nonlinear: bool = False) -> np.ndarray:
    """States on ``t`` from scipy's DOP853 (rtol = atol = 1e-12) with the same clipped
    feedback, integrated piece by piece between the command's breakpoints."""
    A, B = linear_model(plant, axis)
    lo, hi = np.array([-f_max, -tau_max]), np.array([f_max, tau_max])

    def f(_t: float, x: np.ndarray, vd: float) -> np.ndarray:
        u = np.clip(K @ (np.array([vd, 0.0, 0.0]) - x), lo, hi)
        return nonlinear_derivative(plant, axis, x, u) if nonlinear else A @ x + B @ u

    edges = [0.0, *[b for b in command.times_s if 0.0 < b < t[-1]], float(t[-1])]
    values = command.sample(np.array(edges[:-1]))
    x, out = np.zeros(3), np.zeros((len(t), 3))
    for a, b, vd in zip(edges[:-1], edges[1:], values, strict=True):
        sol = solve_ivp(f, (a, b), x, method="DOP853", rtol=1e-12, atol=1e-12, args=(vd,),
                        dense_output=True)
        inside = (t > a) & (t <= b)
        out[inside] = sol.sol(t[inside]).T
        x = sol.y[:, -1]
    return out


def states(r) -> np.ndarray:  # noqa: ANN001
    return np.stack([getattr(r, name) for name in STATES], 1)


@pytest.mark.parametrize("axis,model", [("pitch", 1), ("pitch", 2), ("roll", 1), ("roll", 2)])
def test_unsaturated_linear_loop_equals_the_exact_zoh_recursion(plant: Plant, axis: str,
                                                               model: int) -> None:
    """No limits, continuous feedback: simulate_axis (matrix exponential) within 1e-9 of the
    peak, breakpoints on and off the grid; ZMP and inputs too."""
    K = gains(plant, axis, model)
    command = VelocityCommand.from_breakpoints([[0.2345, 1.0], [1.0, 2.5], [2.71828, -0.5]])
    t = time_grid(4.0, 1e-3)
    exact = simulate_axis(plant, axis, design_axis(plant, axis, *(
        (MODEL1_Q, MODEL1_R) if model == 1 else (MODEL2_Q, MODEL2_R))), command, t)
    loop = simulate_axis_loop(plant, axis, K, command, t)
    assert loop.status == "ok" and loop.saturated_time_s == (0.0, 0.0)
    for name in (*STATES, "accel_mps2", "f_n", "tau_nm", "zmp_m"):
        ref = getattr(exact, name)
        np.testing.assert_allclose(getattr(loop, name), ref, rtol=0,
                                   atol=1e-9 * np.abs(ref).max(), err_msg=name)
    assert np.array_equal(loop.v_des_mps, exact.v_des_mps)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_kernel_right_hand_side_is_the_plants(plant: Plant, axis: str) -> None:
    """The compiled rhs equals plant.nonlinear_derivative (nonlinear) and A x + B u (linear)."""
    A, B = linear_model(plant, axis)
    s = 1.0 if axis == "pitch" else -1.0
    rng = np.random.default_rng(3)
    for _ in range(100):
        x = rng.uniform([-3, -1.4, -5], [3, 1.4, 5])
        u = rng.uniform([-900, -250], [900, 250])
        args = (A, B, True, s, plant.m_c_kg, plant.m_p_kg, plant.l_m, plant.g_mps2)
        np.testing.assert_allclose(rhs(*x, *u, *args), nonlinear_derivative(plant, axis, x, u),
                                   rtol=1e-12, atol=1e-12)
        args = (A, B, False, *args[3:])
        np.testing.assert_allclose(rhs(*x, *u, *args), A @ x + B @ u, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("axis,v,f_max,tau_max", [("pitch", 3.5, 600.0, 150.0),
                                                   ("roll", -2.0, 400.0, 100.0)])
def test_saturated_nonlinear_loop_matches_dop853(plant: Plant, axis: str, v: float,
                                                 f_max: float, tau_max: float) -> None:
    """Model 2 with both inputs clipped on the nonlinear plant (up to 60 deg).

    At the default step (1 ms) RK4 is within 2e-5 of each state's peak (the clip's kinks
    cost O(h^2) each), at 0.1 ms within 1e-7; the floor ZMP follows the reference's moment
    balance.
    """
    K = gains(plant, axis, 2)
    command = VelocityCommand.from_breakpoints([[0.5, v], [2.2345, 0.0]])
    t = time_grid(4.0, 1e-3)
    ref = reference(plant, axis, K, command, t, f_max, tau_max, nonlinear=True)
    peak = np.abs(ref).max(axis=0)
    kw = {"f_max_n": f_max, "tau_max_nm": tau_max, "floor": FLOOR}
    loop = simulate_axis_loop(plant, axis, K, command, t, nonlinear=True, **kw)
    fine = simulate_axis_loop(plant, axis, K, command, t, nonlinear=True, max_step_s=1e-4, **kw)
    assert loop.status == "ok" and np.degrees(np.abs(ref[:, 1]).max()) > 25
    assert min(loop.saturated_time_s) > 0.1  # both inputs really clip
    assert np.all(np.abs(states(loop) - ref).max(axis=0) < 2e-5 * peak)
    assert np.all(np.abs(states(fine) - ref).max(axis=0) < 1e-7 * peak)
    np.testing.assert_allclose(fine.saturated_time_s, loop.saturated_time_s, atol=2e-3)

    zmp = floor_zmp(plant, axis, K, command, t, ref, f_max, tau_max, nonlinear=True)
    np.testing.assert_allclose(fine.zmp_floor_norm, zmp, rtol=0, atol=1e-6 * np.abs(zmp).max())


def floor_zmp(plant: Plant, axis: str, K: np.ndarray, command: VelocityCommand,
              t: np.ndarray, x: np.ndarray, f_max: float = math.inf, tau_max: float = math.inf,
              nonlinear: bool = False) -> np.ndarray:
    """Floor ZMP over the half span from the moment balance of the cart at (0, h_c) and the
    bob, with the accelerations from the equations of motion at the states ``x``."""
    lateral = 1.0 if axis == "pitch" else -1.0
    A, B = linear_model(plant, axis)
    out = np.empty(len(x))
    g, mc, mp, ln = plant.g_mps2, plant.m_c_kg, plant.m_p_kg, plant.l_m
    for k, (xk, vd) in enumerate(zip(x, command.sample(t), strict=True)):
        u = np.clip(K @ (np.array([vd, 0, 0]) - xk), [-f_max, -tau_max], [f_max, tau_max])
        a, _, dd = nonlinear_derivative(plant, axis, xk, u) if nonlinear else A @ xk + B @ u
        phi, w = xk[1], xk[2]
        if nonlinear:
            xb, zb = lateral * ln * np.sin(phi), ln * np.cos(phi)
            xb_dd = a + lateral * ln * (np.cos(phi) * dd - np.sin(phi) * w**2)
            zb_dd = -ln * (np.sin(phi) * dd + np.cos(phi) * w**2)
        else:
            xb, zb, xb_dd, zb_dd = lateral * ln * phi, ln, a + lateral * ln * dd, 0.0
        zb += FLOOR.pivot_height_m
        out[k] = ((mp * (xb * (g + zb_dd) - zb * xb_dd) - mc * FLOOR.cart_com_height_m * a)
                  / (mc * g + mp * (g + zb_dd)))
    return out / plant.half_span_m(axis)


def test_nonlinear_zmp_deviation_of_relaxed_zmp_at_3p5_mps(plant: Plant) -> None:
    """Model 2 on pitch, 3.5 m/s (phi reaches -43 deg): the metric equals the peak difference
    of the floor ZMPs of two DOP853 references, nonlinear and linear (moment balances)."""
    K = gains(plant, "pitch", 2)
    command = VelocityCommand.from_breakpoints([[0.5, 3.5]])
    t = time_grid(3.0, 1e-3)
    nl = simulate_axis_loop(plant, "pitch", K, command, t, nonlinear=True, floor=FLOOR)
    lin = simulate_axis_loop(plant, "pitch", K, command, t, floor=FLOOR)
    expected = np.abs(
        floor_zmp(plant, "pitch", K, command, t, reference(plant, "pitch", K, command, t,
                                                           nonlinear=True), nonlinear=True)
        - floor_zmp(plant, "pitch", K, command, t, reference(plant, "pitch", K, command, t))
    ).max()
    assert np.degrees(np.abs(lin.phi_rad).max()) > 40
    assert nonlinear_zmp_deviation(nl, lin) == pytest.approx(expected, rel=1e-5)
    assert expected > 0.05  # the linear model misplaces the ZMP by 5 % of the half span or more
    with pytest.raises(ParameterError, match="nonlinear"):
        nonlinear_zmp_deviation(lin, nl)


@pytest.mark.parametrize("axis,model", [("pitch", 1), ("roll", 2)])
def test_small_step_nonlinear_equals_linear_within_one_percent(plant: Plant, axis: str,
                                                              model: int) -> None:
    """A 0.1 m/s step keeps phi small (< 0.5 deg): the nonlinear pendulum is the linear one
    to 1 % of each series' peak, the ZMP on the floor included."""
    K = gains(plant, axis, model)
    command = VelocityCommand.from_breakpoints([[0.5, 0.1]])
    t = time_grid(4.0, 1e-3)
    lin = simulate_axis_loop(plant, axis, K, command, t, floor=FLOOR)
    nl = simulate_axis_loop(plant, axis, K, command, t, floor=FLOOR, nonlinear=True)
    for name in (*STATES, "accel_mps2", "f_n", "tau_nm", "zmp_floor_norm"):
        a, b = getattr(nl, name), getattr(lin, name)
        assert np.abs(a - b).max() <= 0.01 * np.abs(b).max(), name
    assert nonlinear_zmp_deviation(nl, lin) <= 0.01 * np.abs(lin.zmp_floor_norm).max()
    assert np.abs(nl.v_mps - lin.v_mps).max() > 0  # the nonlinear branch did run


@pytest.mark.parametrize("dt,period,f_max", [(1e-3, 1e-2, math.inf), (1e-2, 2e-3, math.inf),
                                             (1e-3, 1e-2, 150.0)])
def test_sampled_and_held_controller_is_the_exact_discrete_recursion(
        plant: Plant, dt: float, period: float, f_max: float) -> None:
    """x_{j+1} = Phi x_j + Gamma u_j, Phi = e^{A T}, Gamma = int_0^T e^{A s} ds B, with
    u_j = clip(K (x_d(t_j) - x_j)) held over each period T (a breakpoint between two instants
    waits for the next one). Saturated time = T x the clipped updates."""
    K = gains(plant, "pitch", 2)
    A, B = linear_model(plant, "pitch")
    command = VelocityCommand.from_breakpoints([[1.0, 2.0], [2.0037, -1.0]])
    t = time_grid(4.0, dt)
    loop = simulate_axis_loop(plant, "pitch", K, command, t, control_dt_s=period,
                              f_max_n=f_max)
    aug = np.zeros((5, 5))
    aug[:3, :3], aug[:3, 3:] = A, B
    E = expm(aug * period)
    Phi, Gamma = E[:3, :3], E[:3, 3:]
    n = round(4.0 / period)
    tj = np.arange(n + 1) * period
    x = np.zeros((n + 1, 3))
    clipped = 0
    for j in range(n):
        demand = K @ (np.array([command.sample(tj[j:j + 1])[0], 0, 0]) - x[j])
        clipped += abs(demand[0]) > f_max
        x[j + 1] = Phi @ x[j] + Gamma @ np.clip(demand, [-f_max, -np.inf], [f_max, np.inf])
    common = np.intersect1d(np.round(t / 1e-9), np.round(tj / 1e-9))
    ks = np.searchsorted(np.round(t / 1e-9), common)
    js = np.searchsorted(np.round(tj / 1e-9), common)
    got = states(loop)[ks]
    np.testing.assert_allclose(got, x[js], rtol=0, atol=1e-9 * np.abs(x).max())
    assert loop.saturated_time_f_s == pytest.approx(clipped * period, abs=1e-9)
    if f_max < math.inf:
        assert clipped > 10


@pytest.mark.parametrize("axis,v,f_max", [("pitch", 3.5, 600.0), ("roll", 1.0, 250.0)])
def test_saturated_step_follows_the_analytic_bang_phase(plant: Plant, axis: str,
                                                        v: float, f_max: float) -> None:
    """While f is clipped the loop is x' = (A - b_tau K_tau) x + b_tau K_tau x_d + b_f f_sat,
    linear with constant input: the matrix exponential gives x(t) in closed form, and the
    bang phase ends when |K_f (x_d - x(t))| falls to f_max (root by Brent's method)."""
    K = gains(plant, axis, 2)
    A, B = linear_model(plant, axis)
    bang = bang_phase(A, B, K, np.array([v, 0.0, 0.0]), f_max)
    f_sat, x_bang, t_end = bang.f_sat, bang.x, bang.t_end_s
    t = time_grid(3.0, 1e-3)
    loop = simulate_axis_loop(plant, axis, K, VelocityCommand.from_breakpoints([[0.0, v]]), t,
                              f_max_n=f_max)
    inside = t < t_end - 1e-3
    assert inside.sum() > 50
    expected = np.array([x_bang(s) for s in t[inside]])
    np.testing.assert_allclose(states(loop)[inside], expected, rtol=0,
                               atol=1e-9 * np.abs(expected).max())
    assert np.all(loop.f_n[inside] == f_sat)
    assert np.all(np.abs(loop.f_demand_n[inside]) > f_max)
    assert loop.saturated_time_f_s == pytest.approx(t_end, abs=1e-3)  # one episode, to a step


def test_a_falling_pendulum_stops_the_loop_and_holds(plant: Plant) -> None:
    """Model 1 needs ~640 N for its reverse jolt: at 300 N the pendulum cannot be caught."""
    K = gains(plant, "pitch", 1)
    t = time_grid(4.0, 1e-3)
    r = simulate_axis_loop(plant, "pitch", K, VelocityCommand.from_breakpoints([[0.5, 3.5]]),
                           t, f_max_n=300.0, nonlinear=True)
    assert r.status.startswith("stopped at t = ") and "fell" in r.status
    assert 0 < r.valid < len(t)
    assert np.abs(r.phi_rad[:r.valid]).max() < math.pi / 2
    assert np.all(r.phi_rad[r.valid:] == r.phi_rad[r.valid - 1])


def test_same_input_same_output_bit_for_bit(plant: Plant) -> None:
    K = gains(plant, "roll", 2)
    command = VelocityCommand.from_breakpoints([[0.3, 1.0]])
    t = time_grid(2.0, 1e-3)
    kw = {"f_max_n": 200.0, "nonlinear": True, "control_dt_s": 2e-3, "floor": FLOOR}
    a = simulate_axis_loop(plant, "roll", K, command, t, **kw)
    b = simulate_axis_loop(plant, "roll", K, command, t, **kw)
    for name in (*STATES, "f_n", "tau_nm", "zmp_floor_m"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize("field,kwargs", [
    ("f_max_n", {"f_max_n": -1.0}), ("tau_max_nm", {"tau_max_nm": float("nan")}),
    ("control_dt_s", {"control_dt_s": 0.0}), ("control_dt_s", {"control_dt_s": 1e-8}),
    ("max_step_s", {"max_step_s": -1e-3}),
    ("max_step_s", {"max_step_s": 1e-9}), ("K", {"K": np.zeros((3, 2))}),
    ("t_s", {"t_s": np.array([0.0, 0.1, 0.3])}),
])
def test_bad_parameters_are_named(plant: Plant, field: str, kwargs: dict) -> None:
    args = {"K": gains(plant, "pitch", 1), "t_s": time_grid(1.0, 1e-2), **kwargs}
    K, t = args.pop("K"), args.pop("t_s")
    with pytest.raises(ParameterError, match=field):
        simulate_axis_loop(plant, "pitch", K, VelocityCommand.from_breakpoints([]), t, **args)
