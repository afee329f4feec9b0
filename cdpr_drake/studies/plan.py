"""``cdpr-drake plan SCENARIO --out DIR``: the scenario's path retimed to the robot's limits.

The path is the scenario's: its waypoints joined by straight segments in pose space. Each
move (two consecutive waypoints with different poses) is planned with the controllers'
nominal model (the robot's platform plus the payload carried on that move, the winch inertia,
the nominal friction bounding the motor torques) and the limits of `planning`:

* the shortest minimum-jerk duration (`planning.shortest_minimum_jerk`), rounded up to
  `DURATION_STEP`; the rests keep their durations (or get ``rest`` seconds each), and the pick
  and the drop move with the rest they belong to;
* the time-optimal bound (`planning.time_optimal`, TOPP-RA by toppra) and its check by the
  convex program with the tensions as variables (`planning.time_optimal_convex`, Drake);
* the re-evaluation of the planned moves on a grid 10x finer, from the trajectory itself
  (`planning.verify`);
* the dual-space controllers of the planned scenario feed the winch inertia forward
  (`winch_inertia_fed_forward`), as the plan assumes.

`plan` computes everything and raises `planning.PlanError` (a ValueError) before anything is
written; `write` then writes DIR: ``scenario.yaml`` (the planned scenario, which `simulate`,
`compare` and `sweep` run as it is), ``plan.json``, ``summary.txt``, ``tensions.png`` (each
cable's tension along the planned moves against its limits) and ``phase_plane.png`` (per
move, s_dot against s: the limit curve, the time-optimal profile and the minimum-jerk one).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from .. import dynamics, planning
from ..config import NominalConfig, ScenarioError, build_model, dump_scenario, validate_scenario
from ..experiment.blocks import scenario_payload
from ..trajectory import Trajectory, Waypoint

#: Planned move durations are rounded up to this step [s] (waypoint times in the scenario).
DURATION_STEP = 0.01
#: The planner's grid: intervals of s (time-optimal) and of tau (minimum jerk) per move.
DEFAULT_GRID = 200
#: Default margin [N] off both tension bounds.
DEFAULT_MARGIN = 100.0
#: The re-evaluation grid is this many times finer than the planner's.
CHECK_REFINEMENT = 10


@dataclasses.dataclass(frozen=True)
class Move:
    """One move of the scenario's path (the ``number``-th): waypoints ``index`` -> ``index + 1``."""

    number: int
    index: int
    start: np.ndarray
    end: np.ndarray
    shipped: float          # its duration in the scenario [s]
    carried_kg: float
    theta_body: np.ndarray  # platform + payload carried (eq. 23, platform frame)

    @property
    def name(self) -> str:
        p = lambda v: "(" + ", ".join(f"{x:g}" for x in np.round(v[:3], 3)) + ")"  # noqa: E731
        load = f", carrying {self.carried_kg:g} kg" if self.carried_kg else ""
        return f"move {self.number} (waypoint {self.index + 1} -> {self.index + 2}, " \
               f"{p(self.start)} -> {p(self.end)}{load})"


@dataclasses.dataclass(frozen=True)
class MovePlan:
    move: Move
    minimum_jerk: planning.Retiming
    planned: float                      # the minimum-jerk duration rounded up [s]
    time_optimal: planning.TimeOptimal
    convex: planning.TimeOptimal | None


@dataclasses.dataclass(frozen=True)
class Plan:
    scenario: object                    # the planned Scenario
    shipped: object                     # the scenario planned from
    moves: list
    margin: float
    grid: int
    verification: planning.Verification
    rest: float | None                  # every rest's duration [s], None: the scenario's kept
    wall_time_s: dict


def validated(scenario):
    """``scenario`` checked by `config.validate_scenario` except for the wrench-feasible
    workspace, which `plan` checks move by move (naming the move and the point)."""
    faults = dataclasses.replace(scenario.faults, allow_infeasible_trajectory=True)
    validate_scenario(dataclasses.replace(scenario, faults=faults))
    return scenario


def _nominal(scenario) -> NominalConfig:
    entry = scenario.controllers.get(scenario.controller)
    return getattr(entry, "nominal", None) or NominalConfig()


