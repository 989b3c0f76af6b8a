"""Design gains, run both presets and compare them, over the REST API (httpx).

    python examples/compare_presets.py [--url http://127.0.0.1:8000]

For each preset — ``fixed-zmp`` (Model 1, eq. 22) and ``relaxed-zmp`` (Model 2, eq. 23) — the
script designs the pitch-axis LQR gains (``POST /api/v1/lqr``), runs the default scenario
(3.5 m/s forward and 1 m/s sideways steps at 1 s) with the preset's weights on both axes
(``POST /api/v1/runs``, series at 50 Hz), and prints the gains, the metrics side by side and
each run's share link. It then checks the paper's two claims and exits 1 if the server
disagrees: Model 1 reverses first and holds the ZMP at the pivot; Model 2 does not reverse
and lets the ZMP move towards the edge of the support polygon.
"""

from __future__ import annotations

import argparse
import sys

import httpx

PRESETS = ("fixed-zmp", "relaxed-zmp")
METRICS = (  # name, unit, format
    ("peak_accel_g", "g", ".3f"), ("undershoot_mps", "m/s", ".3f"),
    ("undershoot_duration_s", "s", ".3f"), ("settling_time_s", "s", ".3f"),
    ("zmp_peak_norm", "-", ".2e"), ("tipover", "", ""),
)


def rise_time_s(run: dict, axis: str, fraction: float = 0.9) -> float:
    """Time [s] from the first command step until the velocity reaches ``fraction`` of it.

    Read off the run's (decimated) series, so it is as fine as their sample time.
    """
    t_step, v_step = run["scenario"][axis]["v_des"][0]
    series = run["series"]
    for t, v in zip(series["t_s"], series[f"{axis}.v_mps"], strict=True):
        if t >= t_step and v >= fraction * v_step:
            return t - t_step
    return float("nan")


def compare(client: httpx.Client) -> int:
    """Design, run and compare both presets; return the exit status (0: paper confirmed)."""
    runs = {}
    for preset in PRESETS:
        design = client.post("/api/v1/lqr", json={"axis": "pitch", "preset": preset})
        design.raise_for_status()
        gains = design.json()
        print(f"{preset}: pitch K = {gains['K']}")
        print(f"{'':>{len(preset)}}  closed-loop poles [1/s] = "
              f"{[complex(*p) for p in gains['closed_loop_poles']]}")
        answer = client.post("/api/v1/runs", params={"output_hz": 50}, json={"preset": preset})
        answer.raise_for_status()
        runs[preset] = answer.json()

    print(f"\n{'pitch axis':<28}" + "".join(f"{p:>14}" for p in PRESETS))
    for name, unit, fmt in METRICS:
        label = f"{name} [{unit}]" if unit else name
        cells = []
        for p in PRESETS:
            value = runs[p]["metrics"]["pitch"][name]
            cells.append(f"{'-' if value is None else format(value, fmt):>14}")
        print(f"{label:<28}" + "".join(cells))
    print(f"{'rise to 90 % [s]':<28}"
          + "".join(f"{rise_time_s(runs[p], 'pitch'):>14.2f}" for p in PRESETS))
    print()
    for p in PRESETS:
        print(f"{p:<12} id {runs[p]['id']}  share_url {runs[p]['share_url']}")

    fixed, relaxed = (runs[p]["metrics"]["pitch"] for p in PRESETS)
    claims = {
        "Model 1 reverses first": fixed["undershoot_mps"] > 0.1,
        "Model 1 holds the ZMP at the pivot": fixed["zmp_peak_norm"] < 1e-3,
        "Model 2 does not reverse": relaxed["undershoot_mps"] < 1e-6,
        "Model 2 moves the ZMP": relaxed["zmp_peak_norm"] > 0.05,
        "Model 2 accelerates harder": relaxed["peak_accel_g"] > fixed["peak_accel_g"],
    }
    for claim, holds in claims.items():
        print(f"{'ok  ' if holds else 'FAIL'} {claim}")
    return 0 if all(claims.values()) else 1


def main() -> int:
    """Parse ``--url`` and compare the presets on that server."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000", help="KDMR Tuner server")
    args = parser.parse_args()
    with httpx.Client(base_url=args.url, timeout=120.0) as client:
        return compare(client)


if __name__ == "__main__":
    sys.exit(main())
