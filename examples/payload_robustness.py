"""How robust is the paper's Model 1 stop to the payload the arm carries? A robustness study.

    python examples/payload_robustness.py [--url http://127.0.0.1:8000] [--samples 64]

Runs the Fig. 5 (left) stop — Model 1, 3.5 m/s at 1 s — under payloads drawn uniformly from
0 to 10 kg (``arm.payload_kg``; the pendulum's mass and length follow the payload), every
member running the Model 1 gain designed for the nominal 6 kg (the study's default
``gains: nominal``: the controller is not told the payload), as one robustness study on the
server's Dask cluster (the Python client's ``study`` with a progress line), then prints per
metric the mean, p5, p50, p95 and worst case, the probability of each violation, and which
way the payload drives each metric (the standardized regression coefficient). Exits 1 if any
member tipped over or exceeded the supply voltage.
"""

from __future__ import annotations

import argparse
import sys

from kdmr_client import Client
from server.studies.schemas import StudyResponse

METRICS = ("pitch.peak_accel_g", "pitch.zmp_floor_margin_min_norm", "arm.zmp_floor_margin_min_norm",
           "arm.ee_error_peak_x_m", "arm.voltage_peak_v")


def spec(samples: int) -> dict[str, object]:
    """The study: the Fig. 5 left stop under a uniform payload of 0 to 10 kg."""
    return {"kind": "robustness", "base": {"preset": "paper-fig5-left", "duration_s": 4.0},
            "samples": samples, "seed": 7,
            "uncertain": [{"path": "arm.payload_kg", "dist": "uniform", "low": 0.0,
                           "high": 10.0}]}


def report(study: StudyResponse) -> int:
    """Print the statistics and violations; the exit status (0: no member tipped or overran)."""
    print(f"\nstudy {study.id}: {study.status}, {study.progress.done} members, "
          f"{study.elapsed_s:.1f} s   {study.share_url}")
    print(f"{'metric':<34}" + "".join(f"{c:>10}" for c in ("mean", "p5", "p50", "p95", "worst")))
    for name in METRICS:
        row = study.summary.get(name, {})
        print(f"{name:<34}" + "".join(f"{row.get(c, float('nan')):>10.4g}"
                                      for c in ("mean", "p5", "p50", "p95", "worst")))
    print("\nviolations: " + ", ".join(f"{k} {v:.0%}" for k, v in study.violations.items()))
    for name in METRICS:
        src = (study.sensitivity or {}).get(name, {}).get("src", {}).get("arm.payload_kg")
        if src is not None:
            print(f"payload drives {name}: SRC {src:+.2f}")
    bad = study.violations.get("tipover", 0.0) + study.violations.get("voltage_limit", 0.0)
    return 1 if study.status != "done" or bad > 0 else 0


def main() -> None:
    """Post the study, follow it, print the answer."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--samples", type=int, default=64)
    args = parser.parse_args()
    with Client(args.url) as kdmr:
        study = kdmr.study(spec(args.samples), progress=lambda s: print(
            f"\r{s.status} {s.progress.done}/{s.progress.total}", end="", flush=True))
    sys.exit(report(study))


if __name__ == "__main__":
    main()
