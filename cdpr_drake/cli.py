"""The ``cdpr-drake`` command line: simulate, compare, diagram.

Examples:
    cdpr-drake compare scenarios/cogiro_pick_and_place.yaml --out results/paper
    cdpr-drake simulate scenarios/cogiro_pick_and_place.yaml --controller pd --out results/pd
    cdpr-drake simulate SCENARIO --scenario-text '{duration: 5.0}' --out results/short
    cdpr-drake diagram scenarios/cogiro_pick_and_place.yaml --controller adaptive --out adaptive.svg
    cdpr-drake sweep scenarios/cogiro_payload_sweep.yaml --out results/payload_sweep --workers 2
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from . import plots, report
from .config import ScenarioError, dump_scenario, load_scenario

DIAGRAMS_DIR = Path(__file__).resolve().parent.parent / "diagrams"


class Progress:
    """A one-line progress bar of simulated time and real-time factor (only on a terminal)."""

    def __init__(self, label: str, duration: float, enabled: bool):
        self.label, self.duration, self.enabled = label, duration, enabled
        self.digits = 1 if duration >= 10 else 2  # short runs advance by hundredths

    def __call__(self, sim_time: float, wall: float) -> None:
        if not self.enabled:
            return
        width = 30
        done = int(width * sim_time / self.duration)
        rtf = sim_time / wall if wall > 0 else 0.0
        sys.stderr.write(f"\r{self.label:<12} [{'#' * done}{'.' * (width - done)}] "
                         f"{sim_time:6.{self.digits}f}/{self.duration:.{self.digits}f} s simulated, "
                         f"x{rtf:4.2f} real time")
        sys.stderr.flush()
        self.open = sim_time < self.duration
        if not self.open:
            sys.stderr.write("\n")

    open = False  # a bar is on screen without its end of line

    def finish(self) -> None:
        """Ends the bar's line (after an interrupted or failed run)."""
        if self.enabled and self.open:
            sys.stderr.write("\n")
            self.open = False


def _truth_for_plots(scenario, model, logs):
    """True mass, COM (platform frame) and friction over the log's times, for Fig. 10."""
    from .config.validation import per_winch
    _, payload = logs["payload"]
    mass = model.platform_mass + payload[:, 0]
    com = (model.platform_mass * model.platform_com + payload[:, 1:4]) / mass[:, None]
    m = model.num_cables
    friction = scenario.plant.friction
    return {"mass": mass, "com": com, "dry": per_winch(friction.dry, m, "plant.friction.dry"),
            "viscous": per_winch(friction.viscous, m, "plant.friction.viscous")}


def run_one(scenario, name: str, out: Path, *, progress: bool, meshcat: bool = False) -> dict:
    """Simulates one controller and writes its results folder; returns its metrics.

    The folder: ``metrics.json`` (with ``status``, ``reason`` and ``partial``: true when the run
    was interrupted or failed, its metrics then cover what was logged), ``logs.npz``,
    ``signals.csv``, plots, ``diagram.dot`` (and ``diagram.svg`` with Graphviz) and
    ``scenario.yaml``, the resolved scenario with ``controller`` set to this run's: giving it to
    ``cdpr-drake simulate`` repeats the run exactly; with ``meshcat``, ``replay.html``
    (`replay.record_replay`).
    """
    import dataclasses

    from .experiment import simulate
    try:  # before simulating: a folder that cannot be written would lose the run
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"--out {str(out)!r}: cannot create the results folder ({e.strerror or e})") from None
    bar = Progress(name, scenario.duration, progress)
    try:
        # progress reports (and Ctrl-C checks between AdvanceTo calls) at least 50 times a run
        run = simulate(scenario, controller=name, progress=bar, keep_diagram=True,
                       chunk=min(1.0, scenario.duration / 50))
    finally:
        bar.finish()
    report.write_atomic(out / "scenario.yaml", dump_scenario(dataclasses.replace(scenario, controller=name)))
    metrics = dict(run.metrics, controller=name, partial=run.status != "complete",
                   duration_s=scenario.duration)
    have_logs = bool(run.logs) and len(run.logs["pose"][0]) > 0
    if have_logs:
        report.write_logs(out, run.logs)
    report.write_json(out / "metrics.json", metrics)  # before the plots: a plot error loses nothing
    if have_logs:
        plots.tracking_errors(name, run.logs, out / "tracking_errors.png")
        plots.motor_torques(name, run.logs, out / "motor_torques.png")
        if "parameter_estimates" in run.logs:
            plots.parameter_estimates(run.logs, run.handles.model.num_cables,
                                      _truth_for_plots(scenario, run.handles.model, run.logs),
                                      out / "parameter_estimates.png")
    if meshcat and have_logs:  # --meshcat: a 3-D replay that opens offline in a browser
        from .replay import record_replay
        record_replay(run.handles.model, run.logs, out / "replay.html",
                      pallet_size=scenario.payload.box)
    render_graph(report.graphviz_dot(run.handles.diagram), out / "diagram.svg")
    return metrics


