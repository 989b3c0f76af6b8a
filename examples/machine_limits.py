"""The real machine's limits on the paper's scenarios: the figures of docs/model.md 13-16.

Runs in-process on the core (no server): the floor ZMP of Model 1 on Fig. 5 left (linear
model and whole system), wheel traction on Fig. 5 and Fig. 6, actuator saturation and the
nonlinear pendulum, and the inertia-equivalent pendulum. Every number the docs quote is
printed here, so a reader can re-derive it.

Run: ``.venv/bin/python examples/machine_limits.py`` (~5 s, most of it the whole-system
ZMP recomputed sample by sample in numpy over the first 3 s).
"""

from __future__ import annotations

import numpy as np

from kdmr_core.arm.kernel_loop import simulate_compiled
from kdmr_core.arm.run import arm_of
from kdmr_core.arm.trajectory import arm_inputs
from kdmr_core.axis_loop import nonlinear_zmp_deviation, simulate_axis_loop
from kdmr_core.command import VelocityCommand
from kdmr_core.defaults import calibrate_cart_mass
from kdmr_core.floor import FloorGeometry, cart_pendulum_zmp_m, whole_system_series
from kdmr_core.lqr import design_axis
from kdmr_core.pendulum_equivalent import equivalent_plant, pivot_inertia
from kdmr_core.plant import Plant
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R
from kdmr_core.run import RunResult, arm_model, run_scenario
from kdmr_core.scenario import ScenarioIn, resolve
from kdmr_core.simulate import time_grid
from kdmr_core.traction import lateral_traction, longitudinal_traction

FLOOR = FloorGeometry()
MU = 0.8


def peaks(t: np.ndarray, z: np.ndarray) -> str:
    """The largest and smallest value of ``z`` and when."""
    lo, hi = int(np.argmin(z)), int(np.argmax(z))
    return f"max {z[hi]:+.3f} at {t[hi]:.3f} s, min {z[lo]:+.3f} at {t[lo]:.3f} s"


