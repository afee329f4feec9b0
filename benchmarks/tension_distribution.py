"""Benchmark of the tension distribution methods (eq. 9) on random CoGiRo cases.

Every case: a random pose in the test workspace (|x| <= 4, |y| <= 3, 0.5 <= z <= 3.5 m, Euler
angles <= 0.2 rad), W = wrench_matrix(pose), and the wrench that holds the platform (91.058 kg,
its COM) with a 0-300 kg payload at P, plus a random dynamic part (+-300 N, +-30 N m per
axis). Cases are drawn (seeded) until N feasible ones are found (brute force decides). The
infeasible cases (--infeasible of them) are drawn the same way with a dynamic part of +-4000 N,
+-1500 N m, kept when brute force finds no admissible tensions.

Each call is timed with time.perf_counter_ns from (W, f) to the result, everything included
(W itself is computed beforehand, as the controller hands it over). ``PolygonDistribution.into``
is the control loop's entry point (fixed bounds, reused buffers, the tensions written into an
array and ``feasible`` returned); "polygon" is ``tension.distribute``, which builds a
`TensionResult`; their tensions are checked to be bitwise equal afterwards (untimed).
"OSQP, bare reused program" is the baseline of the public call's overhead: a
MathematicalProgram built once (the QP of `tension_qp.QpTensionDistribution`), per call only its
equality constraint's coefficients updated (W, f), `OsqpSolver.Solve` and `GetSolution`.
``distribute_many`` is timed as one call over all the cases (per case: the total divided by
N). The methods run one after the other over all cases, in one run, garbage collection off;
``--interleave`` times them case by case instead (each call then follows the others' work:
colder caches, slower numbers).

    .venv/bin/python benchmarks/tension_distribution.py [--cases 10000] [--infeasible 2000]
        [--seed 2013] [--interleave]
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

from machine import describe  # noqa: E402  (benchmarks/machine.py, this script's directory)
from cdpr_drake import cogiro, tension  # noqa: E402
from cdpr_drake.tension import qp as tension_qp  # noqa: E402
from cdpr_drake.dynamics import gravity_wrench, platform_parameters  # noqa: E402
from cdpr_drake.kinematics import rotation, wrench_matrix  # noqa: E402

LOW = np.array([-4.0, -3.0, 0.5, -0.2, -0.2, -0.2])
HIGH = np.array([4.0, 3.0, 3.5, 0.2, 0.2, 0.2])


def make_cases(model, count: int, seed: int, *, feasible: bool = True):
    """(cases, drawn): ``count`` (W, f) pairs that brute force finds feasible (or infeasible)."""
    rng = np.random.default_rng(seed)
    force, moment = (300.0, 30.0) if feasible else (4000.0, 1500.0)
    cases = []
    drawn = 0
    while len(cases) < count:
        drawn += 1
        pose = rng.uniform(LOW, HIGH)
        theta = platform_parameters(model.platform_mass, model.platform_com,
                                    model.platform_inertia, rotation(pose[3:6]))
        f = -gravity_wrench(theta, model.gravity)
        f[2] += rng.uniform(0.0, 300.0) * model.gravity
        f += np.r_[rng.uniform(-force, force, 3), rng.uniform(-moment, moment, 3)]
        W = wrench_matrix(model, pose)
        r = tension.distribute(W, f, model.tension_min, model.tension_max, "brute_force")
        if r.feasible == feasible:
            cases.append((W, f))
    return cases, drawn


def osqp_bare(W0, f0, t_min, t_max):
    """The OSQP baseline: the QP built once; a call updates the equality constraint's
    coefficients, solves and reads the solution."""
    from pydrake.solvers import MathematicalProgram, OsqpSolver

    m = W0.shape[1]
    prog = MathematicalProgram()
    t = prog.NewContinuousVariables(m, "t")
    prog.AddQuadraticCost(2.0 * np.eye(m), -(t_min + t_max), t, is_convex=True)
    equality = prog.AddLinearEqualityConstraint(W0, f0, t).evaluator()
    prog.AddBoundingBoxConstraint(t_min, t_max, t)
    solver = OsqpSolver()

    def solve(W, f):
        equality.UpdateCoefficients(W, f)
        result = solver.Solve(prog)
        return result.GetSolution(t), result.is_success()
    return solve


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


def time_methods(methods: dict, cases: list, interleave: bool):
    """{name: per-call times [us]}, {name: outputs} of each method over the cases."""
    for W, f in cases[:200]:                          # warm-up (imports, caches, allocators)
        for fn in methods.values():
            fn(W, f)
    times = {name: np.empty(len(cases)) for name in methods}
    outputs = {name: [] for name in methods}
    clock = time.perf_counter_ns
    gc.disable()
    try:
        if interleave:                               # case by case: every call runs cold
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
    return {name: t / 1e3 for name, t in times.items()}, outputs


def time_batch(cases: list, t_min, t_max, repeat: int = 5) -> tuple[float, object]:
    """Median over ``repeat`` calls of distribute_many on all the cases, per case [us]."""
    W = np.array([c[0] for c in cases])
    F = np.array([c[1] for c in cases])
    tension.distribute_many(W[:10], F[:10], t_min, t_max)
    runs = []
    gc.disable()
    try:
        for _ in range(repeat):
            start = time.perf_counter_ns()
            batch = tension.distribute_many(W, F, t_min, t_max)
            runs.append((time.perf_counter_ns() - start) / 1e3 / len(cases))
    finally:
        gc.enable()
    return float(np.median(runs)), batch


def feasible_of(o):          # into: a bool; bare OSQP / rebuilt: (t, success); else a result
    return o if isinstance(o, bool) else (o[1] if isinstance(o, tuple) else o.feasible)


def print_table(title: str, us: dict, outputs: dict) -> dict:
    width = max(len(n) for n in us)
    print(f"\n{title}")
    print(f"{'method':<{width}}  {'median us':>10}  {'p95 us':>8}  {'mean us':>8}  {'infeasible':>10}")
    for name, u in us.items():
        bad = sum(not feasible_of(o) for o in outputs[name])
        print(f"{name:<{width}}  {np.median(u):10.1f}  {np.percentile(u, 95):8.1f}  "
              f"{u.mean():8.1f}  {bad:10d}")
    return {name: float(np.median(u)) for name, u in us.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=10000, help="feasible cases (default 10000)")
    parser.add_argument("--infeasible", type=int, default=2000,
                        help="infeasible cases (default 2000)")
    parser.add_argument("--seed", type=int, default=2013)
    parser.add_argument("--interleave", action="store_true",
                        help="time the methods case by case (each call after the other methods: "
                             "colder caches) instead of method by method")
    args = parser.parse_args(argv)

    print(describe())
    model = cogiro()
    t_min, t_max = model.tension_min, model.tension_max
    t0 = time.perf_counter()
    cases, drawn = make_cases(model, args.cases, args.seed)
    bad_cases, bad_drawn = make_cases(model, args.infeasible, args.seed + 1, feasible=False)
    print(f"{len(cases)} feasible CoGiRo cases ({drawn} drawn, seed {args.seed}), "
          f"{len(bad_cases)} infeasible ({bad_drawn} drawn, seed {args.seed + 1}) in "
          f"{time.perf_counter() - t0:.1f} s; load average before timing "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")

    qp_clarabel = tension_qp.QpTensionDistribution(8, solver="clarabel")
    qp_osqp = tension_qp.QpTensionDistribution(8, solver="osqp")
    loop_td = tension.PolygonDistribution(t_min, t_max)
    buffer = np.empty(8)
    bare = osqp_bare(*cases[0], t_min, t_max)
    methods = {
        "PolygonDistribution.into": lambda W, f: loop_td.into(W, f, buffer),
        "polygon": lambda W, f: tension.distribute(W, f, t_min, t_max),
        "brute_force": lambda W, f: tension.distribute(W, f, t_min, t_max, "brute_force"),
        "qp (Clarabel, reused program)": lambda W, f: qp_clarabel.solve(W, f, t_min, t_max),
        "qp (OSQP, reused program)": lambda W, f: qp_osqp.solve(W, f, t_min, t_max),
        "OSQP, bare reused program": bare,
        "qp (Clarabel, rebuilt per call)": lambda W, f: qp_rebuilt(W, f, t_min, t_max),
    }
    us, outputs = time_methods(methods, cases, args.interleave)
    med = print_table("feasible cases", us, outputs)

    def former_best_effort(W, f):
        """The former infeasible path's numpy part alone: the min-max LP over all triples."""
        tp, N = tension.particular_and_null_space(W, f)
        return tension._min_max_violation(np.column_stack((N, t_min - tp, t_max - tp, tp)))

    bad_methods = {
        "PolygonDistribution.into": methods["PolygonDistribution.into"],
        "polygon": methods["polygon"],
        "brute_force": methods["brute_force"],
        "numpy min-max LP alone (the former best effort)": former_best_effort,
    }
    bad_us, bad_outputs = time_methods(bad_methods, bad_cases, args.interleave)
    bad_outputs["numpy min-max LP alone (the former best effort)"] = [False] * len(bad_cases)
    bad_med = print_table("infeasible cases (best effort: W t = f, least largest violation)",
                          bad_us, bad_outputs)
    batch_us, batch = time_batch(cases, t_min, t_max)
    bad_batch_us, bad_batch = time_batch(bad_cases, t_min, t_max)

    poly = outputs["polygon"]
    brute = outputs["brute_force"]
    diff = max(np.abs(p.tensions - b.tensions).max() for p, b in zip(poly, brute))
    opt = max(abs(p.max_violation - b.max_violation) / max(1.0, b.max_violation)
              for p, b in zip(bad_outputs["polygon"], bad_outputs["brute_force"]))
    steps = np.array([p.iterations for p in poly])
    into_equal = 0                                   # untimed: into's tensions vs distribute's
    for (W, f), p in zip(cases + bad_cases, poly + bad_outputs["polygon"]):
        feasible = loop_td.into(W, f, buffer)
        into_equal += feasible == p.feasible and buffer.tobytes() == p.tensions.tobytes()
    batch_equal = sum(t.tobytes() == p.tensions.tobytes() for t, p in zip(
        np.vstack((batch.tensions, bad_batch.tensions)), poly + bad_outputs["polygon"]))

    print(f"\ndistribute_many, one call over all cases: {batch_us:.2f} us per feasible case, "
          f"{bad_batch_us:.2f} us per infeasible case (medians of 5 calls)")
    print()
    print(f"ratio of medians  into / polygon (distribute)      = "
          f"{med['PolygonDistribution.into'] / med['polygon']:.3f}")
    print(f"                  polygon / qp (Clarabel, reused)  = "
          f"{med['polygon'] / med['qp (Clarabel, reused program)']:.3f}")
    print(f"                  polygon / qp (OSQP, reused)      = "
          f"{med['polygon'] / med['qp (OSQP, reused program)']:.3f}")
    print(f"                  bare OSQP / polygon              = "
          f"{med['OSQP, bare reused program'] / med['polygon']:.1f}x  (polygon faster by this)")
    print(f"                  polygon / brute_force            = "
          f"{med['polygon'] / med['brute_force']:.3f}")
    print(f"  infeasible:     former numpy LP alone / polygon  = "
          f"{bad_med['numpy min-max LP alone (the former best effort)'] / bad_med['polygon']:.1f}x")
    print(f"polygon vs brute_force: max |t difference| = {diff:.2e} N (feasible), max relative "
          f"difference of the best effort's largest violation {opt:.1e} (infeasible); walk steps "
          f"(passes over the 8 cables) median {np.median(steps):.0f}, p95 "
          f"{np.percentile(steps, 95):.0f}, max {steps.max()}; fallbacks "
          f"{sum(p.used_fallback for p in poly + bad_outputs['polygon'])}")
    total = len(cases) + len(bad_cases)
    print(f"PolygonDistribution.into and distribute_many vs distribute: tensions bitwise equal in "
          f"{into_equal} and {batch_equal} of {total} cases")
    print(f"load average after timing {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
