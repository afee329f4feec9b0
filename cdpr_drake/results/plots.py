"""Figures in the manner of the seed paper's Figs. 6-10 (matplotlib's object API, Agg canvas).

Per run: `tracking_errors` (Figs. 6, 7, 9, with the orientation errors beside the position
errors), `pose_estimate` (the true pose against the controller's estimate), `motor_torques` (Fig. 8), `cable_tensions` (with t_min and t_max), and for a controller
that estimates parameters `parameter_estimates` (Fig. 10). Per comparison: `compare_errors` and
`compare_mass_estimates`, one curve per controller. Every time plot shades the payload's pick
and drop (`payload_events`). Legends sit outside the axes or at a fixed corner: matplotlib's
"best" placement searches every curve point (0.9 s for the eight torques of a 60 s run).
"""

from __future__ import annotations

import dataclasses
import io
import os
import pickle
import subprocess
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..layouts import theta_layout
from .report import COLUMN_TITLES, write_atomic

DPI = 110
EVENT_COLOR = "0.85"


def new_figure(width: float, height: float, *, left: float = 0.8, right: float = 0.2,
                bottom: float = 0.55, top: float = 0.55, wspace: float = 0.25, hspace: float = 0.25):
    """A Figure of ``width`` x ``height`` inches with fixed margins [in] (room for the labels
    and, on the right, for a legend outside the axes): a constrained layout measures every
    tick label first and cost 40 % of the drawing time."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width, height))
    fig.subplots_adjust(left=left / width, right=1.0 - right / width, bottom=bottom / height,
                        top=1.0 - top / height, wspace=wspace, hspace=hspace)
    return fig


def save_figure(fig, path: Path | None, *, tight: bool = False) -> None:
    """The figure as a PNG at ``path``, written atomically (rendered only, with ``path`` None:
    a `Painter`'s warm-up); ``tight`` crops to what is drawn (labels longer than the fixed
    margins included)."""
    buffer = io.BytesIO()
    # a Figure without pyplot renders with Agg
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight" if tight else None)
    if path is not None:
        write_atomic(path, buffer.getvalue())


def _title(name: str) -> str:
    return COLUMN_TITLES.get(name, name)


def payload_events(scenario) -> list:
    """(label, start [s], duration [s]) of the payload's pick, drop and, with the fault
    ``payload_drop_time``, its fall, within the run; none without a payload."""
    p = scenario.payload
    if p.mass <= 0:
        return []
    events = [("pick", p.pick_time, p.transition), ("drop", p.drop_time, p.transition)]
    fall = scenario.faults.payload_drop_time
    if fall is not None:
        events = [e for e in events if e[1] < fall] + [("falls", fall, scenario.faults.payload_drop_duration)]
    return [e for e in events if 0.0 <= e[1] <= scenario.duration]


def _mark_events(axes, events, *, label_top: bool = True) -> None:
    """Shades each event's interval on every axis of ``axes``; names it above the first."""
    for k, ax in enumerate(axes):
        for label, start, duration in events:
            ax.axvspan(start, start + max(duration, 0.002 * ax.get_xlim()[1]), color=EVENT_COLOR,
                       zorder=0, lw=0)
            if k == 0 and label_top:  # inside the axes, under the top edge: clear of titles
                ax.annotate(label, (start, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(2, -2), textcoords="offset points", ha="left", va="top",
                            fontsize=8, color="0.3",
                            bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.7})


def _finish_time_axes(axes, t) -> None:
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1e-3)


#: Frames of the figures a `Painter`'s helper drew on its warm-up, by `_frame` key.
_FRAMES: dict = {}


def _frame(key: tuple, path: Path | None, build):
    """The frame of a figure (Figure, axes and empty lines, labels, legends, events: all that
    does not depend on the data) for ``key``: the one kept by the warm-up drawing of the same
    figure, else ``build()``; kept when drawn without a ``path`` (a warm-up). Drawing the data
    into a kept frame skips its construction, and its tick and text layouts are done: 30 % of
    a figure's cost, with the same PNG bytes."""
    frame = _FRAMES.pop(key, None) or build()
    if path is not None:
        return frame
    _FRAMES[key] = frame
    return frame