def moves_of(scenario, model) -> list[Move]:
    """The scenario's moves with the payload each carries; `planning.PlanError` when a pick
    or a drop overlaps a move (the carried mass must be constant along a planned move)."""
    schedule = scenario_payload(scenario)
    nominal = _nominal(scenario)
    theta_platform = dynamics.body_parameters(
        model.platform_mass if nominal.mass is None else nominal.mass, model.platform_com,
        model.platform_inertia)
    payload = schedule.payload
    theta_payload = payload.body_parameters() if payload is not None else np.zeros(10)
    ramps = [(start, start + duration) for start, duration, _ in schedule.ramps()
             if math.isfinite(start)]
    moves = []
    w = scenario.trajectory
    for k in range(len(w) - 1):
        a, b = np.array(w[k].pose, dtype=float), np.array(w[k + 1].pose, dtype=float)
        if np.array_equal(a, b):
            continue
        t0, t1 = w[k].time, w[k + 1].time
        for r0, r1 in ramps:
            if r0 < t1 and r1 > t0:
                raise planning.PlanError(
                    f"move {len(moves) + 1} (waypoint {k + 1} -> {k + 2}, t = {t0:g}-{t1:g} s): the "
                    f"payload's transition [{r0:g}, {r1:g}] s overlaps it; the pick and the "
                    "drop must happen during rests (payload.pick_time, payload.drop_time)")
        fraction = schedule.fraction(0.5 * (t0 + t1))
        moves.append(Move(len(moves) + 1, k, a, b, t1 - t0, fraction * (payload.mass if payload else 0.0),
                          theta_platform + fraction * theta_payload))
    if not moves:
        raise planning.PlanError("trajectory: no move (every waypoint has the same pose); "
                                 "nothing to plan")
    return moves


def winch_inertia_fed_forward(scenario, model) -> dict:
    """The scenario's controller entries, each dual-space one believing the robot's winch
    inertia (``nominal.motor_inertia``: tau_ff += I_m q_ddot_d, `systems.feedforward` (F2)).
    The plan's torques include I_m q_ddot (`planning` (P3)): at the planned accelerations a
    controller that neglects it leaves that torque to its PD, which takes it out of the cables
    (docs/studies/planning.md)."""
    im = model.motor_inertia
    believed = [float(im[0])] if np.all(im == im[0]) else im.tolist()
    return {name: dataclasses.replace(entry, nominal=dataclasses.replace(entry.nominal, motor_inertia=believed))
            if getattr(entry, "nominal", None) is not None else entry
            for name, entry in scenario.controllers.items()}


def _retimed_times(scenario, durations: dict, rest: float | None):
    """New waypoint times: each move its planned duration, each rest kept (or ``rest``)."""
    w = scenario.trajectory
    times = [w[0].time]
    for k in range(len(w) - 1):
        old = w[k + 1].time - w[k].time
        times.append(times[-1] + (durations[k] if k in durations else
                                  (old if rest is None else rest)))
    return times


def _moved(t: float, scenario, times, transition: float, rest: float | None) -> float:
    """A pick or drop time carried with its rest (the interval of waypoints it lies in, or the
    holds before the first and after the last waypoint)."""
    w = scenario.trajectory
    if t < w[0].time:
        return times[0] - (w[0].time - t)
    if t >= w[-1].time:
        return times[-1] + (t - w[-1].time)
    k = max(i for i in range(len(w) - 1) if w[i].time <= t)
    old = w[k + 1].time - w[k].time
    new = times[k + 1] - times[k]
    scale = 1.0 if rest is None or old <= transition else (new - transition) / (old - transition)
    return times[k] + (t - w[k].time) * scale


