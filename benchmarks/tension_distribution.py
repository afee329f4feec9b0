"""Benchmark of the tension distribution methods (eq. 9) on random feasible CoGiRo cases.

Every case: a random pose in the test workspace (|x| <= 4, |y| <= 3, 0.5 <= z <= 3.5 m, Euler
angles <= 0.2 rad), W = wrench_matrix(pose), and the wrench that holds the platform (91.058 kg,
its COM) with a 0-300 kg payload at P, plus a random dynamic part (+-300 N, +-30 N m per
axis). Cases are drawn (seeded) until N feasible ones are found (brute force decides).

Each call is timed with time.perf_counter_ns from (W, f) to the result, everything included
(W itself is computed beforehand, as the controller hands it over). ``PolygonDistribution.into``
is the control loop's entry point (fixed bounds, reused buffers, the tensions written into an
array and ``feasible`` returned); "polygon" is ``tension.distribute``, which builds a
`TensionResult`; their tensions are checked to be bitwise equal afterwards (untimed). The
methods run one after the other over all cases, in one run, garbage collection off;
``--interleave`` times them case by case instead (each call then follows the others' work:
colder caches, slower numbers).

    .venv/bin/python benchmarks/tension_distribution.py [--cases 10000] [--seed 2013] [--interleave]
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cdpr_drake import cogiro, tension  # noqa: E402
from cdpr_drake.dynamics import gravity_wrench, platform_parameters  # noqa: E402
from cdpr_drake.kinematics import rotation, wrench_matrix  # noqa: E402

LOW = np.array([-4.0, -3.0, 0.5, -0.2, -0.2, -0.2])
HIGH = np.array([4.0, 3.0, 3.5, 0.2, 0.2, 0.2])


def make_cases(model, count: int, seed: int):
    rng = np.random.default_rng(seed)
    cases = []
    drawn = 0
    while len(cases) < count:
        drawn += 1
        pose = rng.uniform(LOW, HIGH)
        theta = platform_parameters(model.platform_mass, model.platform_com,
                                    model.platform_inertia, rotation(pose[3:6]))
        f = -gravity_wrench(theta, model.gravity)
        f[2] += rng.uniform(0.0, 300.0) * model.gravity
        f += np.r_[rng.uniform(-300.0, 300.0, 3), rng.uniform(-30.0, 30.0, 3)]
        W = wrench_matrix(model, pose)
        if tension.distribute(W, f, model.tension_min, model.tension_max, "brute_force").feasible:
            cases.append((W, f))
    return cases, drawn


def qp_rebuilt(W, f, t_min, t_max):
    """The QP built from scratch at every call (what the reused program avoids)."""
    from pydrake.solvers import ClarabelSolver, MathematicalProgram

    m = W.shape[1]
    prog = MathematicalProgram()
    t = prog.NewContinuousVariables(m, "t")
    mid = 0.5 * (t_min + t_max)
    prog.AddQuadraticCost(2.0 * np.eye(m), -2.0 * mid, t, is_convex=True)
    prog.AddLinearEqualityConstraint(W, f, t)
    prog.AddBoundingBoxConstraint(t_min, t_max, t)
    result = ClarabelSolver().Solve(prog)
    return result.GetSolution(t), result.is_success()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=10000, help="feasible cases (default 10000)")
    parser.add_argument("--seed", type=int, default=2013)
    parser.add_argument("--interleave", action="store_true",
                        help="time the methods case by case (each call after the other methods: "
                             "colder caches) instead of method by method")
    args = parser.parse_args(argv)

    model = cogiro()
    t_min, t_max = model.tension_min, model.tension_max
    t0 = time.perf_counter()
    cases, drawn = make_cases(model, args.cases, args.seed)
    print(f"{len(cases)} feasible CoGiRo cases ({drawn} drawn, seed {args.seed}) "
          f"in {time.perf_counter() - t0:.1f} s; load average before timing "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")

    qp_clarabel = tension.QpTensionDistribution(8, solver="clarabel")
    qp_osqp = tension.QpTensionDistribution(8, solver="osqp")
    loop_td = tension.PolygonDistribution(t_min, t_max)
    buffer = np.empty(8)
    methods = {
        "PolygonDistribution.into": lambda W, f: loop_td.into(W, f, buffer),
        "polygon": lambda W, f: tension.distribute(W, f, t_min, t_max),
        "brute_force": lambda W, f: tension.distribute(W, f, t_min, t_max, "brute_force"),
        "qp (Clarabel, reused program)": lambda W, f: qp_clarabel.solve(W, f, t_min, t_max),
        "qp (OSQP, reused program)": lambda W, f: qp_osqp.solve(W, f, t_min, t_max),
        "qp (Clarabel, rebuilt per call)": lambda W, f: qp_rebuilt(W, f, t_min, t_max),
    }
    for W, f in cases[:200]:                          # warm-up (imports, caches, allocators)
        for fn in methods.values():
            fn(W, f)

    times = {name: np.empty(len(cases)) for name in methods}
    outputs = {name: [] for name in methods}
    clock = time.perf_counter_ns
    gc.disable()
    try:
        if args.interleave:                          # case by case: every call runs cold
            for k, (W, f) in enumerate(cases):
                for name, fn in methods.items():
                    start = clock()
                    out = fn(W, f)
                    times[name][k] = clock() - start
                    outputs[name].append(out)
        else:                                        # method by method, in one run
            for name, fn in methods.items():
                t, out = times[name], outputs[name]
                for k, (W, f) in enumerate(cases):
                    start = clock()
                    o = fn(W, f)
                    t[k] = clock() - start
                    out.append(o)
    finally:
        gc.enable()

    poly = outputs["polygon"]
    brute = outputs["brute_force"]
    diff = max(np.abs(p.tensions - b.tensions).max() for p, b in zip(poly, brute))
    steps = np.array([p.iterations for p in poly])
    into_equal = 0                                   # untimed: into's tensions vs distribute's
    for (W, f), p in zip(cases, poly):
        feasible = loop_td.into(W, f, buffer)
        into_equal += feasible == p.feasible and buffer.tobytes() == p.tensions.tobytes()

    def feasible_of(o):          # into: a bool; qp rebuilt: (t, success); else a TensionResult
        return o if isinstance(o, bool) else (o[1] if isinstance(o, tuple) else o.feasible)

    not_ok = {name: sum(not feasible_of(o) for o in outs) for name, outs in outputs.items()}

    us = {name: t / 1e3 for name, t in times.items()}
    width = max(len(n) for n in methods)
    print()
    print(f"{'method':<{width}}  {'median us':>10}  {'p95 us':>8}  {'mean us':>8}  {'infeasible':>10}")
    for name in methods:
        u = us[name]
        print(f"{name:<{width}}  {np.median(u):10.1f}  {np.percentile(u, 95):8.1f}  "
              f"{u.mean():8.1f}  {not_ok[name]:10d}")
    med = {name: np.median(u) for name, u in us.items()}
    print()
    print(f"ratio of medians  into / polygon (distribute)      = "
          f"{med['PolygonDistribution.into'] / med['polygon']:.3f}")
    print(f"                  into / qp (Clarabel, reused)     = "
          f"{med['PolygonDistribution.into'] / med['qp (Clarabel, reused program)']:.4f}")
    print(f"                  polygon / qp (Clarabel, reused)  = "
          f"{med['polygon'] / med['qp (Clarabel, reused program)']:.3f}")
    print(f"                  polygon / qp (OSQP, reused)      = "
          f"{med['polygon'] / med['qp (OSQP, reused program)']:.3f}")
    print(f"                  polygon / brute_force            = "
          f"{med['polygon'] / med['brute_force']:.3f}")
    print(f"polygon vs brute_force: max |t difference| = {diff:.2e} N; walk steps (passes over the "
          f"8 cables) median {np.median(steps):.0f}, p95 {np.percentile(steps, 95):.0f}, "
          f"max {steps.max()}; fallbacks {sum(p.used_fallback for p in poly)}")
    print(f"PolygonDistribution.into vs distribute: tensions and feasible bitwise equal in "
          f"{into_equal} of {len(cases)} cases")
    print(f"load average after timing {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
