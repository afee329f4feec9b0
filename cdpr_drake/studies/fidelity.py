"""The fidelity study: which unmodelled effect moves which cell of the seed paper's Table I.

An ablation from the rigid paper scenario: each effect the controllers do not model (encoder
quantisation, a sensor delay, cable elasticity, drawing-point friction, calibration errors) is
switched on alone at a few levels, then all together, and each of Table I's 12 cells (max and
RMS PTE and OTE of the three paper controllers) is reported as its change from the rigid run,

    change [%] = 100 (c_case - c_rigid) / c_rigid,

per cell c. A study file (``scenarios/studies/cogiro_fidelity.yaml``) names the base scenario,
the controllers and the cases; a case is one scenario override text, layered on the base as
``--scenario-text`` is. Each case runs as a sweep over the controllers (`experiment.sweep_runner.run_sweep`, all
cases on one shared process pool), in its own folder ``OUT/<case id>_<hash of its text>/``, so a study resumes
case by case and run by run, and a case added (or edited) later runs alone.

The paper measured no pose: its errors are the encoder estimate e_x = -J^+ R e_q (Section V-B's
J^+ R e_q with the winding sign of eq. 1).
Once cables stretch, that estimate and the true pose error differ, so the study says which of
the two it tabulates (``errors``).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

from . import paper_fit
from ..config import ScenarioError, load_scenario
from ..config.scenario import SweepConfig
from ..config.sweep import SweepError, run_id
from ..experiment.sweep_results import read_runs_csv
from ..results.metrics import COMPLETED
from ..experiment.sweep_runner import process_pool, run_sweep
from .paper_fit import (CELLS, CONTROLLERS, ERROR_PREFIXES, ROW_LABELS, StudyError, cell_values,
                        only_controllers, read_study_file, study_base)
from ..results.plots import _figure, _save
from ..results.report import COLUMN_TITLES, PAPER_TABLE_I, write_atomic



@dataclasses.dataclass(frozen=True)
class Case:
    """One configuration of the plant: an effect at one level, as a scenario override text."""

    effect: str
    level: str
    text: str

    @property
    def case_id(self) -> str:
        """A folder name: the effect and level in lower case, runs of other characters as '_'."""
        return re.sub(r"[^a-z0-9]+", "_", f"{self.effect} {self.level}".lower()).strip("_")

    @property
    def folder(self) -> str:
        """Its runs' folder: the id and a hash of the text, so an edited case runs anew."""
        return f"{self.case_id}_{run_id([self.text])[:6]}"


@dataclasses.dataclass(frozen=True)
class Study:
    """A study file: the base scenario, the controllers, the errors tabulated and the cases
    (the first is the reference, the base itself: an empty text)."""

    base: Path
    controllers: tuple
    errors: str
    cases: tuple
    #: override texts layered on the base before each case's (e.g. the fitted values)
    overrides: tuple = ()


def load_study(path: str | Path) -> Study:
    """Reads a study file (see ``scenarios/studies/cogiro_fidelity.yaml``); StudyError on a mistake.

    Fields: ``base`` (a scenario file, relative to the study file), ``controllers`` (names of
    the base's controllers), ``errors`` (`ERROR_PREFIXES`), ``cases`` (a list of {effect,
    level, text}; the first the reference, the base itself: ``text: ""``).
    """
    raw, refuse = read_study_file(path, ("base", "controllers", "errors", "cases"))
    base = study_base(path, raw, refuse)
    controllers = raw.get("controllers", list(CONTROLLERS))
    if not (isinstance(controllers, list) and controllers and all(isinstance(c, str) for c in controllers)):
        refuse("controllers", controllers, "a non-empty list of controller names required")
    errors = raw.get("errors", "encoder_estimate")
    if errors not in ERROR_PREFIXES:
        refuse("errors", errors, f"one of {', '.join(ERROR_PREFIXES)} allowed")
    cases = []
    for k, entry in enumerate(raw.get("cases") or []):
        if not (isinstance(entry, dict) and set(entry) == {"effect", "level", "text"}
                and all(isinstance(entry[f], str) for f in entry)):
            refuse(f"cases[{k}]", entry, "a mapping {effect, level, text} of strings required")
        cases.append(Case(entry["effect"], entry["level"], entry["text"]))
    if not cases or cases[0].text.strip():
        refuse("cases[0]", cases[0] if cases else None,
               "the reference first: the base itself, {effect: ..., level: ..., text: \"\"}")
    ids = [c.case_id for c in cases]
    for k, case_id in enumerate(ids):
        if case_id in ids[:k]:
            refuse(f"cases[{k}]", cases[k], f"its id {case_id!r} repeats an earlier case's")
    return Study(base, tuple(controllers), errors, tuple(cases))


