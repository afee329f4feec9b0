"""How well a plant's encoder lengths fit the controllers' rigid model: the RMS residual of the
forward kinematics at every logged sample, the figure behind `systems.controller`'s
FK_RESIDUAL_TOLERANCE (1 cm) against `kinematics.FK_RESIDUAL_TOLERANCE` (1e-6 m).

Simulates SCENARIO with one controller, then solves the forward kinematics of the logged motor
angles (l = l0 - r q, eq. 1) on the controllers' nominal model from the previous sample's pose,
and prints the median, p95 and largest RMS residual [mm] and the share of samples above each
tolerance.

    python benchmarks/fk_residuals.py [SCENARIO] [--controller pd] [--duration 60]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cdpr_drake import kinematics  # noqa: E402
from cdpr_drake.config import build_model, load_scenario  # noqa: E402
from cdpr_drake.experiment import simulate  # noqa: E402
from cdpr_drake.systems.controller import FK_RESIDUAL_TOLERANCE  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/cogiro_realistic.yaml")
    parser.add_argument("--controller", default="pd")
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, overrides=[f"{{duration: {args.duration}}}"])
    run = simulate(scenario, controller=args.controller)
    model = build_model(scenario)
    _, q = run.logs["q"]
    lengths = model.reference_lengths - model.winch_ratios * q
    pose = np.array(run.logs["pose"][1][0], dtype=float)   # the true start: a first guess
    residuals = np.empty(len(q))
    for k, l in enumerate(lengths):
        fk = kinematics.forward_kinematics(model, l, pose, residual_tolerance=np.inf)
        residuals[k], pose = fk.residual, fk.pose
    mm = 1e3 * residuals
    print(f"{args.scenario}, {args.controller}, {args.duration:g} s, {len(mm)} samples: RMS residual "
          f"median {np.median(mm):.3g} mm, p95 {np.percentile(mm, 95):.3g} mm, max {mm.max():.3g} mm; "
          + ", ".join(f"above {tol:g} m: {100 * np.mean(residuals > tol):.1f} %"
                      for tol in (kinematics.FK_RESIDUAL_TOLERANCE, FK_RESIDUAL_TOLERANCE)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
