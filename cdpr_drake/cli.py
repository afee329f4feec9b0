"""The ``cdpr-drake`` command line: simulate, compare, diagram, sweep, workspace, plan, study.

Examples:
    cdpr-drake compare scenarios/cogiro_pick_and_place.yaml --out results/paper
    cdpr-drake simulate scenarios/cogiro_pick_and_place.yaml --controller pd --out results/pd
    cdpr-drake simulate SCENARIO --scenario-text '{duration: 5.0}' --out results/short
    cdpr-drake diagram scenarios/cogiro_pick_and_place.yaml --controller adaptive --out adaptive.svg
    cdpr-drake sweep scenarios/cogiro_payload_sweep.yaml --out results/payload_sweep --workers 2
    cdpr-drake workspace scenarios/cogiro_pick_and_place.yaml --out results/workspace
    cdpr-drake plan scenarios/cogiro_pick_and_place.yaml --out results/plan --margin 100
    cdpr-drake study scenarios/studies/cogiro_fidelity.yaml --out results/fidelity --workers 2
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import difflib
import functools
import math
import os
import sys
import threading
import time
from pathlib import Path


from .results import plots, report
from .config import ScenarioError, dump_scenario, load_scenario
from .experiment.progress import ProgressBar
from .experiment.controller_module import ControllerModule, ControllerModuleError
from .results.graph_files import GraphError, GraphRender, GraphvizMissing, render_graph
from .results.metrics import COMPLETED

DIAGRAMS_DIR = Path(__file__).resolve().parent.parent / "diagrams"


class Progress(ProgressBar):
    """The progress of one run: simulated time and real-time factor (only on a terminal)."""

    def __init__(self, label: str, duration: float, enabled: bool):
        super().__init__(f"{label:<12}", enabled)
        self.duration = duration
        self.digits = 1 if duration >= 10 else 2  # short runs advance by hundredths

    def __call__(self, sim_time: float, wall: float) -> None:
        rtf = sim_time / wall if wall > 0 else 0.0
        self.draw(sim_time, self.duration, f"{sim_time:6.{self.digits}f}/{self.duration:.{self.digits}f} "
                  f"s simulated, x{rtf:4.2f} real time")


#: Runs at least this long [s] draw their figures in a second process (`plots.Painter`), which
#: imports matplotlib during the simulation: CPU a short run would wait for (benchmarks/README.md).
PARALLEL_PLOTS_DURATION = 10.0


def _figure_helpers(scenario, wanted: int) -> int:
    """How many `plots.Painter` helper processes a run of ``scenario`` starts: ``wanted`` when
    the run is long enough and a core is free beside the simulation's (it is single-threaded),
    else none: on one core the helpers would only take their imports and warm-up drawings
    from the simulation."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return wanted if scenario.duration >= PARALLEL_PLOTS_DURATION and cores > 1 else 0


def run_one(scenario, name: str, out: Path, *, progress: bool, meshcat: bool = False,
            full_logs: bool = False, csv: bool = False, module: ControllerModule | None = None,
            curves: dict | None = None) -> dict:
    """Simulates one controller and writes its results folder; returns its metrics.

    The folder: ``metrics.json`` (with ``status``, ``reason`` and ``partial``: true when the run
    was interrupted or failed, its metrics then cover what was logged; ``wall_time_s`` the
    simulation, ``total_wall_time_s`` from building the diagram to the last file written),
    ``logs.npz`` (every 5 ms, `report.SAVED_PERIOD`; every logged sample with ``full_logs``),
    with ``csv`` ``signals.csv``, plots, ``diagram.dot`` (and ``diagram.svg`` with Graphviz) and
    ``scenario.yaml``, the resolved scenario with ``controller`` set to this run's: giving it to
    ``cdpr-drake simulate`` repeats the run exactly; with ``meshcat``, ``replay.html``
    (`replay.record_replay`). Metrics and plots are computed from every logged sample.
    With ``module`` (``--controller-module``) the controller is a fresh instance of the user's
    class, named ``name``; scenario.yaml then keeps the scenario's own controller and says so.
    With ``curves`` (a dict), ``curves[name]`` is set to the run's `plots.compare_curves`.
    """
    from .config import build_model
    from .experiment import simulate
    start = time.perf_counter()
    try:  # before simulating: a folder that cannot be written would lose the run
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"--out {str(out)!r}: cannot create the results folder ({e.strerror or e})") from None
    print(f"{name}: simulating {scenario.duration:g} s ...", file=sys.stderr, flush=True)
    bar = Progress(name, scenario.duration, progress)
    model = build_model(scenario)
    m, figures = model.num_cables, plots.RunFigures.of(scenario, model, name)
    painter = plots.Painter(workers=_figure_helpers(scenario, 2),
                            warm_up=plots.run_jobs(figures, plots.sample_logs(
                                m, _estimates(scenario, name, m), scenario.duration), None))

    def draw(logs):  # the figures go to their helpers before the metrics are computed
        if _have_logs(logs):
            painter.draw(plots.run_jobs(figures, logs, out))

    if kernels_cold():
        print("cdpr-drake: compiling the kernels once, about a minute (kept for the next runs)",
              file=sys.stderr, flush=True)
    try:
        # progress reports (and Ctrl-C checks between AdvanceTo calls) at least 50 times a run
        run = simulate(scenario, controller=module.instance(scenario) if module else name,
                       progress=bar, keep_diagram=True, chunk=min(1.0, scenario.duration / 50),
                       on_logs=draw)
    except BaseException:
        painter.finish()  # nothing to draw: stops the helper process
        raise
    finally:
        bar.finish()
    simulated = time.perf_counter()
    print(f"{name}: writing results to {out} ...", file=sys.stderr, flush=True)
    metrics, written = _write_results(scenario, name, out, run, painter, module=module, meshcat=meshcat,
                                      full_logs=full_logs, csv=csv, curves=curves)
    metrics["total_wall_time_s"] = time.perf_counter() - start
    report.write_json(out / "metrics.json", metrics)
    print(f"{name}: wrote metrics.json, {', '.join(written)} in "
          f"{time.perf_counter() - simulated:.1f} s", file=sys.stderr, flush=True)
    return metrics


