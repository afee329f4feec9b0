"""Sweep throughput (runs per minute) with 1 and 2 local worker processes, in one invocation.

    .venv/bin/python benchmarks/sweep_throughput.py [--runs 16] [--duration 5.0] [--once]

The same small sweep (the shipped payload sweep's robot and controllers, `--duration` s per run,
`--runs` runs over payload mass x controller) runs through `run_sweep` with the default
spawned process pool (workers recycled every 4 runs) with 1, 2, 2 and 1 workers (ABBA, so a
drifting load from other processes weighs on both alike; --once: 1 then 2), and the two
measurements of each are averaged. Throughput is runs over the time from the call to the last
run's row written, so worker start-up (importing pydrake) counts; the summary and plot written
after the last run (about 1.5 s whatever the number of workers) are reported apart.

Other processes share the machine: for each phase the script reports the load average and the
CPU the rest of the machine used meanwhile (busy time in /proc/stat minus this process tree's),
in cores (a speed-up below 2 with the other processes using a core says more about them than
about the sweep), and the CPU seconds per run, which do not depend on that load: equal with 1
and 2 workers means the workers do not slow each other down.
"""

import argparse
import dataclasses
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cdpr_drake.config.scenario import SweepConfig  # noqa: E402
from cdpr_drake.experiment.sweep_runner import run_sweep  # noqa: E402
from cdpr_drake.config import load_scenario  # noqa: E402
from cdpr_drake.results.metrics import COMPLETED  # noqa: E402

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "cogiro_payload_sweep.yaml"
MASSES = [0.0, 50.0, 110.0, 200.0, 300.0, 25.0, 75.0, 150.0]


def machine_busy_s() -> float:
    """CPU seconds all processors spent busy since boot (/proc/stat; NaN elsewhere)."""
    try:
        fields = [float(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except OSError:
        return float("nan")
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def own_cpu_s() -> float:
    """CPU seconds of this process and its reaped children (the pool's workers, once shut down)."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        total += usage.ru_utime + usage.ru_stime
    return total


def measure(scenario, workers: int) -> dict:
    load_before = os.getloadavg()[0]
    busy0, own0 = machine_busy_s(), own_cpu_s()
    last = []
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        result = run_sweep(scenario, out, workers=workers, progress=False,
                                 on_row=lambda row: last.append(time.perf_counter()))
        total = time.perf_counter() - start  # run_sweep has shut its pool down: children reaped
    wall = last[-1] - start
    busy, own = machine_busy_s() - busy0, own_cpu_s() - own0
    bad = [r for r in result.rows if r["status"] not in COMPLETED]
    if bad:
        raise SystemExit(f"benchmark runs failed: {bad[0]['reason']}")
    return {"workers": workers, "runs": len(result.rows), "wall_s": wall,
            "runs_per_min": 60.0 * len(result.rows) / wall, "summary_s": total - wall,
            "mean_run_wall_s": sum(r["wall_time_s"] for r in result.rows) / len(result.rows),
            "own_cores": own / total, "other_cores": max(0.0, busy - own) / total,
            "cpu_per_run_s": own / len(result.rows),
            "load_before": load_before, "load_after": os.getloadavg()[0]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=16,
                        help="runs per measurement, a multiple of 8 up to 16: with workers replaced "
                             "every 4 runs, 1 and 2 workers then start equally many processes per run")
    parser.add_argument("--duration", type=float, default=5.0,
                        help="simulated seconds per run (5: the shipped payload sweep's runs)")
    parser.add_argument("--once", action="store_true", help="measure 1 then 2 workers (not ABBA)")
    args = parser.parse_args(argv)
    if not (args.runs in (8, 16)):
        parser.error("--runs: 8 or 16")
    base = load_scenario(SCENARIO)
    scenario = dataclasses.replace(base, duration=args.duration, sweep=SweepConfig(
        grid={"payload.mass": MASSES[:args.runs // 2], "controller": ["pd", "adaptive"]}))
    print(f"sweep_throughput: {args.runs} runs of {args.duration} s simulated (payload mass x "
          f"{{pd, adaptive}}), {os.cpu_count()} CPUs, load average {os.getloadavg()}")
    order = [1, 2] if args.once else [1, 2, 2, 1]
    results = []
    for workers in order:
        r = measure(scenario, workers)
        results.append(r)
        print(f"  {workers} worker{'s' if workers > 1 else ' '}: {r['runs_per_min']:6.1f} runs/min "
              f"({r['runs']} runs in {r['wall_s']:5.1f} s, {r['mean_run_wall_s']:.2f} s per run, "
              f"then {r['summary_s']:.1f} s summary); {r['cpu_per_run_s']:.2f} CPU s per run; "
              f"this sweep used {r['own_cores']:.2f} cores, other processes {r['other_cores']:.2f} "
              f"cores; load average {r['load_before']:.2f} -> {r['load_after']:.2f}")

    def mean(workers, key):
        values = [r[key] for r in results if r["workers"] == workers]
        return sum(values) / len(values)
    ratio = mean(2, "runs_per_min") / mean(1, "runs_per_min")
    others = max(mean(1, "other_cores"), mean(2, "other_cores"))
    verdict = "met" if ratio >= 1.8 else "NOT met"
    print(f"  speed-up with 2 workers: {ratio:.2f}x (target >= 1.8x: {verdict}; other processes "
          f"used up to {others:.2f} of the {os.cpu_count()} cores meanwhile); CPU per run with 2 "
          f"workers / with 1: {mean(2, 'cpu_per_run_s') / mean(1, 'cpu_per_run_s'):.2f} "
          "(1.00: the workers do not slow each other)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
