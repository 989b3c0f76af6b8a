"""Cost of one full re-simulation: what every slider move pays.

Both LQR designs, both linear closed loops, 6 s of the CCT arm loop at 1 kHz, the whole-system
ZMP and every metric, on the default scenario (both panels of Fig. 5, paper gains). Two
pipelines run in this process on the same scenario:

* baseline (naive): python-control's ``lqr`` and ``forced_response`` for the axes (the
  closed loop sampled with the command held, ``sample_system(..., "zoh")``, as ours holds
  it: the continuous ``forced_response`` ramps the input linearly between samples, which
  turned the step into a 1 ms ramp and gave the arm 0.124 against 0.238 mm of X error),
  and the numpy arm loop stepped in Python (:func:`kdmr_core.arm.loop.simulate_reference`);
* ours: :func:`kdmr_core.run.run_scenario` (Schur Riccati, compiled recursions).

Beside ``resimulate_ms`` (the same scenario again: its LQR designs come from the design cache,
as for a slider move that leaves an axis' weights alone), two figures of what is new each time:

* ``fresh_design_ms``: the default scenario with m_c changed every run, so neither axis' design
  is cached;
* ``member_ms``: one member of a robustness study (payload and m_c drawn), as a Dask worker
  runs it (:func:`kdmr_core.study.members.evaluate_member`: request, resolve, run, metrics
  only), with the nominal gains (the default); ``member_redesigned_over_nominal`` members
  designing their gain again on their own plant (``gains: redesigned``) over it, alternated
  member by member (each a member of its own, so neither finds the other's payload cached).

Ours and the member alternate run by run, so both see the same machine. The machine is shared:
the 1-minute load average is printed before and after. The process sets glibc's malloc
thresholds as ``kdmr serve`` does (:func:`server.malloc.keep_freed_memory`), so a run here
pays what a slider move pays in the server (without them, with the first result held, each
run took ~720 page faults, ~0.6 ms; ``--glibc-defaults`` measures that).

Run: ``.venv/bin/python benchmarks/bench_simulate.py [--repeat N]``. The last lines are
``resimulate_ms: X`` (median), ``fresh_design_ms``, ``member_ms`` and
``speedup_vs_baseline: Nx``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import control as ct  # noqa: E402
import numpy as np  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

from kdmr_core.arm.loop import simulate_reference  # noqa: E402
from kdmr_core.arm.metrics import ARM, ArmContext  # noqa: E402
from kdmr_core.arm.run import arm_of  # noqa: E402
from kdmr_core.arm.trajectory import (  # noqa: E402
    ArmInputs,
    desired_trajectory,
    level_tool_ik,
    pendulum_motion,
)
from kdmr_core.command import VelocityCommand  # noqa: E402
from kdmr_core.metrics import axis_metrics  # noqa: E402
from kdmr_core.plant import linear_model, zmp_m  # noqa: E402
from kdmr_core.run import result_metrics, run_scenario  # noqa: E402
from kdmr_core.scenario import default_scenario  # noqa: E402
from kdmr_core.simulate import AxisResponse, time_grid  # noqa: E402
from kdmr_core.study.designs import member_values  # noqa: E402
from kdmr_core.study.members import evaluate_member  # noqa: E402
from kdmr_core.study.spec import StudySpec, plan  # noqa: E402
from server.malloc import keep_freed_memory  # noqa: E402


def baseline(scenario) -> dict:  # noqa: ANN001
    """The naive pipeline: python-control for the axes, a numpy arm loop stepped in Python."""
    plant = scenario.plant
    t = time_grid(scenario.duration_s, scenario.dt_s)
    responses = {}
    for axis in ("pitch", "roll"):
        spec = getattr(scenario, axis)
        A, B = linear_model(plant, axis)
        K, _, _ = ct.lqr(A, B, np.array(spec.Q), np.array(spec.R))
        command = VelocityCommand.from_breakpoints(spec.v_des)
        v_des = command.sample(t)
        closed = ct.ss(A - B @ K, B @ K[:, :1], np.eye(3), np.zeros((3, 1)))
        # the command held over each sample, as ours (a continuous forced_response ramps it
        # between samples: the step's 1 ms ramp halved the arm's X error, 0.124 mm)
        held = ct.sample_system(closed, scenario.dt_s, "zoh")
        x = ct.forced_response(held, T=t, U=v_des).outputs.T
        u = (np.stack([v_des, 0 * v_des, 0 * v_des], 1) - x) @ K.T
        zmp = zmp_m(plant, axis, u[:, 1])
        r = AxisResponse(axis, t, x[:, 0], v_des, x @ A[0] + u @ B[0], x[:, 1], x[:, 2],
                         u[:, 0], u[:, 1], zmp, zmp / plant.half_span_m(axis))
        responses[axis] = (r, axis_metrics(r, command, plant.g_mps2, plant.half_span_m(axis)))
    arm, params = arm_of(scenario.arm.arm_params), scenario.arm
    model = arm.model
    py, pyd, pydd, ax = pendulum_motion(plant, responses["pitch"][0])
    px, pxd, pxdd, ay = pendulum_motion(plant, responses["roll"][0])
    x_d, x_dd, x_ddd = desired_trajectory(arm.nominal, py, px, (pyd, pydd), (pxd, pxdd))
    inputs = ArmInputs(params.control_dt_s, np.stack([ax, ay, 0 * ax], 1), x_d, x_dd, x_ddd,
                       level_tool_ik(model, x_d[:1])[0])
    trace = simulate_reference(model, params, plant.g_mps2, plant.m_c_kg, inputs)
    half = np.array([plant.half_span_pitch_m, plant.half_span_roll_m])
    linear = np.stack([responses["pitch"][0].zmp_norm, responses["roll"][0].zmp_norm])
    return {"axes": responses,
            "arm": ARM.compute(ArmContext(t, trace, x_d.T, trace.zmp_m / half[:, None], linear,
                                          half, params, params.control_dt_s))}


def member_tasks(n: int) -> tuple:
    """n members of a robustness study of the default scenario (payload 0-10 kg, m_c ~ 93 kg)."""
    spec = StudySpec.model_validate({
        "kind": "robustness", "samples": n, "seed": 1,
        "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0, "high": 10},
                      {"path": "plant.m_c_kg", "dist": "normal", "mean": 93, "sd": 5,
                       "low": 70, "high": 120}]})
    checked = plan(spec)
    tasks = [(i, None, tuple(float(x) for x in v)) for i, v in enumerate(member_values(checked))]
    return checked, tasks


def load_average() -> str:
    return f"{os.getloadavg()[0]:.2f}"


def timed(fn, repeat: int) -> list[float]:  # noqa: ANN001
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=50,
                        help="runs of ours before and again after the baseline (median of all)")
    parser.add_argument("--baseline-repeat", type=int, default=1, help="runs of the baseline")
    parser.add_argument("--glibc-defaults", action="store_true",
                        help="keep glibc's malloc thresholds (not the server's)")
    args = parser.parse_args()
    threadpool_limits(limits=1)
    tuned = False if args.glibc_defaults else keep_freed_memory()
    print("malloc thresholds:", "kdmr serve's" if tuned else "glibc's defaults")
    scenario = default_scenario()
    print(f"load average (1 min) at the start: {load_average()}")

    t0 = time.perf_counter()
    first = run_scenario(scenario)
    print(f"first run in this process (numba cache load or compile): "
          f"{(time.perf_counter() - t0) * 1e3:.0f} ms")
    # ours first, then the baseline, then ours again: the long Python baseline leaves the
    # process measurably slower (allocator, caches), so both of ours are reported
    ours_before = timed(lambda: run_scenario(scenario), args.repeat)
    results = []
    base_ms = timed(lambda: results.append(baseline(scenario)), args.baseline_repeat)
    # the two pipelines compute the same thing (forced_response interpolates the command
    # linearly between samples, so its steps are 1 ms ramps: close, not identical)
    print(f"X tracking error, ours / baseline: {first.arm.metrics.ee_error_peak_x_m * 1e3:.3f}"
          f" / {results[-1]['arm'].ee_error_peak_x_m * 1e3:.3f} mm")
    ours_after = timed(lambda: run_scenario(scenario), args.repeat)
    ours_ms = ours_before + ours_after
    # what is new every time: fresh designs (m_c changes), and study members, alternating
    fresh = [scenario.model_copy(update={"plant": scenario.plant.model_copy(
        update={"m_c_kg": 80.0 + 1e-3 * i})}) for i in range(2 * args.repeat)]
    checked, tasks = member_tasks(4 * args.repeat + 1)
    evaluate_member(checked.base_request, checked.base, checked.paths, tasks[-1],
                    checked.nominal_from)  # warm
    fresh_ms, member_ms, redesigned_ms = [], [], []
    for i in range(2 * args.repeat):
        fresh_ms += timed(lambda i=i: result_metrics(run_scenario(fresh[i])), 1)
        member_ms += timed(lambda i=i: evaluate_member(checked.base_request, checked.base,
                                                       checked.paths, tasks[2 * i],
                                                       checked.nominal_from), 1)
        # another member (its own payload: nothing cached by the one before) designing its
        # gain again on its own plant (gains: redesigned)
        redesigned_ms += timed(lambda i=i: evaluate_member(checked.base_request, checked.base,
                                                           checked.paths, tasks[2 * i + 1]),
                               1)
    print(f"ours_ms before / after the baseline: {statistics.median(ours_before):.2f} / "
          f"{statistics.median(ours_after):.2f} (medians)")
    base, ours = statistics.median(base_ms), statistics.median(ours_ms)
    print(f"baseline_ms: {base:.1f} (median of {len(base_ms)})")
    print(f"ours_ms: median {ours:.2f}, min {min(ours_ms):.2f}, max {max(ours_ms):.2f} "
          f"({len(ours_ms)} runs in all, {len(first.t_s)} samples, 1 kHz CCT)")
    for name, values in (("fresh design (m_c changed)", fresh_ms),
                         ("study member (nominal gains)", member_ms),
                         ("study member (gains redesigned)", redesigned_ms)):
        print(f"{name}: median {statistics.median(values):.2f}, min {min(values):.2f} ms")
    print(f"load average (1 min) at the end: {load_average()}")
    print(f"resimulate_ms: {ours:.2f}")
    print(f"fresh_design_ms: {statistics.median(fresh_ms):.2f}")
    print(f"member_ms: {statistics.median(member_ms):.2f}")
    print(f"member_redesigned_over_nominal: "
          f"{statistics.median(redesigned_ms) / statistics.median(member_ms):.2f}x")
    print(f"speedup_vs_baseline: {base / ours:.0f}x")


if __name__ == "__main__":
    main()