def _autoscale_y(ax, *values) -> None:
    """Rescales ``ax``'s y range to the finite ``values`` (arrays; with matplotlib's margins):
    their extremes by numpy, which `Axes.relim` would find walking every line's path (~10 % of
    a figure's drawing)."""
    finite = [v[np.isfinite(v)] for v in (np.asarray(v, dtype=float) for v in values)]
    finite = [v for v in finite if v.size]
    if not finite:
        return
    low, high = min(float(v.min()) for v in finite), max(float(v.max()) for v in finite)
    ax.ignore_existing_data_limits = True
    ax.update_datalim([(ax.get_xlim()[0], low), (ax.get_xlim()[1], high)], updatex=False)
    ax.autoscale_view(scalex=False)


def _set_data(frame, t, columns_of_axes, extra=None) -> None:
    """Puts each column of ``columns_of_axes`` (per axes: an (N, k) array) into the axes'
    lines, in order, and rescales each axes' y range to its data and to its ``extra`` values
    (per axes, e.g. the levels of its horizontal lines)."""
    for k, (ax, lines, values) in enumerate(zip(frame.axes, frame.lines, columns_of_axes)):
        for j, line in enumerate(lines):
            line.set_data(t, values[:, j])
        _autoscale_y(ax, values, *(extra[k] if extra else ()))


def _time_frame(width: float, height: float, rows: int, columns: int, t_range, events, **margins):
    """A frame of ``rows`` x ``columns`` time axes over ``t_range`` sharing x, events shaded
    (named on the top row), time labelled on the bottom row; ``frame.lines`` per axes, empty."""
    fig = new_figure(width, height, **margins)
    grid = fig.subplots(rows, columns, sharex=True, squeeze=False)
    axes = list(grid.ravel())
    _finish_time_axes(axes, t_range)
    _mark_events(grid[0], events)
    for row in grid[1:]:
        _mark_events(row, events, label_top=False)
    for ax in grid[-1]:
        ax.set_xlabel("time [s]")
    return SimpleNamespace(fig=fig, axes=axes, lines=[[] for _ in axes])


def _add_lines(frame, k: int, labels, **style) -> list:
    """Empty lines labelled ``labels`` in axes ``k`` of ``frame``; returns them."""
    lines = [frame.axes[k].plot([], [], label=label, **style)[0] for label in labels]
    frame.lines[k].extend(lines)
    return lines


def tracking_errors(name: str, logs: dict, path: Path | None, events=()) -> None:
    """Figs. 6, 7, 9: position and orientation errors (o_d - o, the Euler angles) of P on top,
    their rates below (linear and angular velocity errors, base frame), true values."""
    t, pose = logs["pose"]
    e, de = logs["pose_desired"][1] - pose, logs["twist_desired"][1] - logs["twist"][1]

    def build():
        frame = _time_frame(11, 6, 2, 2, (t[0], t[-1]), events, wspace=0.22, hspace=0.12)
        for k, (labels, ylabel) in enumerate((
                (("e_x", "e_y", "e_z"), "position error [mm]"),
                (("e_phi", "e_theta", "e_psi"), "orientation error [mrad]"),
                (("de_x", "de_y", "de_z"), "velocity error [mm/s]"),
                (("de_wx", "de_wy", "de_wz"), "angular velocity error [mrad/s]"))):
            _add_lines(frame, k, labels, lw=0.9)
            frame.axes[k].set_ylabel(ylabel)
            # below the row of event names at the top edge (which it would hide)
            frame.axes[k].legend(loc="upper right", bbox_to_anchor=(1.0, 0.93), ncol=3, fontsize=8)
        frame.fig.suptitle(f"Tracking errors e = desired - actual, operational space (true pose): {_title(name)}")
        return frame

    frame = _frame(("tracking_errors", name, tuple(events), t[0], t[-1]), path, build)
    _set_data(frame, t, (1e3 * e[:, 0:3], 1e3 * e[:, 3:6], 1e3 * de[:, 0:3], 1e3 * de[:, 3:6]))
    save_figure(frame.fig, path)


