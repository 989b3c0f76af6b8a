"""Cost of one axis run through the compiled axis loop against simulate_axis.

The pitch axis, 6 s at 1 kHz, a 3.5 m/s step at 1 s, in one process:

* baseline: :func:`kdmr_core.simulate.simulate_axis` (exact ZOH recursion, numba), Model 1;
* the loop :func:`kdmr_core.axis_loop.simulate_axis_loop` on the same gains, linear and
  unlimited (the same response), then nonlinear, clipped (f 600 N, tau 150 N m, Model 2) and
  sampled at 1 kHz and held.

Each figure is the median of ``--repeat`` runs (the first, compiling or loading the numba
cache, is excluded and reported). Run: ``.venv/bin/python benchmarks/bench_axis_loop.py``;
the last lines are ``axis_loop_ms: X`` and ``ratio_vs_simulate_axis: R``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from threadpoolctl import threadpool_limits  # noqa: E402

from kdmr_core.axis_loop import simulate_axis_loop  # noqa: E402
from kdmr_core.command import VelocityCommand  # noqa: E402
from kdmr_core.defaults import default_plant  # noqa: E402
from kdmr_core.lqr import design_axis  # noqa: E402
from kdmr_core.presets import MODEL1_Q, MODEL1_R, MODEL2_Q, MODEL2_R  # noqa: E402
from kdmr_core.simulate import simulate_axis, time_grid  # noqa: E402


def median_ms(fn, repeat: int) -> float:  # noqa: ANN001
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200, help="runs of each (median)")
    args = parser.parse_args()
    threadpool_limits(limits=1)
    plant = default_plant()
    t = time_grid(6.0, 1e-3)
    command = VelocityCommand.from_breakpoints([[1.0, 3.5]])
    model1 = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R)
    model2 = design_axis(plant, "pitch", MODEL2_Q, MODEL2_R)
    cases = {
        "simulate_axis (exact ZOH)": lambda: simulate_axis(plant, "pitch", model1, command, t),
        "axis loop, linear, unlimited": lambda: simulate_axis_loop(plant, "pitch", model1.K,
                                                                   command, t),
        "axis loop, nonlinear": lambda: simulate_axis_loop(plant, "pitch", model1.K, command,
                                                           t, nonlinear=True),
        "axis loop, nonlinear, clipped": lambda: simulate_axis_loop(
            plant, "pitch", model2.K, command, t, nonlinear=True, f_max_n=600.0,
            tau_max_nm=150.0),
        "axis loop, nonlinear, clipped, 1 kHz ZOH": lambda: simulate_axis_loop(
            plant, "pitch", model2.K, command, t, nonlinear=True, f_max_n=600.0,
            tau_max_nm=150.0, control_dt_s=1e-3),
    }
    for name, fn in cases.items():
        t0 = time.perf_counter()
        fn()
        print(f"first call of {name}: {(time.perf_counter() - t0) * 1e3:.0f} ms")
    ms = {name: median_ms(fn, args.repeat) for name, fn in cases.items()}
    for name, value in ms.items():
        print(f"{name}: {value:.3f} ms (median of {args.repeat}, {len(t)} samples)")
    base, ours = ms["simulate_axis (exact ZOH)"], ms["axis loop, linear, unlimited"]
    print(f"axis_loop_ms: {ours:.3f}")
    print(f"ratio_vs_simulate_axis: {ours / base:.2f}")


if __name__ == "__main__":
    main()
