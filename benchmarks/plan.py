"""Benchmark of `cdpr-drake plan` on the shipped pick-and-place (its 5 moves, the default grid).

Prints the machine line, then, warm (after one untimed plan that loads the compiled kernels and
imports toppra), the median over --repeats of the wall and CPU time of the planner itself
(`studies.plan.plan_moves`: per move the rows on the grid, the check at rest, the shortest
minimum-jerk duration and TOPP-RA), and once each the convex check of the bound and the
re-evaluation on the 10x grid. One process, one thread: on a machine shared with other work the
CPU time is the steadier figure (wall = CPU on an idle core).

    .venv/bin/python benchmarks/plan.py [--repeats 5] [--grid 200]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import describe  # noqa: E402  (benchmarks/machine.py, this script's directory)

from cdpr_drake.config import build_model, default_scenario_path, load_scenario  # noqa: E402
from cdpr_drake.studies import plan  # noqa: E402


def timed(function):
    wall, cpu = time.perf_counter(), time.process_time()
    result = function()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--grid", type=int, default=plan.DEFAULT_GRID)
    args = parser.parse_args()
    print(describe(), flush=True)
    scenario = load_scenario(default_scenario_path())
    model = build_model(scenario)
    run = lambda: plan.plan_moves(scenario, model, margin=plan.DEFAULT_MARGIN, grid=args.grid)  # noqa: E731
    run()
    walls, cpus = [], []
    for _ in range(args.repeats):
        moves, wall, cpu = timed(run)
        walls.append(wall)
        cpus.append(cpu)
    print(f"plan_moves ({len(moves)} moves, grid {args.grid}, margin {plan.DEFAULT_MARGIN:g} N): "
          f"median wall {statistics.median(walls):.2f} s, CPU {statistics.median(cpus):.2f} s "
          f"over {args.repeats} runs (wall {min(walls):.2f}-{max(walls):.2f} s)")
    result, wall, cpu = timed(lambda: plan.plan(scenario, grid=args.grid))
    print("plan (everything `cdpr-drake plan` computes, one run): wall "
          f"{wall:.2f} s, CPU {cpu:.2f} s; of it " + ", ".join(
              f"{k} {v:.2f} s" for k, v in result.wall_time_s.items()) + " (wall)")


if __name__ == "__main__":
    main()
