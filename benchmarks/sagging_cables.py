"""Straight elastic against sagging (catenary) cables on the realistic scenario, from two
`cdpr-drake compare` folders: every Table I cell (true pose and encoder estimate) of the four
controllers with its relative change, the minimum tension, the real-time factors and their
ratio, the catenary's solver counts, and the adaptive laws' mass estimates (means over the 4 s
before the pick, the 4 s before the drop, the last 5 s; as `studies.paper_fit.held_out`).

    cdpr-drake compare scenarios/cogiro_realistic.yaml --out results/straight
    cdpr-drake compare scenarios/cogiro_realistic.yaml --out results/catenary --scenario-text \\
        '{plant: {cables: !ElasticCatenaryCables {axial_stiffness: [2.5e5], damping: [1.0e-2],
          drum_side_length: [5.0], linear_mass: [0.064]}}}'
    python benchmarks/sagging_cables.py results/straight results/catenary
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

CONTROLLERS = ("pd", "feedforward", "adaptive", "composite")
TABLE_I = ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad",
           "est_max_pte_mm", "est_rms_pte_mm", "est_max_ote_rad", "est_rms_ote_rad")
#: (label, start, end) [s] of the mass-estimate windows of the shipped scenario (pick 19 s, drop 40 s)
WINDOWS = (("unloaded, before the pick", 15.0, 19.0), ("loaded, before the drop", 36.0, 40.0),
           ("unloaded, last 5 s", 55.0, 60.1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("straight", type=Path)
    parser.add_argument("catenary", type=Path)
    args = parser.parse_args()
    runs = {name: {c: json.loads((folder / c / "metrics.json").read_text()) for c in CONTROLLERS}
            for name, folder in (("straight", args.straight), ("catenary", args.catenary))}
    print("| controller | metric | straight | catenary | change |\n|---|---|---|---|---|")
    worst = 0.0
    for c in CONTROLLERS:
        a, b = runs["straight"][c], runs["catenary"][c]
        for key in TABLE_I + ("min_tension_n",):
            change = (b[key] - a[key]) / abs(a[key])
            worst = max(worst, abs(change)) if key in TABLE_I else worst
            print(f"| {c} | {key} | {a[key]:.4g} | {b[key]:.4g} | {100 * change:+.2f} % |")
    print(f"\nlargest Table I change: {100 * worst:.2f} %\n")
    for c in CONTROLLERS:
        a, b = runs["straight"][c], runs["catenary"][c]
        print(f"{c}: real-time factor {a['real_time_factor']:.3f} straight, {b['real_time_factor']:.3f} catenary "
              f"(ratio {b['real_time_factor'] / a['real_time_factor']:.2f}); slack samples {a['slack_events']}, "
              f"{b['slack_events']}; catenary solver: {b['plant_solver_failures']} failures, "
              f"{b['plant_solver_iterations']} iterations, at most {b['plant_solver_max_iterations']} in one solve")
    for c in ("adaptive", "composite"):
        for name, folder in (("straight", args.straight), ("catenary", args.catenary)):
            logs = np.load(folder / c / "logs.npz")
            t, theta = logs["parameter_estimates_t"], logs["parameter_estimates"]
            mass = theta[:, 2 * logs["q"].shape[1]]
            print(f"{c}, {name}: mass estimate " + ", ".join(
                f"{label} {mass[(t >= lo) & (t < hi)].mean():.2f} kg" for label, lo, hi in WINDOWS))


if __name__ == "__main__":
    main()