def pose_estimate(name: str, logs: dict, path: Path | None, events=()) -> None:
    """Where the platform is against where the controller says it is: per axis (left) the true
    position's error p - p_d and the pose estimate's p_hat - p_d; on the right the two errors'
    magnitudes (true PTE, the estimate's PTE) and the estimate's own error |p_hat - p|, the
    orientation's likewise (the angles of Q_d^T Q and Q_d^T Q_hat)."""
    from .metrics import rotation_angles
    t, pose = logs["pose"]
    desired, estimate = logs["pose_desired"][1], logs["pose_estimate"][1]
    true_e, est_e = 1e3 * (pose[:, 0:3] - desired[:, 0:3]), 1e3 * (estimate[:, 0:3] - desired[:, 0:3])
    magnitudes = np.column_stack((np.linalg.norm(true_e, axis=1), np.linalg.norm(est_e, axis=1),
                                  1e3 * np.linalg.norm(estimate[:, 0:3] - pose[:, 0:3], axis=1)))
    angles = 1e3 * np.column_stack((rotation_angles(desired, pose), rotation_angles(desired, estimate),
                                    rotation_angles(estimate, pose)))

    def build():
        frame = _time_frame(11, 7.5, 3, 2, (t[0], t[-1]), events, wspace=0.22, hspace=0.12)
        for row, axis in enumerate("xyz"):
            k = 2 * row
            _add_lines(frame, k, (f"true {axis} - {axis}_d", f"estimate {axis}_hat - {axis}_d"), lw=0.9)
            frame.axes[k].set_ylabel(f"{axis} error [mm]")
            frame.axes[k].legend(loc="upper right", bbox_to_anchor=(1.0, 0.93), ncol=2, fontsize=8)
        for k, (labels, ylabel) in zip((1, 3), (
                (("true PTE", "estimate's PTE", "|p_hat - p|"), "position error [mm]"),
                (("true OTE", "estimate's OTE", "angle(Q_hat, Q)"), "orientation error [mrad]"))):
            _add_lines(frame, k, labels, lw=0.9)
            frame.axes[k].set_ylabel(ylabel)
            frame.axes[k].legend(loc="upper right", bbox_to_anchor=(1.0, 0.93), ncol=3, fontsize=8)
        frame.axes[5].set_visible(False)
        frame.fig.suptitle(f"Where the platform is (true pose) and where the controller says: {_title(name)}")
        return frame

    frame = _frame(("pose_estimate", name, tuple(events), t[0], t[-1]), path, build)
    _set_data(frame, t, (np.column_stack((true_e[:, 0], est_e[:, 0])), magnitudes,
                         np.column_stack((true_e[:, 1], est_e[:, 1])), angles,
                         np.column_stack((true_e[:, 2], est_e[:, 2])), np.zeros((len(t), 0))))
    save_figure(frame.fig, path)


