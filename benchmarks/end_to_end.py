"""End-to-end cost of the CoGiRo pick-and-place: wall time, real-time factor, event counts,
scaling with simulated duration and logging period, peak memory.

Each measurement runs in a fresh subprocess (Python LeafSystems are never freed, and the peak
resident memory of a run is only measurable per process). Medians over ``--repeats``. Besides
the wall time, the CPU time of the simulating process (``cpu s``, RTF(cpu) = simulated / CPU
seconds): on a shared machine the wall time also counts the other processes' time slices.
The header names the machine (CPU model, cores) and its load average before the runs.

    python benchmarks/end_to_end.py                  # 60 s run per controller
    python benchmarks/end_to_end.py --scaling        # + adaptive at 10, 30, 60, 120 s
    python benchmarks/end_to_end.py --logging        # + adaptive 60 s at 0.5, 1, 5, 20 ms logs
    python benchmarks/end_to_end.py --realistic      # + each controller on cogiro_realistic.yaml,
                                                     #   and its RTF over the rigid run's
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

from machine import describe  # benchmarks/machine.py (this script's directory)

CHILD = r"""
import json, resource, sys, time
start = time.perf_counter()
import cdpr_drake.kinematics  # the compiled kernels: loaded from numba's cache (or compiled)
import_s = time.perf_counter() - start
from pydrake.systems.analysis import Simulator
from cdpr_drake.experiment.diagram import make_diagram
from cdpr_drake.config import default_scenario_path, load_scenario
name, duration, logging_period = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
scenario = load_scenario(sys.argv[4] or default_scenario_path(), overrides=[
    f"{{duration: {duration}, logging_period: {logging_period}}}"])
handles = make_diagram(scenario, controller=name)
simulator = Simulator(handles.diagram)
simulator.Initialize()
start, cpu_start = time.perf_counter(), time.process_time()
simulator.AdvanceTo(duration)
wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "import_s": import_s,
                  "discrete_updates": simulator.get_num_discrete_updates(),
                  "steps": simulator.get_num_steps_taken(),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


#: The realistic plant's scenario (`--realistic`).
REALISTIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenarios", "cogiro_realistic.yaml")


def run(name: str, duration: float, logging_period: float, repeats: int, scenario: str = "") -> dict:
    rows = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", CHILD, name, str(duration), str(logging_period), scenario],
                             capture_output=True, text=True, check=True).stdout
        rows.append(json.loads(out.strip().splitlines()[-1]))
    wall = float(np.median([r["wall_s"] for r in rows]))
    cpu = float(np.median([r["cpu_s"] for r in rows]))
    return {"controller": name + (" (realistic)" if scenario else ""), "duration_s": duration, "logging_s": logging_period, "wall_s": wall,
            "rtf": duration / wall, "cpu_s": cpu, "rtf_cpu": duration / cpu,
            "import_s": float(np.median([r["import_s"] for r in rows])),
            "updates_per_sim_s": rows[0]["discrete_updates"] / duration,
            "peak_rss_mb": max(r["peak_rss_mb"] for r in rows)}


def show(rows: list[dict]) -> None:
    print(f"{'controller':<24}{'sim s':>7}{'log ms':>8}{'wall s':>9}{'RTF':>7}{'cpu s':>8}"
          f"{'RTF(cpu)':>9}{'import s':>9}{'events/sim s':>14}{'peak MB':>9}")
    for r in rows:
        print(f"{r['controller']:<24}{r['duration_s']:>7.0f}{1e3 * r['logging_s']:>8.1f}{r['wall_s']:>9.2f}"
              f"{r['rtf']:>7.2f}{r['cpu_s']:>8.2f}{r['rtf_cpu']:>9.2f}{r['import_s']:>9.2f}"
              f"{r['updates_per_sim_s']:>14.0f}{r['peak_rss_mb']:>9.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--scaling", action="store_true")
    parser.add_argument("--logging", action="store_true")
    parser.add_argument("--realistic", action="store_true")
    args = parser.parse_args()
    print(describe())
    names = ("pd", "feedforward", "adaptive")
    rows = [run(n, args.duration, 1e-3, args.repeats) for n in names]
    show(rows)
    if args.realistic:
        realistic = [run(n, args.duration, 1e-3, args.repeats, REALISTIC) for n in names]
        print("\nthe realistic plant (elastic cables, capstan, sensors, encoders with delay)")
        show(realistic)
        for rigid, real in zip(rows, realistic):
            print(f"{real['controller']:<24} RTF / rigid RTF = {real['rtf'] / rigid['rtf']:.2f}, "
                  f"RTF(cpu) / rigid RTF(cpu) = {real['rtf_cpu'] / rigid['rtf_cpu']:.2f}")
    if args.scaling:
        scaling = [run("adaptive", d, 1e-3, args.repeats) for d in (10.0, 30.0, 60.0, 120.0)]
        print("\nscaling with simulated duration (adaptive)")
        show(scaling)
        by = {r["duration_s"]: r["wall_s"] for r in scaling}
        cpu = {r["duration_s"]: r["cpu_s"] for r in scaling}
        print(f"wall(120 s) / wall(60 s) = {by[120.0] / by[60.0]:.2f}, cpu(120 s) / cpu(60 s) = "
              f"{cpu[120.0] / cpu[60.0]:.2f} (linear: 2.00)")
    print(f"load average after the runs: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.logging:
        logging = [run("adaptive", args.duration, p, args.repeats) for p in (5e-4, 1e-3, 5e-3, 2e-2)]
        print("\nscaling with logging period (adaptive)")
        show(logging)


if __name__ == "__main__":
    main()
