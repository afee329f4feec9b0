"""The results files of a sweep: runs.csv (one row per run), the summary per controller
(summary.csv, summary.json) and its plot (summary.png)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from ..results.metrics import COMPLETED
from ..results.plots import new_figure, save_figure
from ..results.report import COLUMN_TITLES, write_atomic, write_json

#: Metrics kept per run (runs.csv columns), in order.
METRIC_COLUMNS = ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad", "est_max_pte_mm",
                  "est_rms_pte_mm", "est_max_ote_rad", "est_rms_ote_rad", "td_failures",
                  "slack_events", "overload_events", "fk_failures", "min_tension_n", "max_tension_n",
                  "max_abs_torque_nm", "final_mass_estimate_kg", "sim_time_s")
_INT_COLUMNS = ("index", "td_failures", "slack_events", "overload_events", "fk_failures")

#: Statuses of a recorded run that are skipped when resuming (`metrics.STATUSES`: those that ran
#: to the end, and "failed", deterministic: the same scenario fails the same way); the others
#: (interrupted) are re-run.
FINISHED = COMPLETED + ("failed",)


# --- results ---------------------------------------------------------------------------------

def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, (list, tuple)):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _parse_cell(column: str, text: str):
    if text == "":
        return None
    if column in _INT_COLUMNS:
        return int(float(text))
    if column in METRIC_COLUMNS or column == "wall_time_s":
        return float(text)
    return text


def _columns(paths: list[str]) -> list[str]:
    inputs = [p for p in paths if p != "controller"]  # the controller has its own column
    return ["run_id", "index", *inputs, "controller", "status", "reason", *METRIC_COLUMNS,
            "wall_time_s", "worker", "overrides"]


def write_runs_csv(path: Path, rows: list[dict], paths: list[str]) -> None:
    """runs.csv: one row per recorded run, in plan order."""
    columns = _columns(paths)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in sorted(rows, key=lambda r: r["index"]):
        writer.writerow([_cell(row.get(c)) for c in columns])
    write_atomic(path, buffer.getvalue())


def read_runs_csv(path: Path) -> dict[str, dict]:
    """The rows of an existing runs.csv by run id (numbers parsed; swept values as text)."""
    if not Path(path).is_file():
        return {}
    with open(path, newline="") as f:
        return {r["run_id"]: {k: _parse_cell(k, v) for k, v in r.items()} for r in csv.DictReader(f)}


#: For each summarised metric, which end is the worst case.
WORST = {"max_pte_mm": max, "rms_pte_mm": max, "max_ote_rad": max, "rms_ote_rad": max,
         "td_failures": max, "slack_events": max, "overload_events": max, "min_tension_n": min,
         "max_tension_n": max,
         "max_abs_torque_nm": max, "wall_time_s": max}


def summarize(rows: list[dict]) -> dict:
    """Per controller: run counts by status, runs with TD failures / slack cables, and for each
    metric the median and the worst case (with its run) over the complete runs."""
    out = {}
    for name in dict.fromkeys(r["controller"] for r in sorted(rows, key=lambda r: r["index"])):
        mine = [r for r in rows if r["controller"] == name]
        done = [r for r in mine if r["status"] in COMPLETED]
        entry = {"runs": len(mine), "complete": len(done),
                 "failed": sum(r["status"] == "failed" for r in mine),
                 "not_finished": sum(r["status"] not in FINISHED for r in mine),
                 "runs_with_td_failures": sum((r.get("td_failures") or 0) > 0 for r in done),
                 "runs_with_slack_cables": sum((r.get("slack_events") or 0) > 0 for r in done),
                 "failures": [{"run_id": r["run_id"], "inputs": r["inputs"], "reason": r["reason"]}
                              for r in mine if r["status"] not in COMPLETED],
                 "metrics": {}}
        for key, worst in WORST.items():
            values = [(r[key], r) for r in done if r.get(key) is not None and math.isfinite(r[key])]
            if not values:
                continue
            value, run = worst(values, key=lambda v: v[0])
            entry["metrics"][key] = {"median": float(np.median([v for v, _ in values])),
                                     "worst": value, "worst_run": run["run_id"],
                                     "worst_inputs": run["inputs"]}
        out[name] = entry
    return out


def write_summary(out: Path, summary: dict) -> None:
    """summary.json (everything) and summary.csv (one row per controller)."""
    write_json(out / "summary.json", summary)
    header = ["controller", "runs", "complete", "failed", "not_finished", "runs_with_td_failures",
              "runs_with_slack_cables"] + [f"{s}_{k}" for k in WORST for s in ("median", "worst")]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for name, e in summary.items():
        cells = [name] + [e[k] for k in header[1:7]]
        for k in WORST:
            m = e["metrics"].get(k)
            cells += [m["median"], m["worst"]] if m else ["", ""]
        writer.writerow([_cell(c) for c in cells])
    write_atomic(out / "summary.csv", buffer.getvalue())


#: Metrics drawn in summary.png (rows) with their axis labels.
PLOTTED = (("max_pte_mm", "max PTE [mm]"), ("rms_pte_mm", "RMS PTE [mm]"),
           ("max_ote_rad", "max OTE [rad]"), ("max_tension_n", "max tension [N]"))


#: Units of the scenario fields a sweep varies, by the field's last name (`axis_label`).
UNITS = {"mass": "kg", "com": "m", "box": "m", "dry": "N m", "viscous": "N m s/rad", "mu": "s/rad",
         "kp": "N m/rad", "kd": "N m s/rad", "pick_time": "s", "drop_time": "s", "transition": "s",
         "duration": "s", "time_step": "s", "control_period": "s", "logging_period": "s",
         "tension_min": "N", "tension_max": "N", "platform_mass": "kg", "platform_com": "m",
         "motor_inertia": "kg m^2", "winch_ratio": "m", "gamma_dry": "", "gamma_viscous": "",
         "friction_drift_per_s": "1/s", "torque_limit": "N m", "encoder_noise_std": "rad",
         "encoder_speed_noise_std": "rad/s", "sensor_delay_samples": "samples",
         "encoder_counts_per_turn": "counts/turn"}


def axis_label(param: str) -> str:
    """``param`` with its unit, e.g. "payload.mass [kg]", "payload.com[0] [m]" (`UNITS`; none
    for a name not listed, e.g. the controller)."""
    name = param.split(".")[-1].split("[")[0]
    unit = UNITS.get(name)
    return f"{param} [{unit}]" if unit else param


def plot_summary(rows: list[dict], paths: list[str], path: Path) -> bool:
    """Each metric of `PLOTTED` against each swept parameter but the controller: per controller
    the median over the other parameters (line) and their range (band). A parameter that takes
    one value in ``rows`` gets no column (nothing varies along it). False if nothing to plot."""
    params = [p for p in paths if p != "controller" and len({_cell(r["inputs"][p]) for r in rows}) > 1]
    done = [r for r in rows if r["status"] in COMPLETED]
    if not params or not done:
        return False
    fig = new_figure(max(6.0, 4.2 * len(params) + 0.6), 10)
    axes = fig.subplots(len(PLOTTED), len(params), squeeze=False, sharex="col")
    controllers = list(dict.fromkeys(r["controller"] for r in sorted(rows, key=lambda r: r["index"])))
    for j, param in enumerate(params):
        labels = list(dict.fromkeys(_cell(r["inputs"][param]) for r in rows))
        numeric = all(isinstance(r["inputs"][param], (int, float)) for r in rows)
        xs = sorted({r["inputs"][param] for r in rows}) if numeric else list(range(len(labels)))
        position = (lambda v: v) if numeric else (lambda v: labels.index(_cell(v)))
        for i, (key, label) in enumerate(PLOTTED):
            ax = axes[i][j]
            for c, name in enumerate(controllers):
                by_x = {}
                for r in done:
                    if r["controller"] == name and r.get(key) is not None and math.isfinite(r[key]):
                        by_x.setdefault(position(r["inputs"][param]), []).append(r[key])
                x = [v for v in xs if v in by_x]
                if not x:
                    continue
                failed = sum(r["status"] not in COMPLETED for r in rows if r["controller"] == name)
                color = f"C{c}"
                ax.plot(x, [np.median(by_x[v]) for v in x], "o-", color=color, ms=4,
                        label=COLUMN_TITLES.get(name, name) + (f" ({failed} failed)" if failed else ""))
                # the range: a light fill with dashed edges of the controller's colour, so
                # overlapping bands stay apart
                low, high = [min(by_x[v]) for v in x], [max(by_x[v]) for v in x]
                ax.fill_between(x, low, high, color=color, alpha=0.10, lw=0)
                ax.plot(x, low, "--", x, high, "--", color=color, lw=0.8)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(label)
            if i == len(PLOTTED) - 1:
                ax.set_xlabel(axis_label(param))
                if not numeric:
                    ax.set_xticks(xs, labels, rotation=20, fontsize=7)
        if j == 0:
            axes[0][j].legend(fontsize=8)
    fig.suptitle(f"{len(rows)} runs; per controller: the median (line) and the range\n"
                 "(band between dashed lines) over the other swept values", fontsize=10)
    save_figure(fig, path)
    return True


def format_summary(summary: dict) -> str:
    """A text table of the summary: per controller, median / worst of the main metrics."""
    head = (f"{'controller':<12} {'runs':>5} {'failed':>6} {'max PTE mm (med/worst)':>24} "
            f"{'RMS PTE mm (med/worst)':>24} {'max OTE rad (worst)':>20} {'tensions N':>14} "
            f"{'TD fail runs':>12} {'slack runs':>10}")
    lines = [head]
    for name, e in summary.items():
        m = e["metrics"]

        def pair(k, fmt):
            return f"{m[k]['median']:{fmt}} / {m[k]['worst']:{fmt}}" if k in m else "-"
        tensions = (f"[{m['min_tension_n']['worst']:.0f}, {m['max_tension_n']['worst']:.0f}]"
                    if "min_tension_n" in m else "-")
        ote = f"{m['max_ote_rad']['worst']:.2e}" if "max_ote_rad" in m else "-"
        lines.append(f"{name:<12} {e['runs']:>5} {e['failed'] + e['not_finished']:>6} "
                     f"{pair('max_pte_mm', '.3g'):>24} {pair('rms_pte_mm', '.3g'):>24} {ote:>20} "
                     f"{tensions:>14} {e['runs_with_td_failures']:>12} {e['runs_with_slack_cables']:>10}")
    return "\n".join(lines)
