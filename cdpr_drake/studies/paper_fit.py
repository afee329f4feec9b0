"""Fitting the unknown parameters of the realistic CoGiRo to the seed paper's Table I.

The objective is the RMS log residual over the cells of a stage's controllers,

    J = sqrt( (1 / N) sum_cells log(c_sim / c_paper)^2 ),

so a factor 2 too large and a factor 2 too small weigh the same and J = log(1.5) = 0.405 is
"every cell within a factor 1.5 on average". A point whose runs count a TD failure, a slack cable
or a failed forward kinematics (the controllers' pose estimate frozen: the encoder lengths fit
no rigid pose to 1 cm RMS, e.g. soft cables under the pallet) is refused, J = inf: the paper's
robot ran the task without them, so such a plant is not that robot whatever its cells. A fit file
(``scenarios/studies/cogiro_table_i_fit.yaml``) names each parameter (a scenario field path; or
a factor on a vector field, ``scales``), its grid, its physically plausible range and the
reason for that range, and the stages: first the
plant on the no-feedforward and feedforward columns, where no adaptation gain enters, then the
adaptive column with the plant fixed. A stage is

1. a grid: one sweep (`experiment.sweep_runner.run_sweep`) over the Cartesian product of its
   parameters' grids and its controllers, the other parameters at their current values;
2. a local refinement: coordinate search from the grid's best point, each parameter in turn
   moved down and up within its range (one sweep of the two values), kept when J falls: by a
   factor f (``log: true``; ``refine.step``), by half its grid spacing (linear), by 1
   (integer); the moves shrink to sqrt(f) and half after each round (`Parameter.neighbours`).

All sweeps share one executor (local processes or a Dask cluster, `cdpr-drake study`); each is
a resumable folder under ``OUT/``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
import time
from pathlib import Path

import numpy as np

from .. import layouts
from ..config import build_model, load_scenario
from ..config.scenario import SweepConfig
from ..config.sweep import base_text, override_texts, run_id
from ..experiment import simulate
from ..experiment.sweep_runner import executor_for, run_sweep
from ..results.metrics import COMPLETED, estimated_errors
from ..results.report import COLUMN_TITLES, PAPER_TABLE_I, ROWS, write_json
from .study_file import CONTROLLERS, ERROR_PREFIXES, FitFile, StudyError, read_study_file


#: Short labels of Table I's rows (`report.ROWS` order).
ROW_LABELS = {"max_pte_mm": "max PTE", "max_ote_rad": "max OTE", "rms_pte_mm": "RMS PTE",
              "rms_ote_rad": "RMS OTE"}
#: The 12 cells of Table I as (controller, metric), controller by controller.
CELLS = tuple((c, key) for c in CONTROLLERS for _, key in ROWS)


def cell_values(rows: list[dict], prefix: str) -> dict:
    """{(controller, metric): value} from one case's sweep rows; NaN for a run not complete."""
    out = {}
    for row in rows:
        complete = row["status"] in COMPLETED
        for _, key in ROWS:
            value = row.get(prefix + key)
            if complete and value is None:
                raise StudyError(f"runs.csv has no column {prefix + key!r} (errors: "
                                 f"{'encoder_estimate' if prefix else 'true_pose'})")
            out[(row["controller"], key)] = float(value) if complete else math.nan
    return out


def only_controllers(scenario, names) -> dict:
    """The ``controllers`` (and ``controller``) fields of ``scenario`` keeping only ``names``:
    a study's runs then do not depend on the base's other controllers (a controller added to
    the base later leaves the finished runs resumable)."""
    return {"controllers": {n: scenario.controllers[n] for n in names},
            "controller": scenario.controller if scenario.controller in names else names[0]}