def motor_torques(name: str, logs: dict, path: Path | None, events=()) -> None:
    """Fig. 8: the control input signals tau_m, one curve per winch."""
    t, tau = logs["motor_torque"]

    def build():
        frame = _time_frame(9, 4, 1, 1, (t[0], t[-1]), events, right=1.1)
        ax = frame.axes[0]
        _add_lines(frame, 0, [f"winch {i + 1}" for i in range(tau.shape[1])], lw=0.8)
        ax.set_ylabel("motor torque tau_m [N m]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        ax.set_title(f"Control input signals: {_title(name)}")
        return frame

    frame = _frame(("motor_torques", name, tuple(events), t[0], t[-1], tau.shape[1]), path, build)
    _set_data(frame, t, (tau,))
    save_figure(frame.fig, path)


def cable_tensions(name: str, logs: dict, t_min: np.ndarray, t_max: np.ndarray, path: Path | None,
                   events=()) -> None:
    """The cable tensions t_i (true, of the rigid-cable plant) against the limits [t_min, t_max]
    the tension distribution keeps them in: the whole range on the left (the margins), the
    tensions' own range on the right."""
    t, tensions = logs["tensions"]
    low, high = float(np.min(t_min)), float(np.max(t_max))

    def build():
        frame = _time_frame(11, 4.2, 1, 2, (t[0], t[-1]), events, right=1.1, top=0.65, wspace=0.22)
        axes = frame.axes
        for k in range(2):
            _add_lines(frame, k, [f"cable {i + 1}" for i in range(tensions.shape[1])], lw=0.8)
            axes[k].set_ylabel("cable tension [N]")
        for value, text in ((low, "t_min"), (high, "t_max")):
            axes[0].axhline(value, color="k", ls="--", lw=1.0)
            axes[0].annotate(f"{text} = {value:g} N", (0.01, value), xycoords=("axes fraction", "data"),
                             xytext=(0, -2 if text == "t_min" else 2), textcoords="offset points",
                             va="top" if text == "t_min" else "bottom", fontsize=8)  # outside the data
        axes[0].set_title("within the limits", fontsize=10)
        axes[1].set_title("zoomed on the tensions", fontsize=10)
        axes[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        frame.fig.suptitle(f"Cable tensions: {_title(name)}")
        return frame

    frame = _frame(("cable_tensions", name, tuple(events), t[0], t[-1], tensions.shape[1], low, high),
                   path, build)
    _set_data(frame, t, (tensions, tensions))
    finite = tensions[np.isfinite(tensions)]
    span = [min(low, finite.min()), max(high, finite.max())] if finite.size else [low, high]
    pad = 0.05 * (span[1] - span[0])
    frame.axes[0].set_ylim(span[0] - pad, span[1] + pad)
    save_figure(frame.fig, path)


def com_in_platform_frame(pose: np.ndarray, theta: np.ndarray, m: int) -> np.ndarray:
    """delta = Q^T (m d) / m of each sample: the COM estimate from P in the platform frame, from
    the base-frame first moment m d and the mass of theta (eq. 23, `layouts.theta_layout`)."""
    from ..kinematics import rotations
    rows = theta_layout(m).rows
    com = np.einsum("nji,nj->ni", rotations(pose[:, 3:6]), theta[:, rows["first_moment"]])
    return com / np.maximum(theta[:, rows["mass"].start], 1e-9)[:, None]


def parameter_estimates(logs: dict, com: np.ndarray, num_cables: int, truth: dict, path: Path | None,
                        events=()) -> None:
    """Fig. 10: estimated mass, COM (platform frame, ``com`` (N, 3): `com_in_platform_frame`)
    and per-winch friction, true values dashed.

    ``truth`` holds arrays over the log's times: "mass" (N,), "com" (N, 3), "dry" (m,), "viscous" (m,).
    """
    t, theta = logs["parameter_estimates"]
    m = num_cables
    dry, viscous = tuple(truth["dry"]), tuple(truth["viscous"])

    def build():
        frame = _time_frame(12, 7, 2, 2, (t[0], t[-1]), events, right=1.2, wspace=0.45, hspace=0.1)
        axes = frame.axes
        # no legend (the title says dashed is the truth): it would hide the curves
        _add_lines(frame, 0, ["estimate"])
        _add_lines(frame, 0, ["truth"], color="k", ls="--")
        axes[0].set_ylabel("mass [kg]")
        for line in _add_lines(frame, 1, [f"delta_{axis}" for axis in "xyz"]):
            _add_lines(frame, 1, [None], ls="--", color=line.get_color())  # its truth, unlabelled
        axes[1].set_ylabel("COM from P, platform frame [m]")
        axes[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
                       title="dashed: truth", title_fontsize=8)
        for k, values, ylabel in ((2, dry, "dry friction F_s [N m]"),
                                  (3, viscous, "viscous friction F_v [N m s/rad]")):
            for i, line in enumerate(_add_lines(frame, k, [f"winch {i + 1}" for i in range(m)], lw=0.8)):
                axes[k].axhline(values[i], ls="--", lw=0.6, color=line.get_color())
            axes[k].set_ylabel(ylabel)
        axes[3].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
                       title="dashed: truth", title_fontsize=8)
        frame.fig.suptitle("Parameter estimations (dashed: truth)")
        return frame

    frame = _frame(("parameter_estimates", tuple(events), t[0], t[-1], m, dry, viscous), path, build)
    rows = theta_layout(m).rows
    _set_data(frame, t, (np.column_stack((theta[:, rows["mass"].start], truth["mass"])),
                         np.column_stack((com, truth["com"])), theta[:, rows["dry_friction"]],
                         theta[:, rows["viscous_friction"]]), extra=((), (), (dry,), (viscous,)))
    save_figure(frame.fig, path)


@dataclasses.dataclass(frozen=True)
class RunFigures:
    """What the figures of one run need besides its logs (plain values: it is pickled to a
    `Painter`'s process): the controller name, the payload events, the tension limits and the
    true platform and friction parameters (Fig. 10's dashed lines)."""

    name: str
    events: tuple
    tension_min: np.ndarray
    tension_max: np.ndarray
    platform_mass: float
    platform_com: np.ndarray
    true_dry: np.ndarray
    true_viscous: np.ndarray

    @classmethod
    def of(cls, scenario, model, name: str) -> "RunFigures":
        from ..model import per_cable
        m, friction = model.num_cables, scenario.plant.friction
        return cls(name, tuple(payload_events(scenario)), np.asarray(model.tension_min),
                   np.asarray(model.tension_max), float(model.platform_mass),
                   np.asarray(model.platform_com),
                   per_cable("plant.friction.dry", friction.dry, m),
                   per_cable("plant.friction.viscous", friction.viscous, m))

    def truth(self, logs) -> dict:
        """True mass and COM (platform frame) over the log's times: the platform plus the
        carried payload (its mass and first moment, `logs["payload"]` columns 0 and 1-3)."""
        _, payload = logs["payload"]
        mass = self.platform_mass + payload[:, 0]
        com = (self.platform_mass * self.platform_com + payload[:, 1:4]) / mass[:, None]
        return {"mass": mass, "com": com, "dry": self.true_dry, "viscous": self.true_viscous}


#: The per-run figures, and the relative cost of drawing each (CPU of the four of a 60 s run:
#: 0.33, 0.39, 0.26, 0.14 s) by which a `Painter` shares them out.
FIGURES = {"tracking_errors.png": 3, "parameter_estimates.png": 4, "cable_tensions.png": 2,
           "pose_estimate.png": 2, "motor_torques.png": 1}


def run_jobs(figures: RunFigures, logs: dict, out: Path | None) -> list:
    """The figures of one run as `Painter` jobs (file names, function, arguments), each with
    the signals it reads only, in the order of `FIGURES`; rendered only with ``out`` None. The
    COM in the platform frame is computed here (compiled kinematics), so that the helpers
    import matplotlib only."""
    name, events = figures.name, figures.events
    path = {file: out / file if out is not None else None for file in FIGURES}

    def pick(*keys):
        return {k: logs[k] for k in keys}

    jobs = [(["tracking_errors.png"], tracking_errors,
             (name, pick("pose", "pose_desired", "twist", "twist_desired"), path["tracking_errors.png"], events))]
    if "parameter_estimates" in logs:
        m = len(figures.tension_min)
        com = com_in_platform_frame(logs["pose"][1], logs["parameter_estimates"][1], m)
        jobs.append((["parameter_estimates.png"], parameter_estimates,
                     (pick("parameter_estimates"), com, m, figures.truth(logs),
                      path["parameter_estimates.png"], events)))
    jobs.append((["cable_tensions.png"], cable_tensions,
                 (name, pick("tensions"), figures.tension_min, figures.tension_max,
                  path["cable_tensions.png"], events)))
    jobs.append((["pose_estimate.png"], pose_estimate,
                 (name, pick("pose", "pose_desired", "pose_estimate"), path["pose_estimate.png"], events)))
    jobs.append((["motor_torques.png"], motor_torques,
                 (name, pick("motor_torque"), path["motor_torques.png"], events)))
    return jobs


def sample_logs(num_cables: int, parameters: int | None, duration: float) -> dict:
    """Three samples over [0, ``duration``] of each signal the figures read (``parameters``
    estimates, none with None): a `Painter`'s helpers draw them while the simulation runs,
    which loads the fonts and lays out the titles, labels and legends once (~0.5 s of the
    1.4 s the first drawing of the four figures costs)."""
    t = np.linspace(0.0, duration, 3)

    def ramp(columns):
        return np.outer(np.linspace(0.0, 1.0, 3), np.arange(1.0, columns + 1.0))

    logs = {key: (t, ramp(k)) for key, k in (
        ("pose", 6), ("pose_desired", 6), ("pose_estimate", 6), ("twist", 6), ("twist_desired", 6),
        ("tensions", num_cables), ("motor_torque", num_cables), ("payload", 10))}
    if parameters is not None:
        logs["parameter_estimates"] = (t, ramp(parameters))
    return logs


def _run(jobs) -> list:
    """Runs `Painter` jobs (file names, function, arguments); returns the file names."""
    names = []
    for written, function, args in jobs:
        function(*args)
        names.extend(written)
    return names


def _deal(jobs: list, helpers: int) -> list:
    """``jobs`` shared out among ``helpers``, the costliest first (`FIGURES`; any other job
    costs 2), each to the helper with the least so far: the same jobs always go to the same
    helpers, so a helper draws the figures it warmed up on."""
    shares, loads = [[] for _ in range(helpers)], [0] * helpers
    for job in sorted(jobs, key=lambda job: -FIGURES.get(job[0][0], 2)):
        k = loads.index(min(loads))
        shares[k].append(job)
        loads[k] += FIGURES.get(job[0][0], 2)
    return shares


class Painter:
    """Draws figures, in this process or in ``workers`` separate ones.

    With workers, each Python process is started at once (``python -m cdpr_drake.results.plots``),
    imports matplotlib and draws its share (`_deal`) of the ``warm_up`` jobs (the same figures
    on `sample_logs`, rendered, not written) while the simulation runs; `draw` deals the jobs
    out to them (pickled through their stdin) and returns at once, so the figures are drawn on
    the other core while this process writes logs.npz and metrics.json; `finish` waits and
    returns the file names. A helper runs in its own session (a Ctrl-C in the terminal reaches
    this process only, which then still gets its figures) and exits when its stdin closes.
    With ``workers=0`` `finish` draws here.
    """

    def __init__(self, workers: int, warm_up: list = ()):
        self.jobs = None
        root = str(Path(__file__).resolve().parent.parent)
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            p for p in (root, os.environ.get("PYTHONPATH")) if p))
        self.processes = [subprocess.Popen(
            [sys.executable, "-m", "cdpr_drake.results.plots"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, start_new_session=True)
            for _ in range(workers)]
        self._send(list(warm_up))

    def _send(self, jobs: list, last: bool = False) -> None:
        if not self.processes:
            return
        for process, share in zip(self.processes, _deal(jobs, len(self.processes))):
            try:
                pickle.dump(share, process.stdin, protocol=pickle.HIGHEST_PROTOCOL)
                process.stdin.flush()
                if last:
                    process.stdin.close()
            except BrokenPipeError:  # it died: `finish` says why
                pass
            if last:
                process.stdin = None  # `communicate` then only reads

    def draw(self, jobs: list) -> None:
        """Deals ``jobs`` out; returns at once (a thread feeds a helper still warming up)."""
        self.jobs = list(jobs)
        if self.processes:
            self._sender = threading.Thread(target=self._send, args=(self.jobs, True))
            self._sender.start()

    def finish(self) -> list:
        """The file names drawn; raises RuntimeError with a helper's last error line. Without
        a `draw`, stops the helpers."""
        if not self.processes:
            return _run(self.jobs) if self.jobs is not None else []
        if self.jobs is not None:
            self._sender.join()
        names, errors = [], []
        for process in self.processes:
            if self.jobs is None:
                process.kill()
            stdout, stderr = process.communicate()
            if self.jobs is not None and process.returncode != 0:
                lines = stderr.decode(errors="replace").strip().splitlines()
                errors.append(lines[-1] if lines else f"exit code {process.returncode}")
            names.extend(stdout.decode().split())
        if errors:
            raise RuntimeError(f"drawing the figures failed: {errors[0]}")
        return names


def _painter_main() -> None:
    """A `Painter`'s helper process: two lists of pickled jobs from stdin, the warm-up (drawn,
    nothing written) and the figures (their file names on stdout). It ends without the
    interpreter's teardown (~0.1 s with matplotlib loaded), which the run would wait for."""
    import matplotlib.figure  # noqa: F401  (the import is what runs during the simulation)
    _run(pickle.load(sys.stdin.buffer))
    jobs = pickle.load(sys.stdin.buffer)
    sys.stdout.write(" ".join(_run(jobs)))
    sys.stdout.flush()
    os._exit(0)


def compare_curves(logs: dict, num_cables: int) -> dict:
    """What the comparison figures need of one run, from every logged sample (compiled
    kinematics: computed in the run's process): "pose_errors" (times, PTE [mm], OTE [rad],
    `metrics.pose_errors`), "mass" (times, the mass estimate, the part ``mass`` of the
    parameter estimates, `layouts.theta_layout`; None without them), "payload_mass" (times, the carried payload's mass),
    "ring_down" ({event: (time since its start, the largest band-passed tension over the cables
    relative to its first peak, the ring-down time)}, `metrics.ring_down_times`)."""
    from .metrics import moving_desired, pose_errors, ring_down_times
    mass = None
    if "parameter_estimates" in logs:
        times, theta = logs["parameter_estimates"]
        mass = (times, theta[:, theta_layout(num_cables).rows["mass"].start])
    t, tensions = logs["tensions"]
    payload_t, payload = logs["payload"]
    events = ring_down_times(t, tensions, np.interp(t, payload_t, payload[:, 0]), moving_desired(logs, t))
    # per event: time since its start, the largest |band-passed tension| / first peak over the cables
    ring = {name: (r.times - r.start, np.max(np.abs(r.banded) / r.peaks, axis=1), r.time)
            for name, r in events.items()}
    return {"pose_errors": (logs["pose"][0], *pose_errors(logs)), "mass": mass,
            "payload_mass": (payload_t, payload[:, 0]), "ring_down": ring}


def sample_curves(duration: float, estimates: bool) -> dict:
    """`compare_curves` of three samples over [0, ``duration``] (a `Painter`'s warm-up)."""
    t = np.linspace(0.0, duration, 3)
    return {"pose_errors": (t, t, 1e-3 * t), "mass": (t, t) if estimates else None,
            "payload_mass": (t, t), "ring_down": {"pick": (t, 1.0 + t, 1.0)}}


def compare_figures(curves: dict, out: Path | None, events, nominal: dict, platform_mass: float) -> None:
    """`compare_errors` and `compare_mass_estimates` of the runs ``curves`` ({name:
    `compare_curves`}) into ``out`` (rendered only with None); the true mass is the
    platform's plus the first run's payload."""
    compare_errors(curves, out / "compare_errors.png" if out is not None else None, events)
    compare_ring_down(curves, out / "compare_ring_down.png" if out is not None else None)
    t, payload = next(iter(curves.values()))["payload_mass"]
    compare_mass_estimates(curves, nominal, (t, platform_mass + payload),
                           out / "compare_mass_estimates.png" if out is not None else None, events)


def compare_errors(curves: dict, path: Path | None, events=()) -> None:
    """The true position and orientation tracking errors (|p_d - p| [mm], the angle of Q_d^T Q
    [mrad], as Table I) of every controller of ``curves`` ({name: `compare_curves`}) over time."""
    t = next(iter(curves.values()))["pose_errors"][0]

    def build():
        frame = _time_frame(10, 6, 2, 1, (t[0], t[-1]), events, right=2.1, hspace=0.1)
        for k, ylabel in enumerate(("position error PTE [mm]", "orientation error OTE [mrad]")):
            _add_lines(frame, k, [_title(name) for name in curves], lw=0.9)
            frame.axes[k].set_ylabel(ylabel)
        frame.axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
        frame.fig.suptitle("Tracking errors of the controllers (true pose)")
        return frame

    frame = _frame(("compare_errors", tuple(curves), tuple(events), t[0], t[-1]), path, build)
    for k, scale in ((0, 1.0), (1, 1e3)):
        values = [scale * run["pose_errors"][k + 1] for run in curves.values()]
        for line, run, v in zip(frame.lines[k], curves.values(), values):
            line.set_data(run["pose_errors"][0], v)
        _autoscale_y(frame.axes[k], *values)
    save_figure(frame.fig, path)


def compare_ring_down(curves: dict, path: Path | None) -> None:
    """The ringing after each payload event (`metrics.ring_down_times`): per controller, the
    largest 0.5-3 Hz band-passed cable tension relative to its first peak against the time since
    the event's start, one panel per event, log scale, the 10 % level dashed; the legend gives
    each ring-down time."""
    from .metrics import RING_DOWN_LEVEL
    names = list(dict.fromkeys(event for run in curves.values() for event in run["ring_down"]))
    if not names:
        return
    fig = new_figure(5.0 * len(names) + 2.4, 4.0, right=2.6)
    axes = fig.subplots(1, len(names), sharey=True, squeeze=False)[0]
    for ax, event in zip(axes, names):
        for k, (name, run) in enumerate(curves.items()):
            if event in run["ring_down"]:
                t, level, ring = run["ring_down"][event]
                label = f"{_title(name)}: {'not within the rest' if ring is None else f'{ring:.2f} s'}"
                ax.semilogy(t, np.maximum(level, 1e-3), lw=1.0, color=f"C{k}", label=label)
        ax.axhline(RING_DOWN_LEVEL, color="k", ls="--", lw=0.8)
        ax.set_ylim(1e-2, 2.0)
        ax.set_xlabel(f"time since the {event} [s]")
        ax.set_title(f"after the {event}")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8, **({"loc": "upper left", "bbox_to_anchor": (1.01, 1.0)} if ax is axes[-1] else {}))
    axes[0].set_ylabel("0.5-3 Hz tension / its first peak")
    fig.suptitle("Ring-down of the cable tensions (the largest over the cables)")
    save_figure(fig, path)


