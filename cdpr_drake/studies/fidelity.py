"""The fidelity study: which unmodelled effect moves which cell of the seed paper's Table I.

An ablation from the rigid paper scenario: each effect the controllers do not model (encoder
quantisation, a sensor delay, cable elasticity, drawing-point friction, calibration errors) is
switched on alone at a few levels, then all together, and each of Table I's 12 cells (max and
RMS PTE and OTE of the three paper controllers) is reported as its change from the rigid run,

    change [%] = 100 (c_case - c_rigid) / c_rigid,

per cell c. A study file (``scenarios/studies/cogiro_fidelity.yaml``, `study_file.AblationFile`)
names the base scenario, the controllers and the cases; a case is one scenario override text,
layered on the base as ``--scenario-text`` is. Each case runs as a sweep over the controllers
(`experiment.sweep_runner.run_sweep`, all cases on one executor: local processes or a Dask
cluster, `cdpr-drake study`), in its own folder ``OUT/<case id>_<hash of its text>/``, so a
study resumes case by case and run by run, and a case added (or edited) later runs alone.

The paper measured no pose: its errors are the encoder estimate e_x = -J^+ R e_q (Section V-B's
J^+ R e_q with the winding sign of eq. 1).
Once cables stretch, that estimate and the true pose error differ, so the study says which of
the two it tabulates (``errors``).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

from ..config import load_scenario
from ..config.scenario import SweepConfig
from ..config.sweep import run_id
from ..experiment.sweep_results import read_runs_csv
from ..results.metrics import COMPLETED
from ..experiment.sweep_runner import executor_for, run_sweep
from ..results.plots import new_figure, save_figure
from ..results.report import COLUMN_TITLES, PAPER_TABLE_I, write_atomic
from .paper_fit import CELLS, ROW_LABELS, cell_values, only_controllers
from .study_file import CONTROLLERS, ERROR_PREFIXES, AblationFile, StudyError, read_study_file

#: What an ablation can tabulate (`study_file.AblationFile.table`).
TABLES = ("cells", "final_mass_estimate")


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
    #: a fit file whose fitted values are layered on the base (`overrides`) before the cases run
    fit: Path | None = None
    #: what is tabulated, one of `TABLES`
    table: str = "cells"


def load_study(path: str | Path) -> Study:
    """Reads an ablation file (`study_file.AblationFile`, e.g. ``scenarios/studies/cogiro_fidelity.yaml``);
    StudyError naming a bad field."""
    study = read_study_file(path, AblationFile)
    raw = study.data
    base, errors = study.relative("base", raw.base, "a scenario file"), study.errors()
    fit = study.relative("fit", raw.fit, "a fit file") if raw.fit else None
    if not raw.controllers:
        study.refuse("controllers", raw.controllers, "a non-empty list of controller names required")
    if raw.table not in TABLES:
        study.refuse("table", raw.table, f"one of {', '.join(TABLES)} allowed")
    if raw.table == "final_mass_estimate" and "adaptive" not in raw.controllers:
        study.refuse("controllers", raw.controllers, "the adaptive controller among them required "
                     "(table: final_mass_estimate tabulates its estimate)")
    cases = []
    for k, entry in enumerate(raw.cases):
        if not (entry.effect and entry.level and entry.text is not None):
            study.refuse(f"cases[{k}]", dataclasses.asdict(entry), "a mapping {effect, level, text} of strings "
                         "required (effect and level not empty)")
        cases.append(Case(entry.effect, entry.level, entry.text))
    if not cases or cases[0].text.strip():
        study.refuse("cases[0]", dataclasses.asdict(raw.cases[0]) if cases else None,
                     "the reference first: the base itself, {effect: ..., level: ..., text: \"\"}")
    ids = [c.case_id for c in cases]
    for k, case_id in enumerate(ids):
        if case_id in ids[:k]:
            study.refuse(f"cases[{k}]", dataclasses.asdict(raw.cases[k]), f"its id {case_id!r} repeats an earlier case's")
    return Study(base, tuple(raw.controllers), errors, tuple(cases), fit=fit, table=raw.table)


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



def run_study(study: Study, out: str | Path, *, workers: int = 1, executor=None, isolate: bool = False,
              cases=None, progress: bool = False) -> dict:
    """Runs every case (or those of ``cases``, by id) as a sweep into ``out/<case folder>``, all on
    ``executor`` (default: a process pool of ``workers``; ``isolate``: each run in a subprocess
    of its worker, as on a Dask cluster); finished runs are skipped. Returns {case id: SweepResult}."""
    chosen = [c for c in study.cases if cases is None or c.case_id in cases]
    unknown = sorted(set(cases or ()) - {c.case_id for c in study.cases})
    if unknown:
        raise StudyError(f"--cases {unknown[0]!r}: not a case of the study; one of "
                         f"{', '.join(c.case_id for c in study.cases)}")
    scenarios = {c.case_id: case_scenario(study, c) for c in chosen}  # refuse before running
    shared = contextlib.nullcontext((executor, isolate)) if executor is not None else executor_for(workers)
    results = {}
    with shared as (pool, isolated):
        for case in chosen:
            start = time.perf_counter()
            results[case.case_id] = run_sweep(scenarios[case.case_id], Path(out) / case.folder,
                                              executor=pool, isolate=isolated, progress=progress)
            if progress:
                print(f"{case.case_id}: {time.perf_counter() - start:.0f} s", file=sys.stderr)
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
    fig = new_figure(1.0 + 0.62 * len(cells) + 2.6, 1.4 + 0.36 * len(rows))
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
    save_figure(fig, path, tight=True)  # the long case labels included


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