@dataclasses.dataclass(frozen=True)
class Parameter:
    """One unknown: a scenario field (``path``), or a factor on the vector ``scales`` written to
    that field; its grid, plausible range [low, high], scale and the reason for the range."""

    name: str
    path: str
    grid: tuple
    low: float
    high: float
    log: bool = False
    integer: bool = False
    scales: tuple | None = None
    reason: str = ""
    # its value in the stages before its own (None: the first grid value), so that a fit does
    # not depend on the base's value of a parameter it fits, e.g. when the base holds its result
    start: float | None = None

    def field_value(self, value):
        """What the scenario field gets for the parameter ``value`` (a whole float for an
        integer: the sweep writes it to an int field as an int)."""
        if self.scales is not None:
            return [value * s for s in self.scales]
        return float(round(value)) if self.integer else float(value)

    def neighbours(self, value, factor: float, round_: int) -> list:
        """The two candidates of refinement round ``round_`` (0, 1, ...) around ``value``,
        inside the range, distinct: value / f and value * f with f = factor^(1/2^round) (log),
        value -+ h / 2^round with h half the smallest grid spacing (a quarter of the range for
        a one-value grid) (linear), value -+ 1 (integer)."""
        if self.integer:
            out = [value - 1, value + 1]
        elif self.log:
            f = factor ** (0.5 ** round_)
            out = [value / f, value * f]
        else:
            grid = sorted(set(self.grid))
            h = (min(b - a for a, b in zip(grid, grid[1:])) / 2 if len(grid) > 1
                 else (self.high - self.low) / 4) * 0.5 ** round_
            out = [value - h, value + h]
        out = [min(self.high, max(self.low, v)) for v in out]
        return [v for k, v in enumerate(out) if not math.isclose(v, value, rel_tol=1e-9) and v not in out[:k]]


@dataclasses.dataclass(frozen=True)
class Stage:
    name: str
    controllers: tuple
    parameters: tuple


@dataclasses.dataclass(frozen=True)
class Fit:
    base: Path
    errors: str
    parameters: dict       # name -> Parameter
    stages: tuple
    rounds: int
    step: float            # the first refinement factor f


def load_fit(path: str | Path) -> Fit:
    """Reads a fit file (`study_file.FitFile`; the module docstring); StudyError naming a bad field."""
    study = read_study_file(path, FitFile)
    raw = study.data
    base, errors = study.relative("base", raw.base, "a scenario file"), study.errors()
    parameters = {}
    for k, p in enumerate(raw.parameters):
        where = f"parameters[{k}]"
        for field in ("name", "path", "reason"):
            if not getattr(p, field):
                study.refuse(f"{where}.{field}", getattr(p, field), "a non-empty string required")
        if p.name in parameters:
            study.refuse(f"{where}.name", p.name, "a name no other parameter has required")
        low, high = p.range if len(p.range) == 2 else (None, None)
        if low is None or not (low <= high and (low > 0 or not p.log)):
            study.refuse(f"{where}.range", p.range, "[low, high] with low <= high (low > 0 when log) required")
        if not (p.grid and all(low <= v <= high for v in p.grid)):
            study.refuse(f"{where}.grid", p.grid, f"a non-empty list of numbers in the range [{low}, {high}] required")
        parameters[p.name] = Parameter(p.name, p.path, tuple(p.grid), float(low), float(high), p.log, p.integer,
                                       tuple(p.scales) if p.scales else None, p.reason,
                                       float(p.grid[0] if p.start is None else p.start))
    stages = []
    for k, s in enumerate(raw.stages):
        if not (s.name and s.controllers and set(s.controllers) <= set(CONTROLLERS) and s.parameters
                and set(s.parameters) <= set(parameters)):
            study.refuse(f"stages[{k}]", dataclasses.asdict(s), f"{{name, controllers (of {', '.join(CONTROLLERS)}), "
                         f"parameters (of {', '.join(parameters)})}} required")
        stages.append(Stage(s.name, tuple(s.controllers), tuple(s.parameters)))
    if not stages:
        study.refuse("stages", [], "at least one stage required")
    if not (raw.refine.rounds >= 0 and raw.refine.step > 0):
        study.refuse("refine", dataclasses.asdict(raw.refine), "{rounds: an integer >= 0, step: a factor > 0} required")
    return Fit(base, errors, parameters, tuple(stages), raw.refine.rounds, float(raw.refine.step))


def residual(values: dict, controllers) -> float:
    """J of the module docstring over the 4 cells of each of ``controllers`` ({(controller,
    metric): value}); inf when a cell is missing, not finite or not positive (a failed run)."""
    logs = []
    for c in controllers:
        for _, key in ROWS:
            v = values.get((c, key), math.nan)
            if not (math.isfinite(v) and v > 0):
                return math.inf
            logs.append(math.log(v / PAPER_TABLE_I[c][key]))
    return math.sqrt(sum(x * x for x in logs) / len(logs))


#: The failure counts that refuse a fit point (module docstring), as runs.csv names them.
FAILURE_COLUMNS = ("td_failures", "slack_events", "fk_failures")


def failures(rows: list[dict]) -> dict:
    """{failure column: its sum over ``rows``} (`FAILURE_COLUMNS`; a run not complete counts in
    its cells, which are NaN)."""
    return {k: int(sum(r.get(k) or 0 for r in rows)) for k in FAILURE_COLUMNS}