def case_scenario(study: Study, case: Case):
    """The base scenario with the study's overrides and ``case``'s text layered on, holding and swept over the study's
    controllers only (ScenarioError naming the text if the scenario refuses it)."""
    scenario = load_scenario(study.base, overrides=[*study.overrides, *([case.text] if case.text.strip() else [])])
    missing = [c for c in study.controllers if c not in scenario.controllers]
    if missing:
        raise StudyError(f"controllers: {missing} are not controllers of {study.base} "
                         f"(it has {', '.join(scenario.controllers)})")
    return dataclasses.replace(scenario, sweep=SweepConfig(grid={"controller": list(study.controllers)}),
                               **only_controllers(scenario, study.controllers))



def run_study(study: Study, out: str | Path, *, workers: int = 1, cases=None,
              progress: bool = False) -> dict:
    """Runs every case (or those of ``cases``, by id) as a sweep into ``out/<case folder>``, all on
    one process pool of ``workers``; finished runs are skipped. Returns {case id: SweepResult}."""
    chosen = [c for c in study.cases if cases is None or c.case_id in cases]
    scenarios = {c.case_id: case_scenario(study, c) for c in chosen}  # refuse before running
    pool = process_pool(workers)
    try:
        results = {}
        for case in chosen:
            start = time.perf_counter()
            results[case.case_id] = run_sweep(scenarios[case.case_id], Path(out) / case.folder,
                                              executor=pool, progress=progress)
            if progress:
                print(f"{case.case_id}: {time.perf_counter() - start:.0f} s", file=sys.stderr)
    finally:
        pool.shutdown(wait=True)
    return results


# --- the table -------------------------------------------------------------------------------

def read_case(out: str | Path, case: Case, prefix: str) -> dict:
    """The cell values of one finished case folder (StudyError if it has not run)."""
    rows = list(read_runs_csv(Path(out) / case.folder / "runs.csv").values())
    if not rows:
        raise StudyError(f"{Path(out) / case.folder}: no runs.csv (run the study first)")
    return cell_values(rows, prefix)


def case_column(study: Study, out: str | Path, column: str, controller: str) -> list:
    """[(case, value of ``column`` in ``controller``'s run)] of a finished study folder, e.g.
    the adaptive controller's final mass estimate per case (None for a run not complete)."""
    out_rows = []
    for case in study.cases:
        rows = [r for r in read_runs_csv(Path(out) / case.folder / "runs.csv").values()
                if r["controller"] == controller]
        if not rows:
            raise StudyError(f"{Path(out) / case.folder}: no {controller} run (run the study first)")
        out_rows.append((case, rows[0].get(column) if rows[0]["status"] in COMPLETED else None))
    return out_rows


def changes(values: dict, reference: dict) -> dict:
    """{cell: 100 (value - reference) / reference} [%], the change of every cell of ``values``."""
    return {cell: 100.0 * (v - reference[cell]) / reference[cell] for cell, v in values.items()}


@dataclasses.dataclass
class EffectTable:
    """The ablation: per case, its 12 cell values and their changes from the reference."""

    errors: str
    cases: list            # Case, the reference first
    values: list           # per case {cell: value}
    changes: list          # per case {cell: change [%]}


def effect_table(study: Study, out: str | Path) -> EffectTable:
    """The table of a finished study folder."""
    prefix = ERROR_PREFIXES[study.errors]
    values = [read_case(out, c, prefix) for c in study.cases]
    return EffectTable(study.errors, list(study.cases), values, [changes(v, values[0]) for v in values])


def table_csv(table: EffectTable) -> str:
    """One row per (case, cell): effect, level, case id, controller, metric, value, change [%]."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["case", "effect", "level", "controller", "metric", "errors", "value", "change_pct"])
    for case, values, change in zip(table.cases, table.values, table.changes):
        for cell in CELLS:
            if cell in values:
                writer.writerow([case.case_id, case.effect, case.level, cell[0], cell[1], table.errors,
                                 repr(values[cell]), repr(change[cell])])
    return buffer.getvalue()


def read_table_csv(path: str | Path) -> tuple[str, dict]:
    """(errors, {(case id, controller, metric): (value, change [%])}) of a `table_csv` file."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows[0]["errors"], {(r["case"], r["controller"], r["metric"]): (float(r["value"]), float(r["change_pct"]))
                               for r in rows}


