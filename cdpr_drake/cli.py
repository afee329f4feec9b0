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
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from . import plots, report
from .scenario import ScenarioError, dump_scenario, load_scenario

DIAGRAMS_DIR = Path(__file__).resolve().parent.parent / "diagrams"


class Progress:
    """A one-line progress bar of simulated time and real-time factor (only on a terminal)."""

    def __init__(self, label: str, duration: float, enabled: bool):
        self.label, self.duration, self.enabled = label, duration, enabled

    def __call__(self, sim_time: float, wall: float) -> None:
        if not self.enabled:
            return
        width = 30
        done = int(width * sim_time / self.duration)
        rtf = sim_time / wall if wall > 0 else 0.0
        sys.stderr.write(f"\r{self.label:<12} [{'#' * done}{'.' * (width - done)}] "
                         f"{sim_time:6.1f}/{self.duration:.1f} s  x{rtf:4.1f} real time")
        sys.stderr.flush()
        if sim_time >= self.duration:
            sys.stderr.write("\n")


def _truth_for_plots(scenario, model, logs):
    """True mass, COM (platform frame) and friction over the log's times, for Fig. 10."""
    from .diagram import scenario_payload
    from .scenario import per_winch
    t, payload = logs["payload"]
    mass = model.platform_mass + payload[:, 0]
    com = (model.platform_mass * model.platform_com + payload[:, 1:4]) / mass[:, None]
    m = model.num_cables
    friction = scenario.plant.friction
    del scenario_payload
    return {"mass": mass, "com": com, "dry": per_winch(friction.dry, m, "plant.friction.dry"),
            "viscous": per_winch(friction.viscous, m, "plant.friction.viscous")}


def run_one(scenario, name: str, out: Path, *, progress: bool) -> dict:
    """Simulates one controller and writes its results folder; returns its metrics."""
    from .simulation import simulate
    run = simulate(scenario, controller=name,
                   progress=Progress(name, scenario.duration, progress), keep_diagram=True)
    out.mkdir(parents=True, exist_ok=True)
    report.write_atomic(out / "scenario.yaml", dump_scenario(scenario))
    if run.logs and len(run.logs["pose"][0]):
        report.write_logs(out, run.logs)
        plots.tracking_errors(name, run.logs, out / "tracking_errors.png")
        plots.motor_torques(name, run.logs, out / "motor_torques.png")
        if "parameter_estimates" in run.logs:
            plots.parameter_estimates(run.logs, run.handles.model.num_cables,
                                      _truth_for_plots(scenario, run.handles.model, run.logs),
                                      out / "parameter_estimates.png")
    report.write_atomic(out / "diagram.dot", run.handles.diagram.GetGraphvizString())
    metrics = dict(run.metrics, controller=name, partial=run.status != "complete")
    report.write_json(out / "metrics.json", metrics)
    return metrics


def _load(args) -> "object":
    return load_scenario(args.scenario, overrides=args.scenario_text or ())


def cmd_simulate(args) -> int:
    scenario = _load(args)
    name = args.controller or scenario.controller
    metrics = run_one(scenario, name, Path(args.out), progress=sys.stderr.isatty())
    print(report.table_i({name: metrics}))
    print(f"\n{metrics['status']}{': ' + metrics['reason'] if metrics['reason'] else ''}; "
          f"{metrics['sim_time_s']:.1f} s simulated in {metrics['wall_time_s']:.1f} s; "
          f"results in {args.out}")
    return 0 if metrics["status"] == "complete" else 1


def cmd_compare(args) -> int:
    scenario = _load(args)
    out = Path(args.out)
    names = args.controllers or list(scenario.controllers)
    results = {}
    for name in names:
        results[name] = run_one(scenario, name, out / name, progress=sys.stderr.isatty())
    report.write_json(out / "compare.json", results)
    text = ("Table I analogue (true pose errors; 'paper' = real CoGiRo, Lamaury et al. 2013)\n"
            + report.table_i(results)
            + "\n\nThe paper's own estimate e_x = J^+ R e_q (all the real robot could measure)\n"
            + report.table_i(results, estimated=True) + "\n")
    extra = "\n".join(
        f"{n:<12} TD failures {r.get('td_failures')}, slack samples {r.get('slack_events')}, "
        f"tensions [{r.get('min_tension_n', float('nan')):.0f}, {r.get('max_tension_n', float('nan')):.0f}] N, "
        f"{r['status']}, {r['wall_time_s']:.1f} s wall"
        + (f", final mass estimate {r['final_mass_estimate_kg']:.1f} kg" if "final_mass_estimate_kg" in r else "")
        for n, r in results.items())
    report.write_atomic(out / "table_i.txt", text + "\n" + extra + "\n")
    print(text)
    print(extra)
    print(f"\nresults in {out}")
    return 0 if all(r["status"] == "complete" for r in results.values()) else 1