def admissible_residual(point: dict, controllers) -> float:
    """`residual` of a point's cells over ``controllers``, inf when its runs count a failure."""
    return math.inf if any(point["failures"].values()) else residual(point["cells"], controllers)


def ratios(values: dict) -> dict:
    """{(controller, metric): sim / paper} of every cell in ``values``."""
    return {cell: v / PAPER_TABLE_I[cell[0]][cell[1]] for cell, v in values.items()}


def fitted_overrides(fit: Fit, base, values: dict) -> list:
    """The override texts setting the parameters ``values`` ({name: value}) on ``base``."""
    assignments = {fit.parameters[n].path: fit.parameters[n].field_value(v) for n, v in values.items()}
    return override_texts(base, assignments) if assignments else []


def fitted_scenario(fit: Fit, values: dict):
    """The fit's base scenario with the parameters ``values``."""
    return load_scenario(fit.base, overrides=fitted_overrides(fit, load_scenario(fit.base), values))


class Search:
    """The runs of one fit: every evaluated point with its cells and J, in order."""

    def __init__(self, fit: Fit, out: Path, pool, progress: bool = False, isolate: bool = False):
        self.fit, self.out, self.pool, self.progress, self.isolate = fit, Path(out), pool, progress, isolate
        self.base = load_scenario(fit.base)
        self.points: list[dict] = []
        self.sweeps = 0
        self.runs, self.run_time_s = 0, 0.0     # the runs used and their wall time (resumed too)

    def _overrides(self, values: dict) -> list:
        return fitted_overrides(self.fit, self.base, values)

    def evaluate(self, fixed: dict, varied: dict, controllers) -> list[dict]:
        """One sweep: the product of ``varied`` ({name: values}) and ``controllers`` with the
        parameters of ``fixed`` set (and the varied ones at their start in the swept scenario's
        base, so that the sweep's folder does not depend on the fit's base file); returns one
        point {values, cells} per product element."""
        starts = {n: self.fit.parameters[n].start for n in varied}
        scenario = load_scenario(self.fit.base, overrides=self._overrides({**fixed, **starts}))
        params = [self.fit.parameters[n] for n in varied]
        grid = {p.path: [p.field_value(v) for v in varied[p.name]] for p in params if p.scales is None}
        vectors = {p.path: [p.field_value(v) for v in varied[p.name]] for p in params if p.scales is not None}
        grid["controller"] = list(controllers)
        scenario = dataclasses.replace(scenario, sweep=SweepConfig(grid=grid, vectors=vectors),
                                       **only_controllers(scenario, CONTROLLERS))
        self.sweeps += 1
        # named by what it runs, so a repeated fit resumes it and a changed one gets a new folder
        folder = self.out / run_id([base_text(scenario), repr(grid), repr(vectors)])
        result = run_sweep(scenario, folder, executor=self.pool, isolate=self.isolate, progress=self.progress)
        self.runs += len(result.rows)
        self.run_time_s += sum(r.get("wall_time_s") or 0.0 for r in result.rows)
        prefix = ERROR_PREFIXES[self.fit.errors]
        points = []
        for combo in itertools.product(*[varied[n] for n in varied]):
            values = dict(zip(varied, combo))
            rows = [r for r in result.rows if all(
                _same(r["inputs"][self.fit.parameters[n].path], self.fit.parameters[n].field_value(v))
                for n, v in values.items())]
            point = {"values": {**fixed, **values}, "cells": cell_values(rows, prefix), "sweep": folder.name,
                     "failures": failures(rows)}
            points.append(point)
            self.points.append(point)
        return points

    def stage(self, stage: Stage, fixed: dict) -> dict:
        """Grid then coordinate refinement of ``stage``; returns the best values (with ``fixed``)."""
        J = lambda point: admissible_residual(point, stage.controllers)  # noqa: E731
        grid = {n: list(self.fit.parameters[n].grid) for n in stage.parameters}
        best = min(self.evaluate(fixed, grid, stage.controllers), key=J)
        for round_ in range(self.fit.rounds):
            for name in stage.parameters:
                p = self.fit.parameters[name]
                candidates = p.neighbours(best["values"][name], self.fit.step, round_)
                if not candidates:
                    continue
                others = {k: v for k, v in best["values"].items() if k != name}
                tried = self.evaluate(others, {name: candidates}, stage.controllers)
                best = min([best, *tried], key=J)
        return {**best, "residual": J(best)}