def _write_results(scenario, name: str, out: Path, run, painter, *, module, meshcat: bool, full_logs: bool,
                   csv: bool, curves) -> tuple[dict, list]:
    """Writes the results folder of `run_one`'s finished ``run`` (all but the last metrics.json);
    returns (its metrics, what was written)."""
    from .experiment.graphs import top_level_dot
    m = run.handles.model.num_cables
    graph = GraphRender(top_level_dot(run.handles.diagram), out / "diagram.svg")  # in parallel
    if module is None:
        resolved = dump_scenario(dataclasses.replace(scenario, controller=name))
    else:
        resolved = (f"# controller: {module.spec} (--controller-module; not a scenario field: repeat "
                    f"the run with --controller-module {module.spec})\n" + dump_scenario(scenario))
    report.write_atomic(out / "scenario.yaml", resolved)
    metrics = dict(run.metrics, controller=name, partial=run.status not in COMPLETED,
                   duration_s=scenario.duration)
    if module is not None:
        metrics["controller_module"] = module.spec
    have_logs = _have_logs(run.logs)
    written = []
    if have_logs:
        if curves is not None:
            curves[name] = plots.compare_curves(run.logs, m)
        samples = report.write_logs(out, run.logs, logging_period=scenario.logging_period,
                                    full=full_logs, csv=csv)
        written.append(f"logs.npz ({samples} samples{', signals.csv' if csv else ''})")
    report.write_json(out / "metrics.json", metrics)  # before the plots: a plot error loses nothing
    _paper_experiment()  # for the Table I printed next, loaded while the figures are drawn
    written.append(f"{len(painter.finish())} plots")
    if meshcat and have_logs:  # --meshcat: a 3-D replay that opens offline in a browser
        from .experiment.replay import record_replay
        record_replay(run.handles.model, run.logs, out / "replay.html",
                      pallet_size=scenario.payload.box)
        written.append("replay.html")
    try:
        graph.finish()
        written.append("diagram.svg")
    except GraphvizMissing:
        written.append("diagram.dot (diagram.svg needs Graphviz's `dot`: apt-get install graphviz)")
    return metrics, written


def kernels_cold() -> bool:
    """Whether this run compiles the numba kernels (`_cache.cold`): a minute the first time."""
    from . import _cache, _kernels
    return _cache.cold(Path(_kernels.__file__).parent, _kernels.COMPILED_SOURCES)


def _have_logs(logs: dict) -> bool:
    return bool(logs) and len(logs["pose"][0]) > 0


def _estimates(scenario, name: str, m: int) -> int | None:
    """How many parameters the scenario's controller ``name`` estimates (`layouts.theta_layout`),
    None for one that estimates none."""
    from .config import DualSpaceCompositeAdaptiveConfig
    from .layouts import theta_layout
    if not _adaptive(scenario, name):
        return None
    config = scenario.controllers[name]
    capstan = isinstance(config, DualSpaceCompositeAdaptiveConfig) and config.drawing_point_friction is not None
    return theta_layout(m, capstan=capstan).size


def _adaptive(scenario, name: str) -> bool:
    """Whether the scenario's controller ``name`` estimates parameters (`layouts.theta_layout`, Fig.
    10); False for a user's module (not known before it runs)."""
    from .config import DualSpaceAdaptiveConfig
    return isinstance(scenario.controllers.get(name), DualSpaceAdaptiveConfig)


def _load(args, validate: bool = True) -> "object":
    """The scenario of ``args``; an empty file is refused (it would run every default)."""
    try:
        text = Path(args.scenario).read_text()
    except (OSError, UnicodeDecodeError):
        text = None  # load_scenario says what is wrong with the path
    if text is not None and not any(line.strip() and not line.lstrip().startswith("#")
                                    and line.strip() not in ("---", "...") for line in text.splitlines()):
        raise ScenarioError(f"{args.scenario}: the file sets no field (it is empty or only "
                            "comments); write `{}` in it to run the built-in defaults, the "
                            "paper's 60 s pick-and-place")
    scenario = load_scenario(args.scenario, overrides=args.scenario_text or (), validate=validate)
    if validate:
        from .config import build_model, implausible_values
        for warning in implausible_values(scenario, build_model(scenario)):
            print(f"cdpr-drake: warning: {warning}", file=sys.stderr)
    return scenario


class CliError(Exception):
    """A command-line mistake (not the scenario's): one line, exit code 2."""


#: Exit codes (also in --help): a run that failed, bad input, a run that ran to the end with
#: failures counted (`metrics.FAILURE_COUNTS`), Ctrl-C.
EXIT_FAILED, EXIT_USAGE, EXIT_WITH_FAILURES, EXIT_INTERRUPTED = 1, 2, 3, 130


def _exit_code(statuses) -> int:
    """The worst of the runs' statuses: interrupted, failed, completed with failures, complete."""
    statuses = list(statuses)
    if "interrupted" in statuses:
        return EXIT_INTERRUPTED
    if any(s not in COMPLETED for s in statuses):
        return EXIT_FAILED
    return EXIT_WITH_FAILURES if "complete_with_failures" in statuses else 0