def _load(args) -> "object":
    return load_scenario(args.scenario, overrides=args.scenario_text or ())


class CliError(Exception):
    """A command-line mistake (not the scenario's): one line, exit code 2."""


#: Exit codes (also in --help): a run that failed, bad input, Ctrl-C.
EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 1, 2, 130


def _exit_code(statuses) -> int:
    statuses = list(statuses)
    if "interrupted" in statuses:
        return EXIT_INTERRUPTED
    return 0 if all(s == "complete" for s in statuses) else EXIT_FAILED


def _controller_names(scenario, names) -> list:
    unknown = [n for n in names if n not in scenario.controllers]
    if unknown:
        raise CliError(f"--controller {unknown[0]!r}: not a controller of the scenario; one of "
                       f"{', '.join(scenario.controllers)}")
    return list(names)


def _paper_column(scenario) -> bool:
    """The paper's Table I is shown beside the results of the CoGiRo robot only."""
    return scenario.robot.name == "cogiro" and not scenario.robot.exit_points


def _status_line(m: dict, out) -> str:
    if m["status"] == "complete":
        head = "complete"
    else:
        head = (f"{m['status']} at t = {m['sim_time_s']:.2f} s of {m.get('duration_s', float('nan')):.2f} s"
                f"{': ' + m['reason'] if m['reason'] else ''}; partial results (metrics.json: partial = true)")
    return (f"{head}; {m['sim_time_s']:.1f} s simulated in {m['wall_time_s']:.1f} s wall; "
            f"results in {out}")


def cmd_simulate(args) -> int:
    scenario = _load(args)
    name = _controller_names(scenario, [args.controller or scenario.controller])[0]
    metrics = run_one(scenario, name, Path(args.out), progress=sys.stderr.isatty(),
                      meshcat=args.meshcat)
    print(report.table_i({name: metrics}, paper=_paper_column(scenario)))
    print("\n" + _status_line(metrics, args.out))
    return _exit_code([metrics["status"]])


def cmd_compare(args) -> int:
    scenario = _load(args)
    out = Path(args.out)
    names = _controller_names(scenario, args.controllers or list(scenario.controllers))
    results = {}
    for name in names:
        results[name] = run_one(scenario, name, out / name, progress=sys.stderr.isatty(),
                                meshcat=args.meshcat)
        if results[name]["status"] == "interrupted":  # Ctrl-C stops the comparison, not one run
            break
    report.write_json(out / "compare.json", results)
    paper = _paper_column(scenario)
    title = "Table I analogue (true pose errors" + (
        "; 'paper' = real CoGiRo, Lamaury et al. 2013)" if paper else f"; robot {scenario.robot.name})")
    text = (title + "\n" + report.table_i(results, paper=paper)
            + "\n\nThe paper's own estimate e_x = J^+ R e_q (all the real robot could measure)\n"
            + report.table_i(results, estimated=True, paper=paper) + "\n")
    extra = "\n".join(
        f"{n:<12} TD failures {r.get('td_failures')}, slack samples {r.get('slack_events')}, "
        f"samples over t_max {r.get('overload_events')}, "
        f"tensions [{r.get('min_tension_n', float('nan')):.0f}, {r.get('max_tension_n', float('nan')):.0f}] N, "
        f"{r['status']}{' at t = %.2f s' % r['sim_time_s'] if r['status'] != 'complete' else ''}, "
        f"{r['wall_time_s']:.1f} s wall"
        + (f", final mass estimate {r['final_mass_estimate_kg']:.1f} kg" if "final_mass_estimate_kg" in r else "")
        for n, r in results.items())
    skipped = [n for n in names if n not in results]
    if skipped:
        extra += f"\nnot run (interrupted): {', '.join(skipped)}"
    report.write_atomic(out / "table_i.txt", text + "\n" + extra + "\n")
    print(text)
    print(extra)
    print(f"\nresults in {out}")
    return _exit_code(r["status"] for r in results.values())


#: Graph formats `render_graph` writes (DOT always; the others through Graphviz's `dot`).
GRAPH_FORMATS = (".dot", ".svg", ".png", ".pdf")