def _same(a, b) -> bool:
    if isinstance(a, list) or isinstance(b, list):
        return list(a) == list(b) if isinstance(a, list) and isinstance(b, list) else False
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-12)
    except (TypeError, ValueError):
        return a == b


def run_fit(fit: Fit, out: str | Path, *, workers: int = 1, executor=None, isolate: bool = False,
            progress: bool = False) -> dict:
    """Every stage in order (each starts from the previous stages' best values), then the three
    controllers at the final values, on ``executor`` (default: a process pool of ``workers``;
    ``isolate`` as `run_sweep`'s). Returns the report (also written to ``out/fit.json``)."""
    start = time.perf_counter()
    shared = contextlib.nullcontext((executor, isolate)) if executor is not None else executor_for(workers)
    with shared as (pool, isolated):
        search = Search(fit, Path(out), pool, progress, isolated)
        values = {name: p.start for name, p in fit.parameters.items()}
        stages = []
        for stage in fit.stages:
            best = search.stage(stage, values)
            values = dict(best["values"])
            stages.append({"stage": stage.name, "controllers": list(stage.controllers),
                           "values": values, "residual": best["residual"]})
        final = search.evaluate(values, {}, CONTROLLERS)[0]
    report = {
        "base": fit.base.name, "errors": fit.errors, "values": values, "stages": stages,
        "cells": {f"{c}:{k}": v for (c, k), v in final["cells"].items()},
        "ratios": {f"{c}:{k}": v for (c, k), v in ratios(final["cells"]).items()},
        "residual": residual(final["cells"], CONTROLLERS),
        "residual_by_controller": {c: residual(final["cells"], (c,)) for c in CONTROLLERS},
        "failures": final["failures"],
        "points": [{"values": p["values"], "sweep": p["sweep"], "failures": p["failures"],
                    "cells": {f"{c}:{k}": v for (c, k), v in p["cells"].items()}} for p in search.points],
        "sweeps": search.sweeps, "runs": search.runs, "run_time_s": search.run_time_s,
        "search_time_s": time.perf_counter() - start,
        "parameters": {n: {"path": p.path, "range": [p.low, p.high], "grid": list(p.grid),
                           "reason": p.reason} for n, p in fit.parameters.items()},
    }
    write_json(Path(out) / "fit.json", report)
    return report


def fit_markdown(report: dict) -> str:
    """The README tables of a fit: the fitted values with their ranges and reasons, and the
    per-cell sim / paper ratios with the residual."""
    lines = ["| parameter | fitted | range | why this range |", "|---|---|---|---|"]
    for name, value in report["values"].items():
        p = report["parameters"][name]
        lines.append(f"| {name} (`{p['path']}`) | {value:.4g} | [{p['range'][0]:.4g}, {p['range'][1]:.4g}] "
                     f"| {p['reason']} |")
    lines += ["", "| cell | " + " | ".join(COLUMN_TITLES[c] for c in CONTROLLERS) + " |",
              "|---|---|---|---|"]
    for _, key in ROWS:
        lines.append(f"| {ROW_LABELS[key]}: sim / paper | " + " | ".join(
            f"{report['cells'][f'{c}:{key}']:.3g} / {PAPER_TABLE_I[c][key]:.3g} = "
            f"{report['ratios'][f'{c}:{key}']:.2f}" for c in CONTROLLERS) + " |")
    lines.append("")
    refused = sum(any(p["failures"].values()) for p in report["points"])
    lines.append(f"RMS log residual J = {report['residual']:.3f} over the 12 cells (by column: " + ", ".join(
        f"{COLUMN_TITLES[c]} {v:.3f}" for c, v in report["residual_by_controller"].items()) +
        f"); {len(report['points'])} points, {report['runs']} runs of 60 s in {report['sweeps']} sweeps, "
        f"{report['run_time_s'] / 60:.1f} min of run wall time on one worker (this invocation: "
        f"{report['search_time_s'] / 60:.1f} min); {refused} of the points refused for a failure; the "
        "fitted runs' " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in report["failures"].items()) + ".")
    return "\n".join(lines) + "\n"


# --- held out: what the fit did not use --------------------------------------------------------

def _window_mean(times, values, start: float, end: float):
    mask = (times >= start) & (times < end)
    return values[mask].mean(axis=0) if mask.any() else None