def _format_value(key: str, value: float) -> str:
    return f"{value:.3g}" if key.endswith("_mm") else f"{value:.2e}"


def _format_change(change: float) -> str:
    if not math.isfinite(change):
        return "failed"
    if abs(change) < 0.05:
        return "0"
    return f"{change:+.0f}" if abs(change) >= 9.5 else f"{change:+.1f}"


def table_markdown(table: EffectTable) -> str:
    """The README table: the reference values, then each case's change of each cell [%]."""
    cells = [c for c in CELLS if c in table.values[0]]
    head = "| effect | level | " + " | ".join(
        f"{COLUMN_TITLES.get(c, c)} {ROW_LABELS[k]}" for c, k in cells) + " |"
    lines = [head, "|" + "---|" * (len(cells) + 2)]
    lines.append(f"| {table.cases[0].effect} | {table.cases[0].level} (value) | " + " | ".join(
        _format_value(k, table.values[0][(c, k)]) for c, k in cells) + " |")
    paper = [PAPER_TABLE_I.get(c, {}).get(k) for c, k in cells]
    if all(p is not None for p in paper):
        lines.append("| paper | real CoGiRo (vs rigid) | " + " | ".join(
            _format_change(100.0 * (p - table.values[0][cell]) / table.values[0][cell])
            for p, cell in zip(paper, cells)) + " |")
    for case, change in zip(table.cases[1:], table.changes[1:]):
        lines.append(f"| {case.effect} | {case.level} | " + " | ".join(
            _format_change(change[cell]) for cell in cells) + " |")
    return "\n".join(lines) + "\n"


def plot_effects(table: EffectTable, path: str | Path) -> None:
    """The ablation at a glance: a case x cell map coloured by the change (symmetric log scale,
    red = the error grows, blue = it shrinks), each square labelled with its change [%]."""
    from matplotlib.colors import SymLogNorm
    cells = [c for c in CELLS if c in table.values[0]]
    paper = [PAPER_TABLE_I.get(c, {}).get(k) for c, k in cells]
    rows = [("paper (real CoGiRo) vs rigid", [100.0 * (p - table.values[0][cell]) / table.values[0][cell]
                                     for p, cell in zip(paper, cells)])] if all(
        p is not None for p in paper) else []
    rows += [(f"{c.effect}: {c.level}", [ch[cell] for cell in cells])
             for c, ch in zip(table.cases[1:], table.changes[1:])]
    data = np.array([r[1] for r in rows], dtype=float)
    fig = _figure(1.0 + 0.62 * len(cells) + 2.6, 1.4 + 0.36 * len(rows))
    ax = fig.add_subplot()
    norm = SymLogNorm(linthresh=1.0, vmin=-100.0, vmax=100.0, base=10)
    image = ax.imshow(np.clip(np.nan_to_num(data, nan=0.0), -100, 100), cmap="RdBu_r", norm=norm,
                      aspect="auto")
    for i in range(data.shape[0]):
        for j in range(data.shape[1]):
            ax.text(j, i, _format_change(data[i, j]), ha="center", va="center", fontsize=7,
                    color="white" if abs(data[i, j]) > 40 else "black")
    ax.set_xticks(range(len(cells)), [f"{ROW_LABELS[k]}" for _, k in cells], rotation=60, fontsize=7)
    ax.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=7)
    for j in range(4, len(cells), 4):
        ax.axvline(j - 0.5, color="black", lw=1.2)
    if paper and rows and rows[0][0].startswith("paper"):
        ax.axhline(0.5, color="black", lw=1.2)
    for k, name in enumerate(dict.fromkeys(c for c, _ in cells)):
        ax.text(4 * k + 1.5, -0.8, COLUMN_TITLES.get(name, name), ha="center", va="bottom", fontsize=8)
    fig.colorbar(image, ax=ax, label="change from the reference run [%] (symmetric log)", shrink=0.8)
    fig.suptitle(f"Table I cells ({table.errors.replace('_', ' ')} errors): change from the rigid "
                 "paper scenario", fontsize=9)
    _save(fig, path, tight=True)  # the long case labels included