def whole_system(run: RunResult, until_s: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Floor ZMP and ground force of the arm run up to ``until_s``, theta'' from eq. (4).

    Every peak of these scenarios is within 0.5 s of their step at 1 s.
    """
    sc, model = run.scenario, arm_model()
    plant = sc.plant
    inputs = arm_inputs(model, arm_of().nominal, plant, run.pitch.response,
                        run.roll.response, sc.dt_s)
    tr = simulate_compiled(model, sc.arm, plant.g_mps2, plant.m_c_kg,
                                   inputs, 1, 1)
    n = int(np.searchsorted(run.t_s, until_s)) + 1
    q, qd, tau = tr.theta_rad.T[:n], tr.theta_dot_radps.T[:n], tr.tau_nm.T[:n]
    a = inputs.a_base_mps2[:n]
    qdd = np.array([np.linalg.solve(model.mass_matrix(q[k]), tau[k] - model.coriolis(q[k], qd[k])
                                    - model.gravity(q[k], plant.g_mps2, a[k]))
                    for k in range(len(q))])
    return whole_system_series(model, plant.g_mps2, plant.m_c_kg, q, qd, qdd, a, FLOOR)


def floor_zmp_section(plant: Plant) -> None:
    """Section 13: the floor ZMP of Fig. 5; section 14: traction on Fig. 5 left."""
    print("== 12. Floor ZMP, Model 1 on Fig. 5 left (3.5 m/s at 1 s), "
          f"h_p = {FLOOR.pivot_height_m} m, h_c = {FLOOR.cart_com_height_m} m")
    run = run_scenario(resolve(ScenarioIn(preset="paper-fig5-left")))
    r, t = run.pitch.response, run.t_s
    print(f"linear, pivot plane (eq. 3): peak |p| = {np.abs(r.zmp_norm).max():.2e}")
    z = cart_pendulum_zmp_m("pitch", r.tau_nm, r.f_n, r.accel_mps2, plant.m_c_kg,
                            plant.m_p_kg, plant.g_mps2, FLOOR) / 0.15
    print(f"linear, floor: {peaks(t, z)}")
    print(f"whole system, pivot plane: peak |p| = {run.arm.metrics.zmp_peak_x_norm:.3f}")
    zmp, force = whole_system(run)
    print(f"whole system, floor: {peaks(t[:len(zmp)], zmp[:, 0] / 0.15)}")
    for h_p, h_c in ((0.2, 0.1), (0.28, 0.13), (0.28, 0.2), (0.4, 0.2)):
        zz = cart_pendulum_zmp_m("pitch", r.tau_nm, r.f_n, r.accel_mps2, plant.m_c_kg,
                                 plant.m_p_kg, plant.g_mps2, FloorGeometry(h_p, h_c)) / 0.15
        print(f"  sensitivity h_p = {h_p}, h_c = {h_c}: {peaks(t, zz)}")
    right = run_scenario(resolve(ScenarioIn(preset="paper-fig5-right")))
    rr = right.roll.response
    zy = cart_pendulum_zmp_m("roll", rr.tau_nm, rr.f_n, rr.accel_mps2, plant.m_c_kg,
                             plant.m_p_kg, plant.g_mps2, FLOOR) / 0.25
    print(f"Fig. 5 right (Model 2, roll, 1 m/s): linear pivot plane peak |p| "
          f"{np.abs(rr.zmp_norm).max():.3f}, floor {peaks(t, zy)}")
    print(f"    whole system pivot plane peak |p| {right.arm.metrics.zmp_peak_y_norm:.3f}, "
          f"floor {peaks(t[:3001], whole_system(right)[0][:, 1] / 0.25)}")
    print("== 13. Traction (mu = 0.8), Fig. 5 left")
    lin = longitudinal_traction(t, r.f_n, z * 0.15, plant.total_mass_kg * plant.g_mps2, MU)
    whole = longitudinal_traction(t[:len(zmp)], force[:, 0], zmp[:, 0], force[:, 2], MU)
    for name, tr in (("linear", lin), ("whole system", whole)):
        print(f"{name}: traction_ratio_peak {tr.traction_ratio_peak:.3f}, slip {tr.slip}, "
              f"slip_time_s {tr.slip_time_s:.3f}, from {tr.slip_start_s}")
    push = (t > 1.1) & (r.f_n > 0)
    print(f"forward push (f > 0): peak ratio {lin.traction_ratio[push].max():.3f}")


def fig6_traction(plant: Plant) -> None:
    """Section 13.1: the friction each phase of Fig. 6 needs; Fig. 5 right sideways."""
    print("== 13. Traction on Fig. 6 (3.6 m/s at 1 s, back to 0 at 4 s): required mu = |f|/N_r")
    run = run_scenario(resolve(ScenarioIn(preset="paper-fig6")))
    r, t = run.pitch.response, run.t_s
    z = cart_pendulum_zmp_m("pitch", r.tau_nm, r.f_n, r.accel_mps2, plant.m_c_kg,
                            plant.m_p_kg, plant.g_mps2, FLOOR)
    need = longitudinal_traction(t, r.f_n, z, plant.total_mass_kg * plant.g_mps2, 1.0)
    for name, window in (("accelerating", (t >= 1) & (t < 4)), ("decelerating", t >= 4)):
        for label, sign in (("f > 0 (pushing forward)", 1), ("f < 0 (pushing backward)", -1)):
            sel = window & (sign * r.f_n > 0)
            k = np.flatnonzero(sel)[np.argmax(need.traction_ratio[sel])]
            print(f"{name}, {label}: needs mu {need.traction_ratio[k]:.3f} at {t[k]:.3f} s "
                  f"(f {r.f_n[k]:+.0f} N, a {r.accel_mps2[k] / 9.81:+.2f} g, "
                  f"N_r {need.normal_load_n[k]:.0f} N)")
    roll = run_scenario(resolve(ScenarioIn(preset="paper-fig5-right"))).roll.response
    lat = lateral_traction(roll.t_s, roll.f_n, plant.total_mass_kg * plant.g_mps2, MU)
    print(f"Fig. 5 right, sideways: traction_ratio_peak {lat.traction_ratio_peak:.3f}, "
          f"slip {lat.slip}")


def loop_section(plant: Plant) -> None:
    """Section 14: the nonlinear pendulum and the force limits."""
    print("== 14. Saturation and the nonlinear pendulum (6 s, 1 kHz, step at 1 s)")
    t = time_grid(6.0, 1e-3)
    for name, axis, (Q, R), v in (("fixed-zmp pitch 3.5", "pitch", (MODEL1_Q, MODEL1_R), 3.5),
                                  ("relaxed-zmp pitch 3.5", "pitch", (MODEL2_Q, MODEL2_R), 3.5),
                                  ("relaxed-zmp roll 1.0", "roll", (MODEL2_Q, MODEL2_R), 1.0)):
        K = design_axis(plant, axis, Q, R).K
        cmd = VelocityCommand.from_breakpoints([[1.0, v]])
        lin = simulate_axis_loop(plant, axis, K, cmd, t, floor=FLOOR)
        nl = simulate_axis_loop(plant, axis, K, cmd, t, floor=FLOOR, nonlinear=True)
        big = int(np.argmax(np.abs(lin.phi_rad)))
        big_nl = int(np.argmax(np.abs(nl.phi_rad)))
        print(f"{name}: peak phi linear {np.degrees(lin.phi_rad[big]):+.1f} deg, "
              f"nonlinear {np.degrees(nl.phi_rad[big_nl]):+.1f} deg; peak |f| "
              f"{np.abs(lin.f_n).max():.0f} N, |tau| {np.abs(lin.tau_nm).max():.1f} N m; "
              f"nonlinear_zmp_deviation {nonlinear_zmp_deviation(nl, lin):.4f} (floor)")
        pivot = float(np.abs(nl.zmp_norm - lin.zmp_norm).max())
        print(f"    pivot-plane deviation {pivot:.2e}; peak floor ZMP linear "
              f"{np.abs(lin.zmp_floor_norm).max():.3f}, nonlinear "
              f"{np.abs(nl.zmp_floor_norm).max():.3f}")
    K = design_axis(plant, "pitch", MODEL2_Q, MODEL2_R).K
    cmd = VelocityCommand.from_breakpoints([[1.0, 3.5]])
    for nonlinear in (False, True):
        r = simulate_axis_loop(plant, "pitch", K, cmd, t, f_max_n=600.0, tau_max_nm=150.0,
                               nonlinear=nonlinear)
        print(f"relaxed-zmp pitch 3.5, f <= 600 N, tau <= 150 N m, "
              f"{'nonlinear' if nonlinear else 'linear'}: {r.status}, peak |phi| "
              f"{np.degrees(np.abs(r.phi_rad).max()):.1f} deg")
    K = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R).K

    def survives(f_max: float, nonlinear: bool) -> bool:
        return simulate_axis_loop(plant, "pitch", K, cmd, t, f_max_n=f_max,
                                  nonlinear=nonlinear).status == "ok"

    for nonlinear in (False, True):
        lo, hi = 1.0, 700.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if survives(mid, nonlinear) else (mid, hi)
        print(f"fixed-zmp 3.5 m/s, {'nonlinear' if nonlinear else 'linear'}: the pendulum is "
              f"caught only with f_max >= {hi:.0f} N")
    for f_max in (506.0, 600.0):
        r = simulate_axis_loop(plant, "pitch", K, cmd, t, f_max_n=f_max, nonlinear=True,
                               floor=FLOOR)
        print(f"fixed-zmp 3.5 m/s nonlinear, f_max {f_max:.0f} N: {r.status}, "
              f"saturated {r.saturated_time_f_s:.3f} s, undershoot "
              f"{-r.v_mps.min():.3f} m/s, peak phi {np.degrees(r.phi_rad.max()):.1f} deg")


def equivalent_section(plant: Plant) -> None:
    """Section 15: the inertia-equivalent pendulum and the calibration."""
    print("== 15. Inertia-equivalent pendulum")
    model = arm_model()
    for axis in ("pitch", "roll"):
        i = pivot_inertia(model, axis)
        eq = equivalent_plant(plant, i)
        print(f"{axis}: m {i.mass_kg:.2f} kg, m l {i.first_moment_kgm:.4f} kg m, J "
              f"{i.inertia_kgm2:.4f} kg m^2 (point mass m l^2 = "
              f"{i.mass_kg * i.com_height_m**2:.4f}); l_eq {eq.l_m:.4f} m, m_eq "
              f"{eq.m_p_kg:.3f} kg, cart {eq.m_c_kg:.3f} kg")
    for preset, axes in (("paper-fig5-left", ("pitch",)), ("paper-fig5-right", ("roll",)),
                         ("paper-fig6", ("pitch", "roll"))):
        base = run_scenario(resolve(ScenarioIn(preset=preset)))
        # each axis its own equivalent, the physical cart in the whole-system ZMP
        run = run_scenario(resolve(ScenarioIn.model_validate(
            {"preset": preset, "plant": {"pendulum": "inertia_equivalent"}})))
        for axis in axes:
            key = "x" if axis == "pitch" else "y"
            name = f"zmp_linear_diff_peak_{key}_norm"
            print(f"{preset} {axis}: {name} point {getattr(base.arm.metrics, name):.4f}, "
                  f"equivalent {getattr(run.arm.metrics, name):.4f}; peak accel "
                  f"{base.axis(axis).metrics.peak_accel_g:.3f} g -> "
                  f"{run.axis(axis).metrics.peak_accel_g:.3f} g")
    i = pivot_inertia(model, "pitch")
    m_c = calibrate_cart_mass(i.equivalent_mass_kg, i.equivalent_length_m)
    print(f"0.7 g calibration with the pitch equivalent: cart {m_c:.3f} kg, so platform + "
          f"link 1 = {m_c - (i.mass_kg - i.equivalent_mass_kg):.3f} kg "
          f"(point mass: {plant.m_c_kg:.3f} kg)")


def run_metrics(**fields: object) -> RunResult:
    """A run of the product: the scenario fields as a REST body would give them."""
    return run_scenario(resolve(ScenarioIn.model_validate(fields)))


def wired_section() -> None:
    """Section 17: the same figures as the product reports them (scenario fields, metrics)."""
    print("== 17. Through run_scenario (the REST API, the dashboard): metrics of the presets")
    keys = ("zmp_peak_norm", "zmp_floor_peak_norm", "tipover", "traction_ratio_peak", "slip",
            "slip_time_s", "slip_start_s")
    for preset, axis in (("paper-fig5-left", "pitch"), ("paper-fig5-right", "roll"),
                         ("paper-fig6", "pitch"), ("paper-fig6", "roll"),
                         ("relaxed-zmp", "pitch")):
        m = run_metrics(preset=preset).axis(axis).metrics  # type: ignore[arg-type]
        print(f"{preset} {axis}: " + ", ".join(f"{k} {m[k]}" if not isinstance(m[k], float)
                                                 else f"{k} {m[k]:.4g}" for k in keys))
    a = run_metrics(preset="paper-fig5-left").arm.metrics
    print(f"paper-fig5-left arm: zmp_peak_x_norm {a.zmp_peak_x_norm:.3f}, "
          f"zmp_floor_peak_x_norm {a.zmp_floor_peak_x_norm:.3f}, tipover {a.tipover}")
    for f_max in (None, 600.0, 500.0, 420.0, 300.0):
        r = run_metrics(preset="paper-fig5-left", pitch={"f_max_n": f_max, "nonlinear": True})
        m = r.pitch.metrics
        print(f"paper-fig5-left, pitch.f_max_n {f_max}: status {m.status!r}, peak_accel_g "
              f"{m.peak_accel_g:.3f}, undershoot_mps {m.undershoot_mps:.3f}, "
              f"saturated_time_s {m.saturated_time_s:.3f}, zmp_floor_peak_norm "
              f"{m.zmp_floor_peak_norm:.3f}, traction_ratio_peak {m.traction_ratio_peak:.3f}, "
              f"nonlinear {m.nonlinear_status!r}, nonlinear_zmp_deviation "
              f"{m.nonlinear_zmp_deviation:.4f}")
    for preset, axis in (("paper-fig5-right", "roll"), ("relaxed-zmp", "pitch")):
        m = run_metrics(preset=preset, **{axis: {"nonlinear": True}}).axis(axis).metrics  # type: ignore[arg-type]
        print(f"{preset} {axis} nonlinear: nonlinear_zmp_deviation "
              f"{m.nonlinear_zmp_deviation:.4f}")


def main() -> None:
    """Print every section's figures."""
    plant = resolve(ScenarioIn()).plant
    floor_zmp_section(plant)
    fig6_traction(plant)
    loop_section(plant)
    equivalent_section(plant)
    wired_section()


if __name__ == "__main__":
    main()