def held_out(scenario, *, settle_mm: float = 1.0, after: float = 5.0) -> dict:
    """The adaptive controller's run on ``scenario``, read for what Table I does not contain:

    - the mass estimate m_hat (eq. 23's first parameter) and the COM estimate d_hat = (m u, m v,
      m w)_hat / m_hat, as means over the 4 s before the pick (unloaded), the 4 s before the
      drop (loaded) and the last 5 s (unloaded again), beside the truth (the platform, and the
      platform with the payload: (m_p c_p + m_l c_l) / (m_p + m_l), platform frame, orientation 0);
    - the shape of the encoder-estimated PTE (Figs. 7-9): its peak in the ``after`` seconds
      after the pick and after the drop and elsewhere, the share of its mean square in those
      two windows, and how long after each event it takes to fall below ``settle_mm`` for good.
    """
    run = simulate(scenario, controller="adaptive")
    if run.status not in COMPLETED:
        raise StudyError(f"held-out run: {run.status} ({run.reason})")
    model = build_model(scenario)
    t, theta = run.logs["parameter_estimates"]
    theta_rows = layouts.theta_layout(model.num_cables).rows
    p = scenario.payload
    windows = {"unloaded, before the pick": (p.pick_time - 4.0, p.pick_time),
               "loaded, before the drop": (p.drop_time - 4.0, p.drop_time),
               "unloaded, last 5 s": (scenario.duration - 5.0, scenario.duration)}
    total = model.platform_mass + p.mass
    loaded_com = (model.platform_mass * np.asarray(model.platform_com) + p.mass * np.asarray(p.com)) / total
    truth = {"unloaded, before the pick": (model.platform_mass, model.platform_com),
             "loaded, before the drop": (total, loaded_com),
             "unloaded, last 5 s": (model.platform_mass, model.platform_com)}
    estimates = {}
    for name, (start, end) in windows.items():
        mean = _window_mean(t, theta[:, theta_rows["mass"].start:theta_rows["first_moment"].stop], start, end)
        estimates[name] = {"mass_kg": float(mean[0]), "com_m": (mean[1:4] / mean[0]).tolist(),
                           "true_mass_kg": float(truth[name][0]),
                           "true_com_m": np.asarray(truth[name][1], dtype=float).tolist()}
    te, pose = run.logs["pose"]
    est_mm = 1e3 * estimated_errors(model, pose, run.logs["q_desired"][1], run.logs["q"][1])[0]
    events = {"pick": p.pick_time, "drop": p.drop_time}
    in_any = np.zeros(te.shape, dtype=bool)
    peaks = {}
    for name, t0 in events.items():
        window = (te >= t0) & (te < t0 + after)
        in_any |= window
        above = np.flatnonzero((te >= t0) & (est_mm > settle_mm))
        next_event = min([v for v in events.values() if v > t0] + [scenario.duration])
        above = above[te[above] < next_event]
        peaks[name] = {"peak_mm": float(est_mm[window].max()), "peak_time_s": float(te[window][np.argmax(est_mm[window])]),
                       "settled_after_s": float(te[above[-1]] - t0) if above.size else 0.0}
    square = est_mm ** 2
    return {"estimates": estimates, "peaks": peaks,
            "elsewhere_peak_mm": float(est_mm[~in_any].max()),
            "share_of_mean_square_after_events": float(square[in_any].sum() / square.sum()),
            "final_mass_estimate_kg": float(run.metrics["final_mass_estimate_kg"]),
            "metrics": {k: run.metrics[k] for k in ("est_max_pte_mm", "est_rms_pte_mm", "max_pte_mm", "rms_pte_mm")}}


def held_out_markdown(report: dict) -> str:
    """The README lines of `held_out`."""
    lines = ["| adaptive estimate | mass [kg] (truth) | COM from P [m] (truth) |", "|---|---|---|"]
    for name, e in report["estimates"].items():
        lines.append(f"| {name} | {e['mass_kg']:.1f} ({e['true_mass_kg']:.1f}) | "
                     f"[{', '.join(f'{v:+.3f}' for v in e['com_m'])}] "
                     f"([{', '.join(f'{v:+.3f}' for v in e['true_com_m'])}]) |")
    lines.append("")
    for name, peak in report["peaks"].items():
        lines.append(f"- after the {name}: encoder-estimated PTE peak {peak['peak_mm']:.2f} mm at "
                     f"{peak['peak_time_s']:.2f} s, below 1 mm for good {peak['settled_after_s']:.1f} s after")
    lines.append(f"- elsewhere: peak {report['elsewhere_peak_mm']:.2f} mm; the 5 s after the pick and the drop "
                 f"hold {100 * report['share_of_mean_square_after_events']:.0f} % of the mean square")
    return "\n".join(lines) + "\n"
