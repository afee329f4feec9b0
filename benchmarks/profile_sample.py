"""Where one 0.5 ms sample of the closed loop spends its time (cProfile), per controller.

Simulates the CoGiRo pick-and-place (`scenarios/cogiro_pick_and_place.yaml`) from ``--start``
for ``--duration`` seconds twice in one process: once plain (CPU microseconds per sample, the
figure that sets the real-time factor, median over ``--repeats`` segments) and once under
cProfile, whose per-function self time is printed in microseconds per sample (cProfile slows
Python code down, so those figures are relative: read them as shares).

    python benchmarks/profile_sample.py [--controller adaptive] [--start 18] [--duration 4]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from machine import describe  # benchmarks/machine.py (this script's directory)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cdpr_drake.experiment.diagram import make_diagram  # noqa: E402
from cdpr_drake.config import default_scenario_path, load_scenario  # noqa: E402

PERIOD = 5e-4


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--controller", default="adaptive")
    parser.add_argument("--start", type=float, default=18.0, help="simulated s before timing (default 18: the pick follows)")
    parser.add_argument("--duration", type=float, default=4.0, help="simulated s timed per segment")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--top", type=int, default=15)
    args = parser.parse_args()
    scenario = load_scenario(default_scenario_path())
    samples = args.duration / PERIOD

    def fresh():
        simulator = Simulator(make_diagram(scenario, controller=args.controller).diagram)
        simulator.Initialize()
        simulator.AdvanceTo(args.start)
        return simulator

    plain = []
    for _ in range(args.repeats):
        simulator = fresh()
        start = time.process_time()
        simulator.AdvanceTo(args.start + args.duration)
        plain.append((time.process_time() - start) / samples * 1e6)
    simulator = fresh()
    profile = cProfile.Profile()
    start = time.process_time()
    profile.enable()
    simulator.AdvanceTo(args.start + args.duration)
    profile.disable()
    profiled = (time.process_time() - start) / samples * 1e6

    print(describe())
    print(f"{args.controller}, {args.start:g}-{args.start + args.duration:g} s simulated: "
          f"{np.median(plain):.1f} us of CPU per sample (median of {args.repeats}: "
          f"{', '.join(f'{x:.1f}' for x in plain)}), RTF(cpu) {PERIOD * 1e6 / np.median(plain):.2f}")
    print(f"under cProfile: {profiled:.1f} us per sample; self time per sample:")
    stats = pstats.Stats(profile).stats
    rows = sorted(((tt, nc, func) for func, (_, nc, tt, _, _) in stats.items()), reverse=True)
    print(f"{'us/sample':>10} {'calls/sample':>13}  function")
    for tt, nc, (path, line, name) in rows[:args.top]:
        where = name if path == "~" else f"{Path(path).name}:{line}({name})"
        print(f"{tt / samples * 1e6:>10.1f} {nc / samples:>13.2f}  {where}")


if __name__ == "__main__":
    main()
