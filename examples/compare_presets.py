"""Design gains, run both presets and compare them, over the REST API (the Python client).

    python examples/compare_presets.py [--url http://127.0.0.1:8000]

For each preset — ``fixed-zmp`` (Model 1, eq. 22) and ``relaxed-zmp`` (Model 2, eq. 23) — the
script designs the pitch-axis LQR gains (``POST /api/v1/lqr``), runs the default scenario
(3.5 m/s forward and 1 m/s sideways steps at 1 s) with the preset's weights on both axes
(``POST /api/v1/runs``, series at 50 Hz, as numpy arrays), and prints the gains, the metrics
side by side and
each run's share link. It then checks the paper's two claims and exits 1 if the server
disagrees: Model 1 reverses first and holds the ZMP at the pivot; Model 2 does not reverse
and lets the ZMP move towards the edge of the support polygon.
"""

from __future__ import annotations

import argparse
import sys

from kdmr_client import Client, Run

PRESETS = ("fixed-zmp", "relaxed-zmp")
METRICS = (  # registry name, unit, format
    ("pitch.peak_accel_g", "g", ".3f"), ("pitch.undershoot_mps", "m/s", ".3f"),
    ("pitch.undershoot_duration_s", "s", ".3f"), ("pitch.rise_time_s", "s", ".3f"),
    ("pitch.settling_time_s", "s", ".3f"), ("pitch.zmp_peak_norm", "-", ".2e"),
    ("pitch.tipover", "", ""),
)


def compare(kdmr: Client) -> int:
    """Design, run and compare both presets; return the exit status (0: paper confirmed)."""
    runs: dict[str, Run] = {}
    for preset in PRESETS:
        gains = kdmr.lqr("pitch", preset=preset)
        print(f"{preset}: pitch K = {gains.K}")
        print(f"{'':>{len(preset)}}  closed-loop poles [1/s] = "
              f"{[complex(*p) for p in gains.closed_loop_poles]}")
        runs[preset] = kdmr.run(preset=preset, output_hz=50)

    print(f"\n{'pitch axis':<28}" + "".join(f"{p:>14}" for p in PRESETS))
    for name, unit, fmt in METRICS:
        label = f"{name.split('.', 1)[1]} [{unit}]" if unit else name.split(".", 1)[1]
        cells = []
        for p in PRESETS:
            value = runs[p].metric(name)
            cells.append(f"{'-' if value is None else format(value, fmt):>14}")
        print(f"{label:<28}" + "".join(cells))
    fastest = {p: float(runs[p].series["pitch.v_mps"].max()) for p in PRESETS}
    print(f"{'top speed [m/s]':<28}" + "".join(f"{fastest[p]:>14.2f}" for p in PRESETS))
    print()
    for p in PRESETS:
        print(f"{p:<12} id {runs[p].id}  share_url {runs[p].share_url}")

    fixed, relaxed = (runs[p] for p in PRESETS)
    claims = {
        "Model 1 reverses first": fixed.metric("pitch.undershoot_mps") > 0.1,
        "Model 1 holds the ZMP at the pivot": fixed.metric("pitch.zmp_peak_norm") < 1e-3,
        "Model 2 does not reverse": relaxed.metric("pitch.undershoot_mps") < 1e-6,
        "Model 2 moves the ZMP": relaxed.metric("pitch.zmp_peak_norm") > 0.05,
        "Model 2 accelerates harder": (relaxed.metric("pitch.peak_accel_g")
                                       > fixed.metric("pitch.peak_accel_g")),
    }
    for claim, holds in claims.items():
        print(f"{'ok  ' if holds else 'FAIL'} {claim}")
    return 0 if all(claims.values()) else 1


def main() -> int:
    """Parse ``--url`` and compare the presets on that server."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000", help="KDMR Tuner server")
    args = parser.parse_args()
    with Client(args.url) as kdmr:
        return compare(kdmr)


if __name__ == "__main__":
    sys.exit(main())
