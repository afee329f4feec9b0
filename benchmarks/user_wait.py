"""How long a user waits, against how long the simulation takes (issue targets, one run).

Measures from the outside, as a user would with a stopwatch, the process wall time of

- ``cdpr-drake simulate scenarios/cogiro_pick_and_place.yaml --controller adaptive --out DIR``
  against the ``wall_time_s`` (the simulation alone) its metrics.json records: target <= 1.25x;
- ``cdpr-drake compare scenarios/cogiro_pick_and_place.yaml --out DIR`` (what ``make demo`` runs,
  warm: the environment exists and the kernels are compiled) against the sum of its runs'
  ``wall_time_s`` (the scenario's four controllers): target <= 1.3x;

and the size of each results folder (target <= 20 MB for a 60 s run). Both commands run
``--repeats`` times, alternating, after one unmeasured warm-up (numba's cache, the OS's file
cache); medians, and the ratio of each pair measured together. On a shared machine every
figure moves with the load; the ratios of one run are what compares.

    python benchmarks/user_wait.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from machine import describe  # benchmarks/machine.py (this script's directory)

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = str(ROOT / "scenarios" / "cogiro_pick_and_place.yaml")
COMMAND = [sys.executable, "-m", "cdpr_drake.cli"]


def timed(argv) -> float:
    """Process wall time [s] of one command, its output discarded (as a pipe would)."""
    start = time.perf_counter()
    subprocess.run(COMMAND + argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return time.perf_counter() - start


def wall(folder: Path) -> float:
    return json.loads((folder / "metrics.json").read_text())["wall_time_s"]


def size_mb(folder: Path) -> float:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file()) / 1e6


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    print(describe())
    scratch = Path(tempfile.mkdtemp(prefix="user_wait_"))
    try:
        timed(["simulate", SCENARIO, "--scenario-text", "{duration: 1.0}", "--out", str(scratch / "warm")])
        rows = []
        for k in range(args.repeats):
            one, many = scratch / f"simulate{k}", scratch / f"compare{k}"
            process_one = timed(["simulate", SCENARIO, "--controller", "adaptive", "--out", str(one)])
            process_many = timed(["compare", SCENARIO, "--out", str(many)])
            names = json.loads((many / "compare.json").read_text())
            rows.append((process_one, wall(one), process_many, sum(wall(many / n) for n in names),
                         size_mb(one), max(size_mb(many / n) for n in names), size_mb(many)))
        print(f"\n{'':4}{'simulate s':>11}{'its sim s':>10}{'ratio':>7}   {'compare s':>10}"
              f"{'its sims s':>11}{'ratio':>7}   {'folder MB':>9}{'largest of compare':>19}{'compare MB':>11}")
        for k, (p1, s1, p3, s3, f1, f3, fall) in enumerate(rows):
            print(f"{k:<4}{p1:>11.2f}{s1:>10.2f}{p1 / s1:>7.3f}   {p3:>10.2f}{s3:>11.2f}{p3 / s3:>7.3f}"
                  f"   {f1:>9.1f}{f3:>19.1f}{fall:>11.1f}")
        r = np.array(rows)
        print(f"{'med':<4}{np.median(r[:, 0]):>11.2f}{np.median(r[:, 1]):>10.2f}"
              f"{np.median(r[:, 0] / r[:, 1]):>7.3f}   {np.median(r[:, 2]):>10.2f}{np.median(r[:, 3]):>11.2f}"
              f"{np.median(r[:, 2] / r[:, 3]):>7.3f}   {np.median(r[:, 4]):>9.1f}{np.median(r[:, 5]):>19.1f}"
              f"{np.median(r[:, 6]):>11.1f}")
        print("targets: simulate <= 1.25x its simulation; compare <= 1.3x its simulations; "
              "a 60 s folder <= 20 MB")
        print(describe().split(";")[0])  # the load average after the runs
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