def plan_moves(scenario, model, *, margin: float, grid: int) -> list[MovePlan]:
    """The planner itself (what `benchmarks/plan.py` times): per move the path checked at rest in
    the robot's box, then the shortest minimum-jerk duration and the time-optimal bound with the
    margin (`planning.PlanError` naming the move, the point and the constraint)."""
    moves = moves_of(scenario, model)
    nominal = _nominal(scenario)
    friction = dict(viscous=nominal.viscous, dry=nominal.dry)
    unbounded = planning.Limits.of(model, margin=0.0, **friction)
    limits = planning.Limits.of(model, margin=margin, **friction)
    plans = []
    for move in moves:
        # the path itself first (the robot's box), then with the margin: which one fails
        outside = planning.SegmentPath(model, move.start, move.end, move.theta_body, unbounded)
        planning.check_at_rest(outside, outside.rows(np.linspace(0.0, 1.0, grid + 1)),
                               f"{move.name} leaves the wrench-feasible workspace")
        path = planning.SegmentPath(model, move.start, move.end, move.theta_body, limits)
        name = f"{move.name} with --margin {margin:g} N"
        retiming = planning.shortest_minimum_jerk(path, grid, name=name)
        planned = math.ceil(retiming.duration / DURATION_STEP - 1e-9) * DURATION_STEP
        bound = planning.time_optimal(path, grid, name=name)
        plans.append(MovePlan(move, retiming, round(planned, 6), bound, None))
    return plans


def plan(scenario, *, margin: float = DEFAULT_MARGIN, grid: int = DEFAULT_GRID,
         rest: float | None = None, convex_check: bool = True) -> Plan:
    """The plan of ``scenario`` (module docstring); raises `planning.PlanError` naming the
    move, the point and the constraint, or ScenarioError, before anything is written."""
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and margin >= 0):
        raise planning.PlanError(f"--margin {margin!r}: a finite number of newtons >= 0 required")
    need = scenario.payload.transition if scenario.payload.mass > 0 else 0.0
    if rest is not None and not (math.isfinite(rest) and rest >= need):
        raise planning.PlanError(f"--rest {rest!r}: a finite duration >= {need:g} s required (a "
                                 "rest holds the pick or the drop, payload.transition)")
    started = time.perf_counter()
    model = build_model(scenario)
    lo, hi = model.tension_min + margin, model.tension_max - margin
    if np.any(lo > hi):
        j = int(np.argmax(lo - hi))
        raise planning.PlanError(
            f"--margin {margin:g} N: the tension box [t_min + margin, t_max - margin] = "
            f"[{lo[j]:g}, {hi[j]:g}] N of cable {j + 1} is empty; a margin <= "
            f"{0.5 * (model.tension_max[j] - model.tension_min[j]):g} N required")
    plans = plan_moves(scenario, model, margin=margin, grid=grid)
    nominal = _nominal(scenario)
    friction = dict(viscous=nominal.viscous, dry=nominal.dry)
    limits = planning.Limits.of(model, margin=margin, **friction)
    planned_at = time.perf_counter()
    if convex_check:
        plans = [dataclasses.replace(p, convex=planning.time_optimal_convex(
            planning.SegmentPath(model, p.move.start, p.move.end, p.move.theta_body, limits),
            grid, name=p.move.name)) for p in plans]
    checked_at = time.perf_counter()
    times = _retimed_times(scenario, {p.move.index: p.planned for p in plans}, rest)
    transition = scenario.payload.transition
    payload = dataclasses.replace(
        scenario.payload,
        pick_time=round(_moved(scenario.payload.pick_time, scenario, times, transition, rest), 6),
        drop_time=round(_moved(scenario.payload.drop_time, scenario, times, transition, rest), 6))
    waypoints = [dataclasses.replace(w, time=round(t, 6)) for w, t in zip(scenario.trajectory, times)]
    tail = scenario.duration - scenario.trajectory[-1].time
    planned_scenario = dataclasses.replace(scenario, trajectory=waypoints, payload=payload,
                                           duration=round(waypoints[-1].time + tail, 6),
                                           controllers=winch_inertia_fed_forward(scenario, model))
    validate_scenario(planned_scenario, source="the planned scenario")
    trajectory = Trajectory([Waypoint(w.time, w.pose) for w in waypoints])
    checks = [(p.move.index, waypoints[p.move.index].time, waypoints[p.move.index + 1].time,
               p.move.theta_body) for p in plans]
    verification = planning.verify(model, trajectory, checks, margin=margin, mu=nominal.mu,
                                   samples_per_move=CHECK_REFINEMENT * grid, **friction)
    done = time.perf_counter()
    return Plan(planned_scenario, scenario, plans, float(margin), grid, verification, rest,
                {"plan": planned_at - started, "convex_check": checked_at - planned_at,
                 "verification": done - checked_at})