def render_graph(dot_text: str, out: Path) -> str:
    """Writes ``out`` (.dot, .svg, .png or .pdf) and the .dot beside it; renders with Graphviz's
    ``dot`` when it exists (an SVG records the hash of its DOT, `report.svg_with_source`), and
    says so when it does not. Returns what was written, for the user."""
    out = Path(out)
    if out.suffix not in GRAPH_FORMATS:
        raise CliError(f"--out {str(out)!r}: unknown graph format {out.suffix or '(none)'!r}; "
                       f"one of {', '.join(GRAPH_FORMATS)}")
    report.write_atomic(out.with_suffix(".dot"), dot_text)
    if out.suffix == ".dot":
        return f"wrote {out}"
    if shutil.which("dot") is None:
        return (f"wrote {out.with_suffix('.dot')}; {out.suffix} needs Graphviz's `dot` program, "
                "not found (Debian/Ubuntu: apt-get install graphviz; macOS: brew install graphviz)")
    done = subprocess.run(["dot", f"-T{out.suffix[1:]}"], input=dot_text.encode(), capture_output=True)
    if done.returncode != 0:
        raise CliError(f"Graphviz `dot -T{out.suffix[1:]}` failed: "
                       f"{' '.join(done.stderr.decode(errors='replace').split())[:300]}")
    rendered = report.svg_with_source(done.stdout, dot_text) if out.suffix == ".svg" else done.stdout
    report.write_atomic(out, rendered)
    return f"wrote {out} and {out.with_suffix('.dot')}"


def diagram_dot(scenario, controller: str | None) -> str:
    """The diagram graph of ``scenario`` with ``controller``, as normalised DOT (`report.graphviz_dot`)."""
    from .experiment import make_diagram
    return report.graphviz_dot(make_diagram(scenario, controller=controller, log=False).diagram)


def cmd_diagram(args) -> int:
    scenario = _load(args)
    if args.controller:
        _controller_names(scenario, [args.controller])
    print(render_graph(diagram_dot(scenario, args.controller), Path(args.out)))
    return 0


#: The shipped diagrams: diagrams/NAME.dot and .svg for each controller of the paper scenario.
SHIPPED_DIAGRAM_CONTROLLERS = ("pd", "feedforward", "adaptive")


def shipped_diagrams() -> dict:
    """{file stem: normalised DOT} of the shipped diagrams, as the code exports them now."""
    from .config import default_scenario_path
    scenario = load_scenario(default_scenario_path())
    return {name: diagram_dot(scenario, name) for name in SHIPPED_DIAGRAM_CONTROLLERS}


def cmd_diagrams_update(args) -> int:
    """Regenerates diagrams/ (one DOT + SVG per shipped controller of the paper scenario)."""
    for name, dot_text in shipped_diagrams().items():
        print(render_graph(dot_text, DIAGRAMS_DIR / f"{name}.svg"))
    if shutil.which("dot") is None:
        print("cdpr-drake: the SVGs in diagrams/ were not updated (no Graphviz `dot`)", file=sys.stderr)
        return EXIT_FAILED
    return 0


def cmd_sweep(args) -> int:
    """Runs the scenario's `sweep` section (`run_sweep`); resumes a previous run in --out."""
    from .config.sweep import SweepError, expand
    from .experiment.sweep_results import format_summary
    from .experiment.sweep_runner import dask_executor, default_workers, run_sweep
    scenario = _load(args)
    client = None
    try:
        if args.scheduler:
            if args.workers:
                raise SweepError("--workers is for the local process pool; with --scheduler "
                                 "the Dask cluster's workers run the sweep")
            executor, client = dask_executor(args.scheduler)
        else:
            executor = None
        runs = len(expand(scenario))
        where = f"Dask scheduler {args.scheduler}" if client else \
            f"{args.workers or default_workers()} local worker processes"
        print(f"sweep: {runs} runs on {where}; results in {args.out}", file=sys.stderr)
        result = run_sweep(scenario, args.out, executor=executor, workers=args.workers,
                           isolate=client is not None, retry_failed=args.retry_failed,
                           progress=sys.stderr.isatty())
    except SweepError as e:
        print(f"cdpr-drake: sweep refused: {e}", file=sys.stderr)
        return 2
    finally:
        if client is not None:
            client.close()
    print(format_summary(result.summary))
    bad = [r for r in result.rows if r["status"] != "complete"]
    print(f"\n{len(result.rows)} runs ({result.ran} run now, {result.skipped} finished earlier), "
          f"{len(bad)} not complete{' (reasons in runs.csv)' if bad else ''}; "
          f"{result.wall_time_s / 60:.1f} min; results in {args.out}")
    return 0 if not bad else 1


