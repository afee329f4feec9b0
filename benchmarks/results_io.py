"""What writing a results folder costs, by format: the choices behind `report.write_logs`.

Simulates the adaptive 60 s pick-and-place once, then writes its logs in memory (no disk) as
.npz at every logged sample (1 ms) and at every 5th (5 ms, the default), float64 and float32,
every member stored, every member deflated at zlib levels 1 and 6, and (the default,
`report.NPZ_DEFLATE_RATIO`) only the members a sample of which deflates by 1.5x or more, and
signals.csv; median of 3 timings each, and the size. float32 halves the size but is not the run any more (7 digits of a 3 m position
leave 0.3 um, and the tracking errors are differences of such positions); float64 keeps the
logged values bitwise.

    python benchmarks/results_io.py
"""

from __future__ import annotations

import time

import numpy as np

from machine import describe  # benchmarks/machine.py (this script's directory)


def median_time(function, repeats: int = 3):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result


def main() -> None:
    from cdpr_drake.results import report
    from cdpr_drake.config import default_scenario_path, load_scenario
    from cdpr_drake.experiment.simulation import simulate
    print(describe())
    scenario = load_scenario(default_scenario_path())
    run = simulate(scenario, controller="adaptive")
    print(f"adaptive {scenario.duration:g} s: {len(run.logs['pose'][0])} samples of "
          f"{sum(v.shape[1] for _, v in run.logs.values())} columns, simulated in {run.wall_time_s:.1f} s\n")
    print(f"{'samples':>8} {'dtype':>8} {'zlib':>5} {'members':>9} {'MB':>7} {'write s':>8}")
    for full in (True, False):
        rows = report.saved_rows(len(run.logs["pose"][0]), scenario.logging_period, full=full)
        for dtype in (np.float64, np.float32):
            arrays = {}
            for name, (t, values) in run.logs.items():
                arrays[f"{name}_t"], arrays[name] = t[rows], values[rows].astype(dtype)
            for level, ratio, members in ((0, 0.0, "none"), (1, 0.0, "all"), (6, 0.0, "all"),
                                          (report.NPZ_COMPRESSION, report.NPZ_DEFLATE_RATIO, "sampled")):
                seconds, data = median_time(lambda: report.npz_bytes(arrays, level, ratio))
                print(f"{len(rows):>8} {np.dtype(dtype).name:>8} {level:>5} {members:>9} "
                      f"{len(data) / 1e6:>7.2f} {seconds:>8.3f}")
        picked = {name: (t[rows], values[rows]) for name, (t, values) in run.logs.items()}
        seconds, text = median_time(lambda: report.signals_csv(picked))
        print(f"{len(rows):>8} {'csv':>8} {'-':>5} {'-':>9} {len(text) / 1e6:>7.2f} {seconds:>8.3f}")
    print()


if __name__ == "__main__":
    main()