def _move_record(p: MovePlan) -> dict:
    to = p.time_optimal
    return {
        "move": p.move.number, "waypoint": p.move.index + 1, "name": p.move.name,
        "from": p.move.start.tolist(), "to": p.move.end.tolist(), "carried_kg": p.move.carried_kg,
        "shipped_s": p.move.shipped, "minimum_jerk_s": p.minimum_jerk.duration,
        "planned_s": p.planned, "time_optimal_s": to.duration,
        "time_optimal_convex_s": None if p.convex is None else p.convex.duration,
        "minimum_jerk_binding": {"s": p.minimum_jerk.s, "tau": p.minimum_jerk.tau,
                                 "constraint": p.minimum_jerk.binding},
        "time_optimal_phases": [{"s_from": a, "s_to": b, "constraint": what}
                                for a, b, what in _main_phases(to)]}


def _main_phases(to: planning.TimeOptimal, share: float = 0.05):
    """The time-optimal profile's binding phases covering at least ``share`` of the path
    (shorter runs, where the binding facet changes from one grid point to the next, merged
    into their neighbours' words)."""
    return [phase for phase in to.phases() if phase[1] - phase[0] >= share]


def summary(result: Plan) -> str:
    """The text of summary.txt."""
    v = result.verification
    shipped = sum(p.move.shipped for p in result.moves)
    planned = sum(p.planned for p in result.moves)
    bound = sum(p.time_optimal.duration for p in result.moves)
    lines = [f"Planned with a margin of {result.margin:g} N off both tension bounds, "
             f"{result.grid} grid intervals a move; the cycle {result.shipped.duration:g} s -> "
             f"{result.scenario.duration:g} s ("
             + ("the rests kept" if result.rest is None else f"every rest {result.rest:g} s")
             + ").", "The planned scenario's dual-space controllers feed the winch inertia forward "
             "(nominal.motor_inertia, the robot's), as the plan assumes.", "",
             f"{'move':<6}{'carried':>9}{'shipped':>10}{'min-jerk':>10}{'planned':>10}"
             f"{'optimal':>10}{'check':>10}   binding (minimum jerk: where)"]
    for p in result.moves:
        check = "-" if p.convex is None else f"{p.convex.duration:.3f}"
        lines.append(f"{p.move.number:<6}{p.move.carried_kg:>7g}kg{p.move.shipped:>9.2f}s"
                     f"{p.minimum_jerk.duration:>9.3f}s{p.planned:>9.2f}s"
                     f"{p.time_optimal.duration:>9.3f}s{check:>9}s   {p.minimum_jerk.binding} "
                     f"(s = {p.minimum_jerk.s:.3f})")
    lines += [f"{'all':<6}{'':>9}{shipped:>9.2f}s{'':>10}{planned:>9.2f}s{bound:>9.3f}s",
              "", f"Moves {shipped / planned:.2f}x shorter than shipped; the time-optimal bound "
              f"is {bound:.3f} s (the minimum-jerk plan {planned / bound:.2f}x it).", "",
              "Time-optimal profile, what binds (phases over >= 5 % of s):"]
    for p in result.moves:
        phases = "; ".join(f"s {a:.2f}-{b:.2f}: {what}" for a, b, what in _main_phases(p.time_optimal))
        lines.append(f"  move {p.move.number}: {phases}")
    lines += ["", f"Re-evaluated on {v.samples} samples ({CHECK_REFINEMENT}x the planner's grid, "
              "from the trajectory itself, polygon tension distribution):",
              f"  infeasible in the planned box [t_min + margin, t_max - margin]: {v.infeasible}",
              f"  infeasible in the robot's box [t_min, t_max]: {v.infeasible_robot_box}",
              f"  smallest margin of the planned tensions: {v.smallest_margin:.1f} N (move "
              f"{next(p.move.number for p in result.moves if p.move.index == v.worst[0])}, "
              f"t = {v.worst[1]:.3f} s)",
              f"  smallest margin of the robot-box tensions: {v.smallest_margin_robot_box:.1f} N",
              f"  peak motor torque {v.peak_torque:.1f} N m ({v.torque_over} samples over the "
              f"limit), peak motor speed {v.peak_speed:.1f} rad/s ({v.speed_over} over)", "",
              "Wall time: " + ", ".join(f"{k} {t:.2f} s" for k, t in result.wall_time_s.items())]
    return "\n".join(lines) + "\n"


