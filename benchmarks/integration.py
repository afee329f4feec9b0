"""What the integration alternatives of the CDPR plant cost, and what they change in Table I.

    .venv/bin/python benchmarks/integration.py                 # the 3 s short scenario
    .venv/bin/python benchmarks/integration.py --full          # ... and the paper's 60 s scenario
    .venv/bin/python benchmarks/integration.py --repeats 3 --controller feedforward

Variants: the discrete plant (time_step 5e-4, the default; and 2.5e-4) and the continuous plant
(time_step 0) under Drake's error-controlled RK3 at accuracy 1e-4 and 1e-6 (max step 5e-4, the
control period). For each: the median wall time of `simulate` over --repeats runs (the
Simulator's AdvanceTo only, diagram building excluded), its ratio to discrete 5e-4, the real-time
factor and the tracking metrics; then each metric's difference to the continuous 1e-6 run, the
reference. All variants are measured in one invocation, one after the other, on one core.

The short scenario is the one of tests/test_integration_accuracy.py (same text): 3 s, the 110 kg
pallet picked at 0.5 s and dropped at 2 s, a few waypoints of motion.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from cdpr_drake.config import default_scenario_path, load_scenario  # noqa: E402
from cdpr_drake.experiment.simulation import simulate  # noqa: E402
from cdpr_drake.results.metrics import COMPLETED  # noqa: E402

#: The short scenario of tests/test_integration_accuracy.py (an override of the paper's).
SHORT_SCENARIO = (Path(__file__).resolve().parent.parent / "tests" / "data"
                  / "short_pick_and_place.yaml").read_text()

VARIANTS = {
    "discrete 5e-4": ["plant: {time_step: 0.0005}"],
    "discrete 2.5e-4": ["plant: {time_step: 0.00025}"],
    "continuous RK3 1e-4": ["plant: {time_step: 0.0}", "simulator: {integration_scheme: runge_kutta3, "
                            "accuracy: 1.0e-4, max_step_size: 0.0005}"],
    "continuous RK3 1e-6": ["plant: {time_step: 0.0}", "simulator: {integration_scheme: runge_kutta3, "
                            "accuracy: 1.0e-6, max_step_size: 0.0005}"],
}
BASELINE, REFERENCE = "discrete 5e-4", "continuous RK3 1e-6"
METRICS = (("max_pte_mm", "max PTE mm", "{:.4f}"), ("rms_pte_mm", "RMS PTE mm", "{:.4f}"),
           ("max_ote_rad", "max OTE rad", "{:.4e}"), ("rms_ote_rad", "RMS OTE rad", "{:.4e}"))


def measure(scenario_text: list[str], controller: str, repeats: int, label: str) -> dict:
    """{variant: (median wall [s], all walls, metrics of the first run, status)} for one scenario."""
    out = {}
    for variant, overrides in VARIANTS.items():
        walls, metrics, status = [], None, "complete"
        for k in range(repeats):
            scenario = load_scenario(default_scenario_path(), overrides=[*scenario_text, *overrides])
            result = simulate(scenario, controller=controller)
            walls.append(result.wall_time_s)
            if result.status not in COMPLETED:
                status = f"{result.status}: {result.reason[:60]}"
            if metrics is None:
                metrics = result.metrics
            elif any(result.metrics[key] != metrics[key] for key, *_ in METRICS):
                status = "metrics differ between repeats"
            print(f"  [{label}] {variant:<22} run {k + 1}/{repeats}: {result.wall_time_s:7.2f} s "
                  f"({result.status})", file=sys.stderr, flush=True)
        out[variant] = (statistics.median(walls), walls, metrics, status, scenario.duration)
    return out


def print_table(title: str, rows: dict) -> None:
    base = rows[BASELINE][0]
    ref = rows[REFERENCE][2]
    print(f"\n{title}")
    head = f"{'variant':<22} {'wall s':>8} {'x base':>7} {'RT fac':>7} " + " ".join(
        f"{name:>12}" for _, name, _ in METRICS) + "  status"
    print(head)
    print("-" * len(head))
    for variant, (wall, _, metrics, status, duration) in rows.items():
        print(f"{variant:<22} {wall:8.2f} {wall / base:7.2f} {duration / wall:7.2f} " + " ".join(
            f"{fmt.format(metrics[key]):>12}" for key, _, fmt in METRICS) + f"  {status}")
    print(f"difference to {REFERENCE} (%):")
    for variant, (_, _, metrics, _, _) in rows.items():
        print(f"{variant:<22} {'':>8} {'':>7} {'':>7} " + " ".join(
            f"{100 * (metrics[key] - ref[key]) / ref[key]:>+12.3f}" for key, *_ in METRICS))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--full", action="store_true", help="also the paper's 60 s scenario (slow)")
    parser.add_argument("--repeats", type=int, default=1, help="runs per variant (median wall time)")
    parser.add_argument("--controller", default="adaptive", help="scenario controller name")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats: at least 1")
    start = time.perf_counter()
    print(f"integration benchmark: controller {args.controller}, median of {args.repeats} run(s); "
          f"load average at start {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print_table("short scenario (3 s, pallet picked at 0.5 s, dropped at 2 s)",
                measure([SHORT_SCENARIO], args.controller, args.repeats, "short"))
    if args.full:
        print_table("paper scenario (60 s, scenarios/cogiro_pick_and_place.yaml)",
                    measure([], args.controller, args.repeats, "full"))
    print(f"\ntotal {time.perf_counter() - start:.0f} s; load average at end {os.getloadavg()[0]:.2f} "
          "(other processes on the machine inflate the wall times)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