def write_table(table: EffectTable, folder: str | Path) -> list:
    """ablation.csv, ablation.md and ablation.png in ``folder``; returns their paths."""
    folder = Path(folder)
    paths = [folder / "ablation.csv", folder / "ablation.md", folder / "ablation.png"]
    write_atomic(paths[0], table_csv(table))
    write_atomic(paths[1], table_markdown(table))
    plot_effects(table, paths[2])
    return paths


def mass_markdown(rows: list) -> str:
    """The README table of `case_column` rows of final mass estimates."""
    lines = ["| case | adaptive estimate of the unloaded platform at 60 s [kg] |", "|---|---|"]
    for case, value in rows:
        lines.append(f"| {case.effect}: {case.level} | {'failed' if value is None else f'{value:.1f}'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    """``python -m cdpr_drake.studies.fidelity STUDY --out DIR [--fit FIT] [--mass-study STUDY]
    [--table DIR] [--workers N]``: the ablation; with ``--fit`` the fit to Table I
    (`paper_fit`) and the held-out checks of its result; with ``--mass-study`` the unloaded
    mass estimate of each of that study's cases (on the fitted robot when there is a fit)."""
    parser = argparse.ArgumentParser(prog="python -m cdpr_drake.studies.fidelity", description=__doc__.split("\n\n")[0])
    parser.add_argument("study", help="a study file (scenarios/studies/cogiro_fidelity.yaml)")
    parser.add_argument("--fit", help="a fit file (scenarios/studies/cogiro_table_i_fit.yaml): fit to Table I")
    parser.add_argument("--mass-study", help="a study file of the adaptive controller's unloaded mass "
                        "estimate (scenarios/studies/cogiro_150kg.yaml)")
    parser.add_argument("--out", required=True, help="runs folder (one sweep folder per case; resumed)")
    parser.add_argument("--table", help="where to write ablation.*, fit.*, held_out.md, mass_estimates.md "
                        "(default: --out)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--cases", nargs="+", metavar="ID", help="run only these cases (ids), no table")
    args = parser.parse_args(argv)
    folder = Path(args.table or args.out)
    try:
        study = load_study(args.study)
        fit = paper_fit.load_fit(args.fit) if args.fit else None
        mass_study = load_study(args.mass_study) if args.mass_study else None
        start = time.perf_counter()
        run_study(study, args.out, workers=args.workers, cases=args.cases, progress=True)
        print(f"ablation: {time.perf_counter() - start:.0f} s", file=sys.stderr)
        if args.cases is None:
            table = effect_table(study, args.out)
            for path in write_table(table, folder):
                print(f"wrote {path}")
            print(table_markdown(table))
        if fit is not None:
            report = paper_fit.run_fit(fit, Path(args.out) / "fit", workers=args.workers, progress=True)
            write_atomic(folder / "fit.md", paper_fit.fit_markdown(report))
            write_atomic(folder / "fit.json", json.dumps({k: v for k, v in report.items() if k != "points"},
                                                        indent=1, default=str))
            print(paper_fit.fit_markdown(report))
            held = paper_fit.held_out(paper_fit.fitted_scenario(fit, report["values"]))
            write_atomic(folder / "held_out.md", paper_fit.held_out_markdown(held))
            print(paper_fit.held_out_markdown(held))
            print(f"fit and held-out: {time.perf_counter() - start:.0f} s", file=sys.stderr)
        if mass_study is not None:
            mass_out = Path(args.out) / "mass"
            if fit is not None:   # the candidates on the calibrated robot: the fit's values, a folder each
                overrides = tuple(paper_fit.fitted_overrides(fit, load_scenario(fit.base), report["values"]))
                mass_study = dataclasses.replace(mass_study, overrides=overrides)
                mass_out = mass_out / run_id(list(overrides))[:8]
            run_study(mass_study, mass_out, workers=args.workers, progress=True)
            text = mass_markdown(case_column(mass_study, mass_out, "final_mass_estimate_kg", "adaptive"))
            write_atomic(folder / "mass_estimates.md", text)
            print(text)
        print(f"study: {time.perf_counter() - start:.0f} s", file=sys.stderr)
    except (StudyError, ScenarioError, SweepError) as e:
        print(f"fidelity: refused: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