DESCRIPTION = """\
Simulate and compare controllers of cable-driven parallel robots (CDPR) with Drake.

A SCENARIO is a YAML file describing one experiment: the robot, the simulated truth (friction,
payload), the desired trajectory, the controllers and how long to run. Shipped ones are in
scenarios/ (cogiro_pick_and_place.yaml is the IROS 2013 paper's experiment, static_hold.yaml a
short hold, cube8_qp.yaml a small fully constrained robot). --scenario-text 'YAML' changes fields
on top of the file, e.g. --scenario-text '{duration: 5.0}' for a 5 s run; it can be repeated.
A scenario with a mistake is refused before anything runs, with the field and what is allowed.

Every run writes a results folder: metrics.json (Table I errors, failure counts, timing),
logs.npz, signals.csv, plots (.png), diagram.dot/.svg and scenario.yaml (the resolved
scenario: `cdpr-drake simulate OUT/scenario.yaml --out OUT2` repeats the run exactly).
Long runs show a progress bar on a terminal; Ctrl-C stops cleanly and keeps what was logged
(metrics.json then says partial: true)."""

EPILOG = ("examples:" + __doc__.split("Examples:")[1] + """
exit codes: 0 done; 1 a run failed (or an unexpected error); 2 bad input (scenario or
arguments); 130 interrupted by Ctrl-C. Run `cdpr-drake COMMAND --help` for a command's options.""")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdpr-drake", description=DESCRIPTION, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def common(p):
        p.add_argument("scenario", metavar="SCENARIO",
                       help="scenario YAML file, e.g. scenarios/cogiro_pick_and_place.yaml")
        p.add_argument("--scenario-text", action="append", metavar="YAML",
                       help="YAML overriding fields of the file, e.g. '{duration: 5.0}' or "
                            "'{payload: {mass: 50.0}}' (repeatable; applied in order)")

    p = sub.add_parser("simulate", help="run one controller and write its results folder",
                       description="Run one controller of SCENARIO and write its results folder "
                                   "(metrics.json, logs.npz, signals.csv, plots, diagram, scenario.yaml); "
                                   "prints the Table I metrics.")
    common(p)
    p.add_argument("--controller", metavar="NAME",
                   help="which of the scenario's controllers (the paper's: pd, feedforward, adaptive); "
                        "default: the scenario's `controller` field")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (created)")
    p.add_argument("--meshcat", action="store_true",
                   help="also write DIR/replay.html, a 3-D replay of the run (Meshcat; opens offline)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="run every controller and print the Table I analogue",
                       description="Run each controller of SCENARIO in turn (one results folder each "
                                   "under DIR) and write compare.json and table_i.txt.")
    common(p)
    p.add_argument("--controllers", nargs="+", metavar="NAME",
                   help="a subset of the scenario's controllers (default: all)")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (one subfolder per controller)")
    p.add_argument("--meshcat", action="store_true",
                   help="also write DIR/NAME/replay.html, a 3-D replay of each run (Meshcat; opens offline)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("diagram", help="export the block diagram as a graph (DOT; SVG/PNG with Graphviz)",
                       description="Write the Drake diagram of SCENARIO (systems and their connections) "
                                   "as Graphviz DOT; .svg, .png and .pdf are rendered with Graphviz's "
                                   "`dot` program when it is installed (the .dot is always written).")
    common(p)
    p.add_argument("--controller", metavar="NAME", help="controller in the diagram (default: the scenario's)")
    p.add_argument("--out", required=True, metavar="FILE", help="output file: .dot, .svg, .png or .pdf")
    p.set_defaults(func=cmd_diagram)

    p = sub.add_parser("diagrams-update", help="regenerate the shipped graphs in diagrams/ (`make diagrams`)",
                       description="Rewrite diagrams/NAME.dot and .svg for the paper scenario's "
                                   "controllers (pd, feedforward, adaptive); a test fails when they are stale.")
    p.set_defaults(func=cmd_diagrams_update)

    p = sub.add_parser("sweep", help="run the scenario's sweep (grid / Monte Carlo); write runs.csv, "
                                     "summary.csv/json, summary.png; re-run to resume")
    common(p)
    p.add_argument("--out", required=True, help="results folder (an existing one is resumed)")
    p.add_argument("--workers", type=int, help="local worker processes (default: one per CPU)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster, e.g. tcp://host:8786 (needs cdpr-drake[dask])")
    p.add_argument("--retry-failed", action="store_true",
                   help="also re-run the runs recorded as failed (complete ones are always kept)")
    p.set_defaults(func=cmd_sweep)
    return parser


def main(argv=None) -> int:
    """Runs the command line and returns its exit code; every error becomes one line on stderr
    (set CDPR_DRAKE_TRACEBACK=1 to see the traceback of an unexpected one)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # --help (0) or a usage error (2, argparse printed why)
        return e.code if isinstance(e.code, int) else EXIT_USAGE
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"cdpr-drake: scenario refused: {e}", file=sys.stderr)
        return EXIT_USAGE
    except CliError as e:
        print(f"cdpr-drake: {e}", file=sys.stderr)
        return EXIT_USAGE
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
    sys.exit(main())
