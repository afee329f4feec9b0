"""A user's `ControlLaw` on the generic path against the same law compiled, and the shipped PD.

Simulates the paper's pick-and-place (the first ``--duration`` seconds) under
`examples/gravity_pd.py`'s `GravityPD` (its `feedforward` in numpy, the generic path),
`CompiledGravityPD` (the same law with `compiled_update`) and the shipped joint PD (compiled),
``--repeats`` times in turn in one process, and prints the median simulation wall time of each
and their ratios (docs/studies/performance.md, "A custom law, generic and compiled"):

    python benchmarks/custom_law.py [--duration 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from machine import describe  # benchmarks/machine.py (this script's directory)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "examples"))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds [s]")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    from gravity_pd import CompiledGravityPD, GravityPD

    from cdpr_drake import load_scenario, simulate
    from cdpr_drake.config import build_model

    print(describe())
    scenario = load_scenario(ROOT / "scenarios" / "cogiro_pick_and_place.yaml",
                             overrides=[f"{{duration: {args.duration}}}"])
    model = build_model(scenario)
    pose0 = scenario.trajectory[0].pose
    controllers = {"generic GravityPD": lambda: GravityPD(model, period=scenario.control_period, initial_pose=pose0),
                   "compiled GravityPD": lambda: CompiledGravityPD(model, period=scenario.control_period,
                                                                   initial_pose=pose0),
                   "shipped pd": lambda: "pd"}
    walls = {name: [] for name in controllers}
    for _ in range(args.repeats):
        for name, make in controllers.items():
            walls[name].append(simulate(scenario, controller=make()).wall_time_s)
    medians = {name: float(np.median(w)) for name, w in walls.items()}
    print(f"{args.duration:g} s simulated, medians of {args.repeats}:")
    for name, median in medians.items():
        print(f"  {name:20} {median:6.2f} s  (RTF {args.duration / median:5.2f}; runs "
              f"{', '.join(f'{w:.2f}' for w in walls[name])})")
    print(f"generic / compiled = {medians['generic GravityPD'] / medians['compiled GravityPD']:.2f}, "
          f"compiled / shipped pd = {medians['compiled GravityPD'] / medians['shipped pd']:.2f}")


if __name__ == "__main__":
    main()