def compare_mass_estimates(curves: dict, nominal: dict, truth, path: Path | None, events=()) -> None:
    """The mass each controller works with over time: the estimate of an adaptive one
    (``curves[name]["mass"]``), the fixed nominal mass of a model-based one (``nominal``:
    {name: kg}); ``truth`` = (times, true mass). Each controller in its `compare_errors` colour."""
    t = truth[0]
    shown = {k: name for k, (name, run) in enumerate(curves.items())
             if run["mass"] is not None or name in nominal}

    def build():
        frame = _time_frame(10, 4, 1, 1, (t[0], t[-1]), events, right=2.6)
        ax = frame.axes[0]
        _add_lines(frame, 0, ["truth"], color="k", ls="--", lw=1.2)
        for k, name in shown.items():
            kind = "estimate" if curves[name]["mass"] is not None else "nominal, fixed"
            _add_lines(frame, 0, [f"{_title(name)} ({kind})"], lw=1.0, color=f"C{k}")
        ax.set_ylabel("platform + payload mass [kg]")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
        ax.set_title("Mass of the loaded platform: truth and each controller's model")
        return frame

    kinds = tuple((name, curves[name]["mass"] is not None) for name in shown.values())
    frame = _frame(("compare_mass_estimates", kinds, tuple(events), t[0], t[-1]), path, build)
    frame.lines[0][0].set_data(*truth)
    for line, name in zip(frame.lines[0][1:], shown.values()):
        mass = curves[name]["mass"]
        line.set_data(*(mass if mass is not None else ([t[0], t[-1]], [nominal[name]] * 2)))
    _autoscale_y(frame.axes[0], *(line.get_ydata() for line in frame.lines[0]))
    save_figure(frame.fig, path)


if __name__ == "__main__":
    _painter_main()