def render_graph(dot_text: str, out: Path) -> str:
    """Writes ``out`` (.dot, .svg or .png); renders with Graphviz's ``dot`` when it exists."""
    out = Path(out)
    if out.suffix == ".dot":
        report.write_atomic(out, dot_text)
        return f"wrote {out}"
    report.write_atomic(out.with_suffix(".dot"), dot_text)
    if shutil.which("dot") is None:
        return (f"wrote {out.with_suffix('.dot')}; {out.suffix} needs Graphviz's `dot` program, "
                "not found (Debian: apt-get install graphviz)")
    rendered = subprocess.run(["dot", f"-T{out.suffix[1:]}"], input=dot_text.encode(),
                              capture_output=True, check=True).stdout
    report.write_atomic(out, rendered)
    return f"wrote {out} and {out.with_suffix('.dot')}"


def diagram_dot(scenario, controller: str | None) -> str:
    from .diagram import make_diagram
    return make_diagram(scenario, controller=controller, log=False).diagram.GetGraphvizString()


def cmd_diagram(args) -> int:
    scenario = _load(args)
    print(render_graph(diagram_dot(scenario, args.controller), Path(args.out)))
    return 0


def cmd_diagrams_update(args) -> int:
    """Regenerates diagrams/ (one DOT + SVG per shipped controller of the paper scenario)."""
    from .scenario import default_scenario_path
    scenario = load_scenario(default_scenario_path())
    for name in scenario.controllers:
        print(render_graph(diagram_dot(scenario, name), DIAGRAMS_DIR / f"{name}.svg"))
    return 0


def cmd_sweep(args) -> int:
    """Runs the scenario's `sweep` section (sweep.run_sweep); resumes a previous run in --out."""
    from . import sweep
    scenario = _load(args)
    client = None
    try:
        if args.scheduler:
            if args.workers:
                raise sweep.SweepError("--workers is for the local process pool; with --scheduler "
                                       "the Dask cluster's workers run the sweep")
            executor, client = sweep.dask_executor(args.scheduler)
        else:
            executor = None
        runs = len(sweep.expand(scenario))
        where = f"Dask scheduler {args.scheduler}" if client else \
            f"{args.workers or sweep.default_workers()} local worker processes"
        print(f"sweep: {runs} runs on {where}; results in {args.out}", file=sys.stderr)
        result = sweep.run_sweep(scenario, args.out, executor=executor, workers=args.workers,
                                 isolate=client is not None, retry_failed=args.retry_failed,
                                 progress=sys.stderr.isatty())
    except sweep.SweepError as e:
        print(f"cdpr-drake: sweep refused: {e}", file=sys.stderr)
        return 2
    finally:
        if client is not None:
            client.close()
    print(sweep.format_summary(result.summary))
    bad = [r for r in result.rows if r["status"] != "complete"]
    print(f"\n{len(result.rows)} runs ({result.ran} run now, {result.skipped} finished earlier), "
          f"{len(bad)} not complete{' (reasons in runs.csv)' if bad else ''}; "
          f"{result.wall_time_s / 60:.1f} min; results in {args.out}")
    return 0 if not bad else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cdpr-drake",
        description="Simulate and compare controllers of cable-driven parallel robots (Drake). "
                    "A SCENARIO is a YAML file (see scenarios/); --scenario-text adds YAML overrides.",
        epilog=__doc__.split("Examples:")[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p):
        p.add_argument("scenario", help="scenario YAML file, e.g. scenarios/cogiro_pick_and_place.yaml")
        p.add_argument("--scenario-text", action="append", metavar="YAML",
                       help="YAML overriding the file, e.g. '{duration: 5.0}' (repeatable)")

    p = sub.add_parser("simulate", help="run one controller; write metrics.json, logs, plots")
    common(p)
    p.add_argument("--controller", help="controller name in the scenario (pd, feedforward, adaptive)")
    p.add_argument("--out", required=True, help="results folder")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="run every controller; print the Table I analogue")
    common(p)
    p.add_argument("--controllers", nargs="+", help="subset of the scenario's controllers")
    p.add_argument("--out", required=True, help="results folder (one subfolder per controller)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("diagram", help="export the diagram graph (DOT; SVG/PNG with Graphviz)")
    common(p)
    p.add_argument("--controller", help="controller name in the scenario")
    p.add_argument("--out", required=True, help="output file: .dot, .svg or .png")
    p.set_defaults(func=cmd_diagram)

    p = sub.add_parser("diagrams-update", help="regenerate the shipped graphs in diagrams/")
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
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"cdpr-drake: scenario refused: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ncdpr-drake: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