def _controller_names(scenario, names, option: str = "--controller") -> list:
    unknown = [n for n in names if n not in scenario.controllers]
    if unknown:
        close = difflib.get_close_matches(unknown[0], list(scenario.controllers), n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise CliError(f"{option} {unknown[0]!r}: not a controller of the scenario; {hint}one of "
                       f"{', '.join(scenario.controllers)}")
    return list(names)


def _paper_column(scenario, runs=()) -> bool:
    """The paper's Table I is shown beside the results of its experiment only: the CoGiRo
    robot on the shipped pick-and-place (its trajectory, payload and 60 s) run to the end
    (``runs``: the metrics of the runs shown); the controllers' settings and the plant may
    differ (they are what is compared), and so may the pallet's transfer duration, which the
    paper does not give."""
    if scenario.robot.name != "cogiro" or scenario.robot.exit_points:
        return False
    return _experiment(scenario) == _paper_experiment() and not _stopped(runs)


def _stopped(runs) -> list:
    """The metrics of the ``runs`` that stopped before the end (interrupted or failed)."""
    return [m for m in runs if m["status"] not in COMPLETED]


def _experiment(scenario) -> tuple:
    """(duration, trajectory, payload without its transfer duration) of a scenario."""
    return (scenario.duration, scenario.trajectory,
            dataclasses.replace(scenario.payload, transition=None))


@functools.lru_cache(maxsize=1)
def _paper_experiment() -> tuple:
    """`_experiment` of the shipped paper scenario, loaded once."""
    from .config import default_scenario_path
    return _experiment(load_scenario(default_scenario_path()))


def _paper_note(scenario, runs=()) -> str:
    """Why a CoGiRo run has no paper column (empty when it has one or is another robot)."""
    runs = list(runs)
    if _paper_column(scenario, runs) or scenario.robot.name != "cogiro" or scenario.robot.exit_points:
        return ""
    if _experiment(scenario) == _paper_experiment():
        first = _stopped(runs)[0]
        who = "the run" if len(runs) == 1 else f"the {first['controller']} run"
        return (f"(no 'paper' column: the paper's Table I is for its whole 60 s pick-and-place; "
                f"{who} stopped at t = {first['sim_time_s']:.2f} s)")
    return ("(no 'paper' column: the paper's Table I is for its 60 s pick-and-place; this "
            "scenario's duration, trajectory or payload (mass, COM, pick and drop times) differ)")


def failure_line(name: str, m: dict) -> str:
    """One run's failure counts, tension range, status and wall time (`compare`, `simulate`)."""
    drum = (f" (drum side up to {m['max_drum_tension_n']:.0f} N)"
            if m.get("max_drum_tension_n", -math.inf) > m.get("max_tension_n", math.inf) else "")
    stopped = f" at t = {m['sim_time_s']:.2f} s" if m["status"] not in COMPLETED else ""
    mass = (f", final mass estimate {m['final_mass_estimate_kg']:.1f} kg"
            if "final_mass_estimate_kg" in m else "")
    mass += (f", mass estimate std {m['mass_estimate_std_after_pick_kg']:.1f} kg (pick + 1-11 s)"
             if "mass_estimate_std_after_pick_kg" in m else "")
    mass += "".join(f", ring-down after the {key.removeprefix('ring_down_').removesuffix('_s').replace('_', ' ')} "
                    + ("not within the rest" if value is None else f"{value:.2f} s")
                    for key, value in m.items() if key.startswith("ring_down_"))
    return (f"{name:<12} TD failures {m.get('td_failures')}, slack samples {m.get('slack_events')}, "
            f"samples over t_max {m.get('overload_events')}, FK failures {m.get('fk_failures')}, "
            f"tensions [{m.get('min_tension_n', float('nan')):.0f}, {m.get('max_tension_n', float('nan')):.0f}] N"
            f"{drum}, {m['status']}{stopped}, {m['wall_time_s']:.1f} s wall{mass}")


def _warn_failures(name: str, m: dict) -> None:
    """A warning on stderr when a run that ran to the end counted failures."""
    if m["status"] == "complete_with_failures":
        print(f"cdpr-drake: warning: {name} completed with failures ({m['reason']}): its metrics are "
              "not those of a run that went right (metrics.json: status complete_with_failures; "
              f"exit code {EXIT_WITH_FAILURES})", file=sys.stderr)


def _status_line(m: dict, out) -> str:
    if m["status"] == "complete":
        head = "complete"
    elif m["status"] == "complete_with_failures":
        head = f"completed with failures ({m['reason']})"
    else:
        head = (f"{m['status']} at t = {m['sim_time_s']:.2f} s of {m.get('duration_s', float('nan')):.2f} s"
                f"{': ' + m['reason'] if m['reason'] else ''}; partial results (metrics.json: partial = true)")
    return (f"{head}; {m['sim_time_s']:.1f} s simulated in {m['wall_time_s']:.1f} s wall; "
            f"results in {out}")


def cmd_simulate(args) -> int:
    scenario = _load(args)
    module = ControllerModule.load(args.controller_module, scenario) if args.controller_module else None
    if module is not None and args.controller:
        raise CliError("--controller and --controller-module: give one of them")
    name = module.name if module else _controller_names(scenario, [args.controller or scenario.controller])[0]
    metrics = run_one(scenario, name, Path(args.out), progress=sys.stderr.isatty(),
                      meshcat=args.meshcat, full_logs=args.full_logs, csv=args.csv, module=module)
    print(report.table_i({name: metrics}, paper=_paper_column(scenario, [metrics])))
    if _paper_note(scenario, [metrics]):
        print(_paper_note(scenario, [metrics]))
    print(failure_line(name, metrics))
    _warn_failures(name, metrics)
    print("\n" + _status_line(metrics, args.out))
    return _exit_code([metrics["status"]])


def cmd_compare(args) -> int:
    scenario = _load(args)
    out = Path(args.out)
    names = _controller_names(scenario, args.controllers or list(scenario.controllers), "--controllers")
    module = ControllerModule.load(args.controller_module, scenario) if args.controller_module else None
    if module is not None:
        if module.name in names:
            raise CliError(f"--controller-module {module.spec}: its name {module.name!r} is one of the "
                           "scenario's controllers; give the instance another name (set_name)")
        names.append(module.name)
    results, curves = {}, {}
    painter = plots.Painter(workers=_figure_helpers(scenario, 1),
                            warm_up=compare_jobs(scenario, None, {
                                n: plots.sample_curves(scenario.duration, _adaptive(scenario, n)) for n in names}))
    try:
        for name in names:
            mine = module if module is not None and name == module.name else None
            results[name] = run_one(scenario, name, out / name, progress=sys.stderr.isatty(),
                                    meshcat=args.meshcat, full_logs=args.full_logs, csv=args.csv,
                                    module=mine, curves=curves)
            if results[name]["status"] == "interrupted":  # Ctrl-C stops the comparison, not one run
                break
    except BaseException:
        painter.finish()  # nothing to draw: stops the helper process
        raise
    report.write_json(out / "compare.json", results)
    painter.draw(compare_jobs(scenario, out, curves))
    figures = painter.finish()
    paper = _paper_column(scenario, results.values())
    title = "Table I analogue (true pose errors" + (
        "; 'paper' = real CoGiRo, Lamaury et al. 2013)" if paper else f"; robot {scenario.robot.name})")
    if _paper_note(scenario, results.values()):
        title += "\n" + _paper_note(scenario, results.values())
    text = (title + "\n" + report.table_i(results, paper=paper)
            + "\n\nThe paper's own estimate e_x = -J^+ R e_q (all the real robot could measure)\n"
            + report.table_i(results, estimated=True, paper=paper) + "\n")
    extra = "\n".join(failure_line(n, r) for n, r in results.items())
    skipped = [n for n in names if n not in results]
    if skipped:
        extra += f"\nnot run (interrupted): {', '.join(skipped)}"
    report.write_atomic(out / "table_i.txt", text + "\n" + extra + "\n")
    print(text)
    print(extra)
    for name, r in results.items():
        _warn_failures(name, r)
    print(f"\nresults in {out} (figures of all controllers: {', '.join(figures)})")
    return _exit_code(r["status"] for r in results.values())


def compare_jobs(scenario, out: Path | None, curves: dict) -> list:
    """The `plots.Painter` job of compare_errors.png and compare_mass_estimates.png of the runs
    ``curves`` ({name: `plots.compare_curves`}) into ``out``; none without a run."""
    from .config import DualSpaceFeedforwardConfig, build_model
    if not curves:
        return []
    model = build_model(scenario)
    nominal = {name: (c.nominal.mass if c.nominal.mass is not None else model.platform_mass)
               for name, c in scenario.controllers.items()
               if isinstance(c, DualSpaceFeedforwardConfig) and name in curves}
    return [(["compare_errors.png", "compare_ring_down.png", "compare_mass_estimates.png"], plots.compare_figures,
             (curves, out, plots.payload_events(scenario), nominal, model.platform_mass))]


def diagram_dot(scenario, controller: str | None, block: str | None = None) -> str:
    """The graph of ``scenario``'s diagram with ``controller``: its blocks one level deep
    (`experiment.graphs.top_level_dot`), or the inside of the block named ``block``."""
    from .experiment import graphs, make_diagram
    diagram = make_diagram(scenario, controller=controller).diagram
    if block is None:
        return graphs.top_level_dot(diagram)
    inside = graphs.block_dots(diagram)
    if block not in inside:
        raise CliError(f"--block: {block!r}; one of {', '.join(inside)} (the blocks with an inside)")
    return inside[block]


def cmd_diagram(args) -> int:
    scenario = _load(args)
    controller = args.controller
    if args.controller_module:
        if controller:
            raise CliError("--controller and --controller-module: give one of them")
        controller = ControllerModule.load(args.controller_module, scenario).instance(scenario)
    elif controller:
        _controller_names(scenario, [controller])
    print(render_graph(diagram_dot(scenario, controller, args.block), Path(args.out)))
    return 0


#: The shipped diagrams: diagrams/NAME.dot and .svg, the top level with each controller of the
#: paper scenario, and diagrams/blocks/BLOCK.dot and .svg, the inside of each block.
SHIPPED_DIAGRAM_CONTROLLERS = ("pd", "feedforward", "adaptive", "composite")


def shipped_diagrams() -> dict:
    """{path under diagrams/ without suffix: normalised DOT} of the shipped diagrams, as the
    code exports them now: NAME (the top level with controller NAME), blocks/BLOCK (the inside
    of each block; blocks/controller_NAME for each controller)."""
    from .config import default_scenario_path
    from .experiment import graphs, make_diagram
    scenario = load_scenario(default_scenario_path())
    shipped = {}
    for name in SHIPPED_DIAGRAM_CONTROLLERS:
        diagram = make_diagram(scenario, controller=name).diagram
        shipped[name] = graphs.top_level_dot(diagram)
        for block, dot_text in graphs.block_dots(diagram).items():
            key = f"blocks/{block}_{name}" if block == "controller" else f"blocks/{block}"
            shipped.setdefault(key, dot_text)
    return shipped


def cmd_sweep(args) -> int:
    """Runs the scenario's `sweep` section (`run_sweep`); resumes a previous run in --out."""
    from .config.sweep import SweepError, expand
    from .experiment.sweep_results import format_summary
    from .experiment.sweep_runner import executor_for, run_sweep
    scenario = _load(args)
    module = ControllerModule.load(args.controller_module, scenario) if args.controller_module else None
    try:
        runs = len(expand(scenario))
        with executor_for(args.workers, args.scheduler) as (executor, isolate):
            print(f"sweep: {runs} runs on {_where(args)}; results in {args.out}", file=sys.stderr)
            result = run_sweep(scenario, args.out, executor=executor, isolate=isolate,
                               retry_failed=args.retry_failed, progress=sys.stderr.isatty(),
                               controller_module=module)
    except SweepError as e:
        print(f"cdpr-drake: sweep refused: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(format_summary(result.summary))
    statuses = [r["status"] for r in result.rows]
    bad = sum(s not in COMPLETED for s in statuses)
    counted = statuses.count("complete_with_failures")
    print(f"\n{len(result.rows)} runs ({result.ran} run now, {result.skipped} finished earlier), "
          f"{bad} not complete{' (reasons in runs.csv)' if bad else ''}; "
          f"{result.wall_time_s / 60:.1f} min; results in {args.out}")
    if counted:
        print(f"cdpr-drake: warning: {counted} of {len(statuses)} runs completed with failures (their "
              f"counts in runs.csv; exit code {EXIT_WITH_FAILURES})", file=sys.stderr)
    return _exit_code(statuses)


def _where(args) -> str:
    """Where the runs of ``--workers`` / ``--scheduler`` go, for the first line of a command."""
    from .experiment.sweep_runner import default_workers
    return (f"Dask scheduler {args.scheduler}" if args.scheduler
            else f"{args.workers or default_workers()} local worker processes")


def cmd_study(args) -> int:
    """Runs a study file (`studies.runner.run_study_file`); resumes a previous run in --out."""
    from .config.sweep import SweepError
    from .studies.runner import run_study_file
    from .studies.study_file import StudyError
    print(f"study: {args.study} on {_where(args)}; runs in {args.out}", file=sys.stderr)
    try:
        written = run_study_file(args.study, args.out, tables=args.table, workers=args.workers,
                                 scheduler=args.scheduler, cases=args.cases,
                                 progress=sys.stderr.isatty())
    except (StudyError, SweepError) as e:
        print(f"cdpr-drake: study refused: {e}", file=sys.stderr)
        return EXIT_USAGE
    print("\n".join(f"wrote {p}" for p in written) or f"ran the cases {', '.join(args.cases)} (no table: "
          "not every case ran)")
    return 0


def _sagging_workspace(scenario, model, masses, com, args) -> None:
    """`catenary.sagging_workspace` on the command's grid (orientation 0): printed and written
    to DIR/sagging.json."""
    from pathlib import Path

    import numpy as np

    from .results.report import write_json
    from .truth import catenary
    from .truth.cables import ElasticCatenaryCables
    from .workspace import frame_box, grid_axes
    if not isinstance(scenario.plant.cables, ElasticCatenaryCables):
        raise CliError("workspace --sagging: plant.cables must be !ElasticCatenaryCables {...} (its "
                       "axial_stiffness, drum_side_length and linear_mass make the catenaries)")
    axes = grid_axes(*frame_box(model), args.step)
    positions = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
    result = catenary.sagging_workspace(model, scenario.plant.cables, positions, masses, com)
    straight, sagging = result["straight"], result["sagging"]
    summary = {"step_m": args.step, "positions": len(positions), "masses_kg": list(masses),
               "straight_feasible": int(straight.sum()), "sagging_feasible": int(sagging.sum()),
               "lost_by_sagging": int((straight & ~sagging).sum()),
               "max_chord_angle_deg": float(np.degrees(result["max_chord_angle_rad"])),
               "max_tension_change_n": result["max_tension_change_n"]}
    write_json(Path(args.out) / "sagging.json", summary)
    print(f"static workspace at rest, orientation 0, {len(positions)} positions at a {args.step:g} m step: "
          f"{summary['straight_feasible']} held by straight cables, {summary['sagging_feasible']} by sagging "
          f"ones (each at least its chord's weight at B); the tangents up to "
          f"{summary['max_chord_angle_deg']:.2f} deg off the chords, tensions moved up to "
          f"{summary['max_tension_change_n']:.1f} N")


def cmd_workspace(args) -> int:
    """The wrench-feasible workspace of the scenario's robot (`workspace_results.run`), for
    the platform with its payload's mass range and COM, optionally a box of dynamic wrenches."""
    from . import workspace
    from .studies import workspace_results
    from .config import build_model
    from .experiment.sweep_runner import default_workers
    scenario = _load(args)
    model = build_model(scenario)
    payload = scenario.payload
    masses = (0.0 if args.mass_min is None else args.mass_min,
              payload.mass if args.mass_max is None else args.mass_max)
    try:
        required = workspace.RequiredWrenches(masses, tuple(payload.com),
                                              tuple(args.dynamic or (0.0,) * 6))
        summary = workspace_results.run(model, args.out,
                                        path=workspace_results.path_positions(scenario),
                                        slices=args.slice, progress=sys.stderr.isatty(),
                                        step=args.step,
                                        orientations=args.orientation or ((0.0, 0.0, 0.0),),
                                        required=required,
                                        workers=args.workers or default_workers())
    except ValueError as e:
        raise CliError(f"workspace: {e}") from None
    if args.sagging:
        _sagging_workspace(scenario, model, masses, payload.com, args)
    wanted = workspace_results.required_text(required)
    print(f"wrench-feasible workspace of {model.name} ({wanted}): "
          f"{summary['volume_m3']:.1f} m^3, {summary['feasible_positions']} of "
          f"{summary['positions_done']} positions at a {summary['step_m']:g} m step; "
          f"{summary['checks']} pose-wrench checks in {summary['wall_time_s']:.1f} s "
          f"({summary['checks_per_minute'] / 1e6:.1f} M/min)"
          + ("; interrupted: partial results" if summary["partial"] else "")
          + f"; results in {args.out}")
    return EXIT_INTERRUPTED if summary["partial"] else 0


def cmd_plan(args) -> int:
    """The scenario's path retimed to the robot's limits (`studies.plan`)."""
    from .planning import PlanError
    from .studies import plan
    options = {k: getattr(args, k) for k in ("margin", "grid", "rest") if getattr(args, k) is not None}
    try:
        result = plan.plan(plan.validated(_load(args, validate=False)), **options)
    except (PlanError, ModuleNotFoundError) as e:
        raise CliError(f"plan: {e}") from None
    files = plan.write(result, args.out)
    print(plan.summary(result), end="")
    print(f"wrote {', '.join(files)} to {args.out}")
    return 0 if result.verification.infeasible == 0 else EXIT_FAILED


DESCRIPTION = """\
Simulate and compare controllers of cable-driven parallel robots (CDPR) with Drake.

A SCENARIO is a YAML file describing one experiment: the robot, the simulated truth (friction,
payload), the desired trajectory, the controllers and how long to run. Shipped ones are in
scenarios/ (cogiro_pick_and_place.yaml is the IROS 2013 paper's experiment, static_hold.yaml a
short hold, cube8_qp.yaml a small fully constrained robot). --scenario-text 'YAML' changes fields
on top of the file, e.g. --scenario-text '{duration: 5.0}' for a 5 s run; it can be repeated.
A scenario with a mistake is refused before anything runs, with the field and what is allowed.

Every run writes a results folder: metrics.json (Table I errors, failure counts, timing),
logs.npz (every 5 ms; --full-logs: every logged sample), plots (.png), diagram.dot/.svg and
scenario.yaml (the resolved scenario: `cdpr-drake simulate OUT/scenario.yaml --out OUT2`
repeats the run exactly); --csv adds signals.csv.
Long runs show a progress bar on a terminal; Ctrl-C stops cleanly and keeps what was logged
(metrics.json then says partial: true)."""

EPILOG = ("examples:" + __doc__.split("Examples:")[1] + """
exit codes: 0 done; 1 a run failed (or an unexpected error); 2 bad input (scenario or
arguments); 3 every run ran to the end but one counted failures (TD failures, slack samples,
samples over t_max, FK failures: metrics.json status complete_with_failures); 130 interrupted
by Ctrl-C. Run `cdpr-drake COMMAND --help` for a command's options.""")


def controller_module_option(p, where: str = "") -> None:
    p.add_argument("--controller-module", metavar="FILE.py:CLASS",
                   help="your own controller class" + where + ", built as CLASS(model, period=..., "
                        "initial_pose=...) and checked against the controller port contract, e.g. "
                        "examples/custom_controller.py:GravityCompensatedPD")


def output_options(p, out_help: str, replay: str) -> None:
    """--out, --meshcat, --full-logs and --csv of the commands that write results folders
    (``out_help``: what DIR holds; ``replay``: where the replay goes)."""
    p.add_argument("--out", required=True, metavar="DIR", help=out_help)
    p.add_argument("--meshcat", action="store_true",
                   help=f"also write {replay}, a 3-D replay of {'each' if 'NAME' in replay else 'the'} "
                        "run (Meshcat; opens offline)")
    p.add_argument("--full-logs", action="store_true",
                   help="logs.npz with every logged sample (every logging_period, 1 ms by default; "
                        "~55 MB for a 60 s adaptive run) instead of one every 5 ms (~12 MB); metrics and "
                        "plots always use every sample")
    p.add_argument("--csv", action="store_true",
                   help="also write signals.csv (time, pose, desired pose, the controller's pose "
                        "estimate, tensions, torques) at "
                        "the samples of logs.npz")


SWEEP_DESCRIPTION = """\
Run SCENARIO many times with some of its fields changed, as its `sweep` section says: `grid`
(the Cartesian product of the listed values of each field, e.g. payload.mass: [0, 110, 300]),
`vectors` (fields whose values are whole lists) and `random` (seeded Monte Carlo draws). Each
run is the scenario with YAML overrides, like --scenario-text. DIR gets runs.csv (one row per
run: the swept values, status, Table I metrics, failure counts), summary.csv/.json (per
controller: median and worst case), summary.png and the resolved scenario.yaml. Running the
same command again resumes: finished runs are kept (--retry-failed re-runs failed ones).
Example: cdpr-drake sweep scenarios/cogiro_payload_sweep.yaml --out results/payload_sweep"""


STUDY_DESCRIPTION = """\
Run a study file: many sweeps of one scenario, and the tables they give. Two kinds, told apart
by their keys (scenarios/studies/ holds both kinds):
  an ablation (`cases`): each case is an override text (like --scenario-text) layered on the
    base scenario and run for every controller; DIR gets one sweep folder per case and the
    tables ablation.csv/.md/.png (Table I's cells and their change from the first case) or,
    with `table: final_mass_estimate`, mass_estimates.md; with `fit: FILE` that fit runs first
    (in DIR/fit) and its values are layered on the base;
  a fit to Table I (`parameters`, `stages`): grid and coordinate search of the parameters,
    each stage one or more sweeps in DIR; tables fit.md, fit.json and held_out.md.
Running the same command again resumes: finished runs are kept, only what is missing runs.
Example: cdpr-drake study scenarios/studies/cogiro_fidelity.yaml --out results/fidelity --workers 2"""


WORKSPACE_HELP = ("the wrench-feasible workspace on a grid: volume, margin slices (PNG), a 3-D point "
                  "cloud (HTML), every pose (CSV)")
PLAN_HELP = ("retime the scenario's path to the robot's limits (shortest minimum-jerk moves, the "
             "time-optimal bound)")
WORKSPACE_DESCRIPTION = ("Where the scenario's robot holds its platform with the payload's "
    "mass range (default 0 to payload.mass, at payload.com) with every "
    "cable in [t_min, t_max]; per position the capacity margin [N] and "
    "the largest payload [kg]. Writes workspace.npz, poses.csv, "
    "summary.json, slice_z*.png and workspace.html to DIR; Ctrl-C "
    "keeps what is done.")
PLAN_DESCRIPTION = ("Keeps the scenario's path and retimes each move: the shortest "
    "minimum-jerk duration with every cable in [t_min + margin, "
    "t_max - margin] and the motors within their limits, the "
    "time-optimal bound (TOPP-RA), the binding constraint, checked "
    "on a 10x finer grid. Writes scenario.yaml (the planned "
    "scenario), plan.json, summary.txt, tensions.png and "
    "phase_plane.png to DIR; needs the plan extra (toppra).")


def results_command(sub, common, name: str, **texts):
    """The parser of a command that reads a SCENARIO (``common``) and writes a results folder
    --out DIR; ``texts``: add_parser's help and description."""
    p = sub.add_parser(name, **texts)
    common(p)
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (created)")
    return p


def _workers(text: str) -> int:
    """--workers: a whole number >= 1 (argparse turns the ValueError into a usage error)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: a whole number >= 1 required") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value}: a whole number >= 1 required (the number of "
                                         "local worker processes; omit it for one per CPU)")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdpr-drake", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (_simulate_parser, _compare_parser, _diagram_parser, _sweep_parser, _study_parser,
                _workspace_parser, _plan_parser):
        add(sub)
    return parser


def _scenario_arguments(p) -> None:
    """The arguments every scenario command takes: SCENARIO and --scenario-text."""
    p.add_argument("scenario", metavar="SCENARIO",
                   help="scenario YAML file, e.g. scenarios/cogiro_pick_and_place.yaml")
    p.add_argument("--scenario-text", action="append", metavar="YAML",
                   help="YAML overriding fields of the file, e.g. '{duration: 5.0}' or "
                        "'{payload: {mass: 50.0}}' (repeatable; applied in order)")


def _scenario_command(sub, name: str, func, **texts) -> argparse.ArgumentParser:
    """The subcommand ``name`` of a scenario (`_scenario_arguments`), run by ``func``."""
    p = sub.add_parser(name, **texts)
    _scenario_arguments(p)
    p.set_defaults(func=func)
    return p


def _simulate_parser(sub) -> None:
    p = _scenario_command(sub, "simulate", cmd_simulate, help="run one controller and write its results folder",
                          description="Run one controller of SCENARIO and write its results folder "
                                      "(metrics.json, logs.npz, plots, diagram, scenario.yaml); "
                                      "prints the Table I metrics.")
    p.add_argument("--controller", metavar="NAME",
                   help="which of the scenario's controllers (the paper's: pd, feedforward, adaptive; "
                        "beyond it: composite); default: the scenario's `controller` field")
    controller_module_option(p)
    output_options(p, "results folder (created)", "DIR/replay.html")


def _compare_parser(sub) -> None:
    p = _scenario_command(sub, "compare", cmd_compare, help="run every controller and print the Table I analogue",
                          description="Run each controller of SCENARIO in turn (one results folder each "
                                      "under DIR) and write compare.json and table_i.txt.")
    p.add_argument("--controllers", nargs="+", metavar="NAME",
                   help="a subset of the scenario's controllers (default: all)")
    controller_module_option(p, " (compared after the scenario's)")
    output_options(p, "results folder (one subfolder per controller)", "DIR/NAME/replay.html")


def _diagram_parser(sub) -> None:
    p = _scenario_command(
        sub, "diagram", cmd_diagram, help="export the block diagram as a graph (DOT; SVG/PNG with Graphviz)",
        description="Write the Drake diagram of SCENARIO (systems and their connections) as Graphviz DOT; "
                    ".svg, .png and .pdf are rendered with Graphviz's `dot` program when it is installed "
                    "(the .dot is always written).")
    p.add_argument("--controller", metavar="NAME", help="controller in the diagram (default: the scenario's)")
    controller_module_option(p)
    p.add_argument("--block", metavar="NAME", help="the inside of this block (e.g. cdpr_plant, controller) "
                                                   "instead of the blocks of the whole diagram")
    p.add_argument("--out", required=True, metavar="FILE", help="output file: .dot, .svg, .png or .pdf")


def _sweep_parser(sub) -> None:
    p = _scenario_command(sub, "sweep", cmd_sweep, help="run the scenario's sweep (grid / Monte Carlo); write "
                                                        "runs.csv, summary.csv/json, summary.png; re-run to resume",
                          description=SWEEP_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (an existing one is resumed)")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="local worker processes, 1 or more (default: one per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster, e.g. tcp://host:8786 (needs cdpr-drake[dask])")
    p.add_argument("--retry-failed", action="store_true",
                   help="also re-run the runs recorded as failed (complete ones are always kept)")
    controller_module_option(p, " simulated by every run (its file imported by each worker)")


def _study_parser(sub) -> None:
    p = sub.add_parser("study", help="run a study file (an ablation of Table I's cells, a fit to Table I) "
                                     "and write its tables; re-run to resume",
                       description=STUDY_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", metavar="STUDY_FILE",
                   help="a study file, e.g. scenarios/studies/cogiro_fidelity.yaml")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="runs folder (one sweep folder per case or fit step; an existing one is resumed)")
    p.add_argument("--table", metavar="DIR", help="where to write the tables (default: --out)")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="local worker processes, 1 or more (default: one per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster, e.g. tcp://host:8786 (needs cdpr-drake[dask])")
    p.add_argument("--cases", nargs="+", metavar="ID",
                   help="an ablation's cases to run (their ids, e.g. sensor_delay_1_sample); no table")
    p.set_defaults(func=cmd_study)


def _workspace_parser(sub) -> None:
    p = results_command(sub, _scenario_arguments, "workspace", help=WORKSPACE_HELP, description=WORKSPACE_DESCRIPTION)
    p.add_argument("--step", type=float, default=0.25, help="grid step [m] (default 0.25)")
    p.add_argument("--mass-min", type=float, metavar="KG", help="lightest payload (default 0)")
    p.add_argument("--mass-max", type=float, metavar="KG",
                   help="heaviest payload (default the scenario's payload.mass)")
    p.add_argument("--dynamic", type=float, nargs=6, metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
                   help="half-widths of a box of dynamic wrenches [N, N m] that must be held too "
                        "(all its corners)")
    p.add_argument("--orientation", type=float, nargs=3, action="append",
                   metavar=("PHI", "THETA", "PSI"),
                   help="an orientation [rad] every position must hold (repeatable; default 0 0 0)")
    p.add_argument("--slice", type=float, action="append", metavar="Z",
                   help="height [m] of a slice PNG (repeatable; default the path's heights)")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="local worker processes, 1 or more (default: one per CPU)")
    p.add_argument("--sagging", action="store_true",
                   help="also the static workspace (orientation 0, at rest) with sagging cables, the "
                        "catenaries of the scenario's plant.cables (!ElasticCatenaryCables; "
                        "catenary.sagging_workspace), against straight ones: sagging.json in DIR (a "
                        "few ms a position: use a coarse --step, e.g. 1.0)")
    p.set_defaults(func=cmd_workspace)


def _plan_parser(sub) -> None:
    p = results_command(sub, _scenario_arguments, "plan", help=PLAN_HELP, description=PLAN_DESCRIPTION)
    p.add_argument("--margin", type=float, metavar="N", help="tension margin off both bounds "
                                                             "[N] (default 100)")
    p.add_argument("--grid", type=int, metavar="K", help="grid intervals a move (default 200)")
    p.add_argument("--rest", type=float, metavar="S",
                   help="every rest's duration [s] (default: the scenario's rests kept)")
    p.set_defaults(func=cmd_plan)


def main(argv=None) -> int:
    """Runs the command line and returns its exit code; every error becomes one line on stderr
    (set CDPR_DRAKE_TRACEBACK=1 to see the traceback of an unexpected one). Called without
    ``argv`` (the ``cdpr-drake`` program), the process ends here (`_exit`)."""
    if argv is None:
        _exit(_main(None))
    return _main(argv)


def _exit(code: int) -> None:
    """Ends the process with ``code`` once every result is written (stdout and stderr flushed,
    no other thread running), without the interpreter's teardown: freeing Drake's, numba's and
    LLVM's objects one by one takes a noticeable time (benchmarks/user_wait.py) and writes nothing."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError):  # e.g. `| head` closed the pipe: nothing more to say
            stream.flush()
    if threading.active_count() == 1:
        os._exit(code)
    sys.exit(code)


def _main(argv) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error (2, argparse printed why)
        return e.code if isinstance(e.code, int) else EXIT_USAGE
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"cdpr-drake: scenario refused: {e}", file=sys.stderr)
        return EXIT_USAGE
    except (CliError, ControllerModuleError, GraphError) as e:
        print(f"cdpr-drake: {e}", file=sys.stderr)
        return EXIT_USAGE
    except GraphvizMissing as e:
        print(f"cdpr-drake: {e}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("\ncdpr-drake: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as e:  # e.g. an --out folder that cannot be written
        print(f"cdpr-drake: {e.strerror or e}{': ' + str(e.filename) if e.filename else ''}",
              file=sys.stderr)
        return EXIT_FAILED
    except Exception as e:  # a bug: say so in one line, keep the traceback for who asks
        if os.environ.get("CDPR_DRAKE_TRACEBACK"):
            raise
        text = " ".join(str(e).split())
        print(f"cdpr-drake: internal error ({type(e).__name__}: {text[:300]}); this is a bug, not "
              "your input: please report it with the command line (CDPR_DRAKE_TRACEBACK=1 shows "
              "the traceback)", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    main()
