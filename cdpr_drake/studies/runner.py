"""``cdpr-drake study``: a study file run to its tables, on local workers or a Dask cluster.

An ablation file (`study_file.AblationFile`) runs its cases (`fidelity.run_study`) and writes
ablation.csv/.md/.png (``table: cells``) or mass_estimates.md (``table: final_mass_estimate``);
with ``fit: FILE`` the fit runs first in OUT/fit and its values are layered on the base, the
cases then in OUT/<hash of those values>/. A fit file (`study_file.FitFile`) runs the fit
(`paper_fit.run_fit`) and writes fit.md, fit.json and held_out.md. Every sweep is a resumable
folder: the same command again runs only what is missing.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

from ..config import load_scenario
from ..config.sweep import run_id
from ..experiment.sweep_runner import executor_for
from ..results.report import write_atomic
from . import fidelity, paper_fit
from .study_file import FitFile, StudyError, read_study_file


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _fit(fit: paper_fit.Fit, out: Path, tables: Path, pool, isolate: bool, progress: bool) -> dict:
    """Runs (or resumes) ``fit`` in ``out``; writes fit.md, fit.json and held_out.md to ``tables``."""
    report = paper_fit.run_fit(fit, out, executor=pool, isolate=isolate, progress=progress)
    write_atomic(tables / "fit.md", paper_fit.fit_markdown(report))
    write_atomic(tables / "fit.json", json.dumps({k: v for k, v in report.items() if k != "points"},
                                                indent=1, default=str))
    print(paper_fit.fit_markdown(report))
    held = paper_fit.held_out(paper_fit.fitted_scenario(fit, report["values"]))
    write_atomic(tables / "held_out.md", paper_fit.held_out_markdown(held))
    print(paper_fit.held_out_markdown(held))
    return report


def _ablation(study: fidelity.Study, out: Path, tables: Path, pool, isolate: bool, cases,
              progress: bool) -> list:
    """Runs ``study``'s cases in ``out`` (its fit first, when it has one); returns the tables
    written (none with ``cases``: only some cases ran)."""
    if study.fit is not None:
        fit = paper_fit.load_fit(study.fit)
        report = _fit(fit, out / "fit", tables, pool, isolate, progress)
        overrides = tuple(paper_fit.fitted_overrides(fit, load_scenario(fit.base), report["values"]))
        study = dataclasses.replace(study, overrides=overrides)
        out = out / run_id(list(overrides))[:8]
    fidelity.run_study(study, out, executor=pool, isolate=isolate, cases=cases, progress=progress)
    if cases is not None:
        return []
    if study.table == "final_mass_estimate":
        text = fidelity.mass_markdown(fidelity.case_column(study, out, "final_mass_estimate_kg", "adaptive"))
        write_atomic(tables / "mass_estimates.md", text)
        print(text)
        return [tables / "mass_estimates.md"]
    table = fidelity.effect_table(study, out)
    paths = fidelity.write_table(table, tables)
    print(fidelity.table_markdown(table))
    return paths


def run_study_file(path: str | Path, out: str | Path, *, tables: str | Path | None = None,
                   workers: int | None = None, scheduler: str | None = None, cases=None,
                   progress: bool = False) -> list:
    """Runs the study file ``path`` into ``out`` (module docstring) on ``workers`` local
    processes or the Dask scheduler at ``scheduler``, writing its tables to ``tables`` (default
    ``out``); returns their paths. StudyError, ScenarioError or SweepError before anything runs
    when a file is refused."""
    out = Path(out)
    tables = Path(tables) if tables is not None else out
    study_file = read_study_file(path)
    if isinstance(study_file.data, FitFile):
        if cases is not None:
            raise StudyError(f"--cases: {path} is a fit (parameters, stages), which has no cases")
        study = paper_fit.load_fit(path)
    else:
        study = fidelity.load_study(path)
        for case in study.cases:                  # every case's scenario, refused before running
            fidelity.case_scenario(study, case)
    tables.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with executor_for(workers, scheduler) as (pool, isolate):
        if isinstance(study, paper_fit.Fit):
            _fit(study, out, tables, pool, isolate, progress)
            written = [tables / "fit.md", tables / "fit.json", tables / "held_out.md"]
        else:
            written = _ablation(study, out, tables, pool, isolate, cases, progress)
    _say(f"study: {time.perf_counter() - start:.0f} s")
    return written