def write(result: Plan, out) -> list[str]:
    """Writes DIR (module docstring); returns the files written."""
    from ..results import report
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ScenarioError(f"--out {str(out)!r}: cannot create the folder ({e.strerror or e})") from None
    header = (f"# Planned by `cdpr-drake plan` (margin {result.margin:g} N, grid {result.grid}): "
              "the scenario's path with each move retimed; run it with simulate, compare or sweep.\n")
    report.write_atomic(out / "scenario.yaml", header + dump_scenario(result.scenario))
    v = result.verification
    report.write_json(out / "plan.json", {
        "margin_n": result.margin, "grid": result.grid,
        "shipped_cycle_s": result.shipped.duration, "planned_cycle_s": result.scenario.duration,
        "moves": [_move_record(p) for p in result.moves],
        "verification": v.numbers() | {"refinement": CHECK_REFINEMENT},
        "wall_time_s": result.wall_time_s})
    report.write_atomic(out / "summary.txt", summary(result))
    _figures(result, out)
    return ["scenario.yaml", "plan.json", "summary.txt", "tensions.png", "phase_plane.png"]


def _figures(result: Plan, out: Path) -> None:
    """tensions.png and phase_plane.png (module docstring)."""
    from matplotlib.figure import Figure

    from ..results.plots import save_figure
    model = build_model(result.scenario)
    v = result.verification
    n = len(result.moves)
    lo, hi = model.tension_min.min(), model.tension_max.max()
    fig = Figure(figsize=(2.6 * n + 1.0, 4.2))
    axes = fig.subplots(1, n, sharey=True, squeeze=False)[0]
    for ax, p in zip(axes, result.moves):
        keep = v.move == p.move.index
        t = v.times[keep] - v.times[keep][0]
        for j in range(v.tensions.shape[1]):
            ax.plot(t, v.tensions[keep, j], color=f"C{j}", lw=1.0, label=f"cable {j + 1}")
        for y, style in ((lo, "-"), (hi, "-"), (lo + result.margin, "--"),
                         (hi - result.margin, "--")):
            ax.axhline(y, color="k", ls=style, lw=0.8)
        ax.set_title(f"move {p.move.number}" + (f" ({p.move.carried_kg:g} kg)" if
                                                 p.move.carried_kg else ""), fontsize=10)
        ax.set_xlabel("t from the move's start [s]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("cable tension [N] (solid: t_min, t_max; dashed: the margin)")
    axes[-1].legend(fontsize=7, loc="center right")
    fig.suptitle(f"Tensions of the polygon distribution along the planned moves ({v.samples} "
                 f"samples, box [t_min + {result.margin:g}, t_max - {result.margin:g}] N)",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "tensions.png")

    fig = Figure(figsize=(3.2 * n, 3.6))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, p in zip(axes, result.moves):
        to = p.time_optimal
        tau = np.linspace(0.0, 1.0, 201)
        s, ds, _ = planning.minimum_jerk_profile(tau)
        peak = max(np.sqrt(to.x).max(), (ds / p.planned).max())
        limit = np.sqrt(np.maximum(to.x_limit, 0.0))
        ax.plot(to.s, limit, "k-", lw=1.0, label="limit curve")
        ax.plot(to.s, np.sqrt(to.x), "C3-", lw=1.5, label=f"time-optimal {to.duration:.2f} s")
        ax.plot(s, ds / p.planned, "C0-", lw=1.5, label=f"minimum jerk {p.planned:.2f} s")
        ax.set_ylim(0.0, 1.1 * max(peak, min(limit.max(), 1.6 * peak)))
        ax.set_xlim(0.0, 1.0)
        ax.set_xlabel("s")
        ax.set_title(f"move {p.move.number}" + (f" ({p.move.carried_kg:g} kg)"
                                                 if p.move.carried_kg else ""), fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower center")
    axes[0].set_ylabel("ds/dt [1/s]")
    fig.suptitle(f"Phase plane per move (margin {result.margin:g} N): the limit curve, the "
                 "time-optimal profile, the planned minimum-jerk profile", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "phase_plane.png")
