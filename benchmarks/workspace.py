"""Benchmark and validation of the wrench-feasible workspace (`cdpr_drake.workspace`) of CoGiRo.

Speed, in one run (the machine line first: compare figures across machines through it):
  * ``feasible``: pose-wrench verdicts on one core, each the wrench matrix and the compiled
    polygon verdict, for --poses random poses over the whole frame (|angles| <= 0.3 rad) and
    random wrenches (the platform with 0-300 kg 0.3 m under P, plus +-200 N / N m);
  * ``analyze`` on one core: the grid at a 0.25 m step for 0-110 kg (2 wrenches a pose), and
    the same with a box of dynamic wrenches (+-50 N, +-20 N m on every axis: 128 wrenches);
  * ``analyze`` with --workers processes of the sweep's pool on the dynamic case (the pool,
    started once, also runs the convergence grids).
  Checks per minute = pose-wrench verdicts (poses x required wrenches) / wall time; the grid's
  figure also includes its capacity-margin and largest-payload LPs.

Validation:
  * the verdicts of ``feasible`` on the --poses cases against brute force (`tension.distribute`
    method "brute_force": every crossing of the 2m bound lines): the number of mismatches;
  * the volume of CoGiRo's static workspace (orientation 0) with no payload, 110 kg and 300 kg
    (the paper's pallet COM, 0.3 m under P) as the grid is refined (--steps), with the figure
    docs/workspace_convergence.png, and the slices docs/workspace_z{1.50,4.00}_{0,110,300}kg.png
    (a 5 cm grid at the path's pick height and at 4 m).

    .venv/bin/python benchmarks/workspace.py [--poses 10000] [--workers 2] [--docs docs]
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from machine import describe  # noqa: E402  (benchmarks/machine.py, this script's directory)

from cdpr_drake import cogiro, tension, workspace  # noqa: E402
from cdpr_drake.studies import workspace_results  # noqa: E402
from cdpr_drake.experiment.sweep_runner import process_pool  # noqa: E402
from cdpr_drake.kinematics import wrench_matrix  # noqa: E402

LOAD_COM = (0.0, 0.0, -0.3)
MASSES = (0.0, 110.0, 300.0)
SLICES = (1.5, 4.0)     # the path's pick height; high up, where the payload matters


def random_cases(model, count: int, seed: int):
    rng = np.random.default_rng(seed)
    poses = np.column_stack((rng.uniform(-7.4, 7.4, count), rng.uniform(-5.5, 5.5, count),
                             rng.uniform(0.0, 5.4, count), rng.uniform(-0.3, 0.3, (count, 3))))
    wrenches = np.array([workspace.static_wrench(model, p, rng.uniform(0.0, 300.0), LOAD_COM)[0]
                         for p in poses]) + rng.uniform(-200.0, 200.0, (count, 6))
    return poses, wrenches


def rate(checks: int, seconds: float) -> str:
    return f"{checks / seconds * 60 / 1e6:6.1f} M checks/min ({seconds / checks * 1e6:.2f} us each)"


def convergence_figure(steps, volumes: dict, path: Path) -> None:
    from cdpr_drake.results.plots import _figure, _save
    fig = _figure(6.4, 4.0)
    ax = fig.add_subplot()
    for mass, v in volumes.items():
        ax.plot(steps, v, "o-", label=f"payload {mass:g} kg")
    ax.set_xlabel("grid step h [m]")
    ax.set_ylabel("wrench-feasible volume [m³]")
    ax.set_title("CoGiRo static workspace (orientation 0, t in [0, 5000] N):\n"
                 "volume of the feasible points' cells as the grid is refined", fontsize=10)
    ax.invert_xaxis()
    ax.grid(alpha=0.3)
    ax.legend()
    _save(fig, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--poses", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=2013)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--steps", type=float, nargs="+", default=[0.5, 0.4, 0.3, 0.25, 0.2, 0.15, 0.1, 0.075])
    parser.add_argument("--docs", type=Path, help="write the README's figures into this folder")
    args = parser.parse_args(argv)
    print(describe())
    model = cogiro()

    poses, wrenches = random_cases(model, args.poses, args.seed)
    workspace.feasible(model, poses[:10], wrenches[:10])          # warm-up (kernel load)
    start = time.perf_counter()
    verdict = workspace.feasible(model, poses, wrenches)
    seconds = time.perf_counter() - start
    print(f"\nfeasible(), one core, {len(poses)} random pose-wrench pairs: {rate(len(poses), seconds)}; "
          f"{verdict.sum()} feasible")

    static = workspace.RequiredWrenches((0.0, 110.0), LOAD_COM)
    dynamic = workspace.RequiredWrenches((0.0, 110.0), LOAD_COM, (50.0, 50.0, 50.0, 20.0, 20.0, 20.0))
    workspace.analyze(model, step=2.0, required=dynamic)          # warm-up
    pool = process_pool(args.workers, max_tasks_per_child=1_000_000)
    for name, required, workers in (("static 0-110 kg", static, 1), ("dynamic box", dynamic, 1),
                                    ("dynamic box", dynamic, args.workers)):
        r = workspace.analyze(model, step=0.25, required=required,
                              executor=pool if workers > 1 else None)
        print(f"analyze(), {workers} process{'es' if workers > 1 else ''}, {name}: {r.done.sum()} "
              f"positions x {required.count} wrenches in {r.wall_time_s:.2f} s: "
              f"{rate(r.checks, r.wall_time_s)}; volume {r.volume:.2f} m^3, "
              f"LP failures {r.lp_failures}, unusable poses {r.unusable}")

    start = time.perf_counter()
    brute = np.array([tension.distribute(wrench_matrix(model, p), f, model.tension_min,
                                         model.tension_max, "brute_force").feasible
                      for p, f in zip(poses, wrenches)])
    print(f"\nvalidation: feasible() vs brute force on {len(poses)} random pose-wrench pairs: "
          f"{int((brute != verdict).sum())} mismatches ({brute.sum()} feasible; brute force "
          f"{(time.perf_counter() - start) / len(poses) * 1e6:.0f} us a case)")

    volumes = {mass: [] for mass in MASSES}
    print("\nvolume [m^3] of CoGiRo's static workspace (orientation 0) as the grid is refined:")
    print(f"{'step m':>7}  " + "  ".join(f"{m:>8g} kg" for m in MASSES) + "   positions  seconds")
    for step in args.steps:
        row = []
        for mass in MASSES:
            r = workspace.analyze(model, step=step, executor=pool,
                                  required=workspace.RequiredWrenches((mass, mass), LOAD_COM))
            volumes[mass].append(r.volume)
            row.append(r)
        print(f"{step:7.3f}  " + "  ".join(f"{r.volume:11.2f}" for r in row)
              + f"  {row[0].done.size:10d}  {sum(r.wall_time_s for r in row):7.1f}")
    finest = {m: v[-1] for m, v in volumes.items()}
    print("change from the previous step [%]: " + "; ".join(
        f"{m:g} kg " + " ".join(f"{100 * (b - a) / a:+.2f}" for a, b in zip(v, v[1:]))
        for m, v in volumes.items()))
    print(f"at {args.steps[-1]:g} m: " + ", ".join(f"{m:g} kg {v:.1f} m^3" for m, v in finest.items())
          + f"; the frame's box is {np.prod(np.ptp(np.array(workspace.frame_box(model)), axis=0)):.1f} m^3")

    pool.shutdown(wait=True)
    if args.docs:
        args.docs.mkdir(parents=True, exist_ok=True)
        convergence_figure(args.steps, volumes, args.docs / "workspace_convergence.png")
        low, high = workspace.frame_box(model)
        from cdpr_drake.config import default_scenario_path, load_scenario
        path = workspace_results.path_positions(load_scenario(default_scenario_path()))
        for mass, height in itertools.product(MASSES, SLICES):
            required = workspace.RequiredWrenches((mass, mass), LOAD_COM)
            cut = workspace.analyze(model, step=0.05, required=required,
                                    box=((low[0], low[1], height), (high[0], high[1], height)))
            load = f"a {mass:g} kg payload 0.3 m under P" if mass else "no payload"
            workspace_results.plot_slice(model, cut, path,
                                 args.docs / f"workspace_z{height:.2f}_{mass:g}kg.png",
                                 title=f"CoGiRo static workspace, {load}")
        print(f"figures in {args.docs}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
