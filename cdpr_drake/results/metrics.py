"""Table I metrics from logged signals (seed paper, Section V-B), vectorised over the samples.

PTE is the position tracking error |p_d - p| of P [mm]; OTE the orientation tracking error, the
angle of the rotation Q_d^T Q [rad]. Both from the true pose, and, separately, from the paper's
own estimate e_x = J^+ R e_q (Section V-B; -J^+ R e_q with the winding sign of eq. 1), which is
all the real robot could measure.

The ring-down after each payload event (`ring_down_times`, docs/studies/damping.md): of each
cable's true tension over [t_e - 1 s, t_e + T] around the event's start t_e (T: 8 s or, sooner,
until the desired motion starts again: the rest that follows the event), the quasi-static
response is removed (a least-squares fit c_0 + c_1 phi(t) of the carried fraction phi of the
payload, from the logged payload mass), the rest band-passed to 0.5-3 Hz (second-order
Butterworth high- and low-pass, each run forward and backward: no phase shift); the ring-down
time is how long after its largest excursion after t_e (the first peak) the band-passed tension
last reaches 10 % of that peak, the longest over the cables; None when it has not decayed
within T.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _kernels as _k
from .. import kinematics, layouts
from ..model import CdprModel

#: Keys of a metrics dict, in report order.
METRIC_KEYS = ("max_pte_mm", "rms_pte_mm", "max_ote_rad", "rms_ote_rad",
               "est_max_pte_mm", "est_rms_pte_mm", "est_max_ote_rad", "est_rms_ote_rad",
               "td_failures", "first_td_failure_s", "slack_events", "first_slack_s",
               "overload_events", "first_overload_s",
               "fk_failures", "min_tension_n", "max_tension_n", "max_abs_torque_nm")


#: The statuses of a run (`experiment.simulation`); the first two ran to the end.
STATUSES = ("complete", "complete_with_failures", "interrupted", "failed")
COMPLETED = STATUSES[:2]
#: The failure counts of `compute_metrics`, with their names in reports: a run that ends with
#: any of them non-zero completed with failures.
FAILURE_COUNTS = {"td_failures": "TD failures", "slack_events": "slack samples",
                  "overload_events": "samples over t_max", "fk_failures": "FK failures",
                  "plant_solver_failures": "plant solver failures"}


def failures(metrics: dict) -> dict:
    """{name in reports: count} of the non-zero `FAILURE_COUNTS` of ``metrics``."""
    return {name: metrics[key] for key, name in FAILURE_COUNTS.items() if metrics.get(key)}


def rotation_angles(pose_desired: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Angle [rad] of Q(o_d)^T Q(o) for each row of two (N, 6) pose arrays:
    arccos((tr(Q_d^T Q) - 1) / 2), with tr(Q_d^T Q) the sum of the elementwise products."""
    Qd, Q = kinematics.rotations(pose_desired[:, 3:6]), kinematics.rotations(pose[:, 3:6])
    c = 0.5 * (np.einsum("nki,nki->n", Qd, Q) - 1.0)
    return np.arccos(np.clip(c, -1.0, 1.0))


def pose_errors(logs: dict) -> tuple[np.ndarray, np.ndarray]:
    """(PTE [mm], OTE [rad]) of every logged sample: |p_d - p| and `rotation_angles`, true pose."""
    pose, pose_d = logs["pose"][1], logs["pose_desired"][1]
    return 1e3 * np.linalg.norm(pose_d[:, 0:3] - pose[:, 0:3], axis=1), rotation_angles(pose_d, pose)


def max_rms(values: np.ndarray) -> tuple[float, float]:
    """(max |v|, RMS of v) of a 1-D array of error magnitudes."""
    values = np.asarray(values, dtype=float)
    return float(np.max(np.abs(values))), float(np.sqrt(np.mean(values * values)))


def estimated_errors(model: CdprModel, pose: np.ndarray, q_desired: np.ndarray, q: np.ndarray):
    """Per-sample e_x = -J^+(x) R e_q (Section V-B): (position [m], orientation [rad]) norms.

    One compiled pass over the samples (`_kernels.estimated_pose_error_rows_into`, the normal
    equations of the least-squares problem J e_x = -R e_q)."""
    e_x = np.empty((len(q), 6))
    _k.estimated_pose_error_rows_into(
        _k.as_f64(model.attachment_points), _k.as_f64(model.exit_points), _k.as_f64(model.winch_ratios),
        _k.as_f64(pose), _k.as_f64(q_desired), _k.as_f64(q), e_x)
    return np.linalg.norm(e_x[:, 0:3], axis=1), np.linalg.norm(e_x[:, 3:6], axis=1)


#: The ringing's band [Hz], the horizon after each payload event [s] and the decay level of
#: `ring_down_times` (module docstring).
RING_DOWN_BAND = (0.5, 3.0)
RING_DOWN_HORIZON = 8.0
RING_DOWN_LEVEL = 0.1
#: The window after the pick [s] over which the mass estimate's standard deviation is reported
#: (20-30 s on the pick-and-place's pick at 19 s: the ringing the composite estimate reads as mass).
MASS_RINGING_WINDOW = (1.0, 11.0)


def payload_events(times: np.ndarray, mass: np.ndarray) -> list:
    """(name, start [s]) of each change of the carried payload mass: "pick" where it starts to
    rise, "drop" where it starts to fall (numbered "pick 2", ... when repeated)."""
    step = np.sign(np.diff(mass))
    starts = np.flatnonzero((step != 0) & (np.r_[0.0, step[:-1]] != step))
    events, seen = [], {}
    for k in starts:
        name = "pick" if step[k] > 0 else "drop"
        seen[name] = seen.get(name, 0) + 1
        events.append((name if seen[name] == 1 else f"{name} {seen[name]}", float(times[k])))
    return events


def _biquad(x: np.ndarray, b, a) -> np.ndarray:
    """y_k = b0 x_k + b1 x_k-1 + b2 x_k-2 - a1 y_k-1 - a2 y_k-2 along axis 0, from rest."""
    y = np.empty_like(x)
    x1 = x2 = y1 = y2 = np.zeros(x.shape[1:])
    for k in range(x.shape[0]):
        y[k] = b[0] * x[k] + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2
        x1, x2, y1, y2 = x[k], x1, y[k], y1
    return y


def band_pass(x: np.ndarray, sample_period: float, low: float, high: float) -> np.ndarray:
    """``x`` (along axis 0) through second-order Butterworth high-pass at ``low`` and low-pass at
    ``high`` [Hz] (bilinear transform, pre-warped), each run forward and backward."""
    for corner, high_pass in ((low, True), (high, False)):
        c = np.tan(np.pi * corner * sample_period)
        norm = 1.0 / (1.0 + np.sqrt(2.0) * c + c * c)
        a = (1.0, 2.0 * (c * c - 1.0) * norm, (1.0 - np.sqrt(2.0) * c + c * c) * norm)
        b = (norm, -2.0 * norm, norm) if high_pass else (c * c * norm, 2.0 * c * c * norm, c * c * norm)
        x = _biquad(_biquad(x, b, a)[::-1], b, a)[::-1]
    return x


@dataclasses.dataclass(frozen=True)
class RingDown:
    """One payload event's ring-down (module docstring): ``time`` [s] (None: not decayed within
    the horizon), the event's ``start`` [s], the band-passed tensions ``banded`` (N, m) at
    ``times`` over [start - 1 s, start + horizon] and each cable's first ``peaks`` [N]."""

    time: float | None
    start: float
    times: np.ndarray
    banded: np.ndarray
    peaks: np.ndarray


def ring_down_times(times: np.ndarray, tensions: np.ndarray, mass: np.ndarray, moving=None) -> dict:
    """{event name: `RingDown`} of each payload event of a run's true ``tensions`` (N, m) at
    ``times``; ``mass`` the carried payload mass and ``moving`` (None: never) whether the
    desired pose moves, at ``times``."""
    out = {}
    if not mass.max() > 0:
        return out
    fraction = mass / mass.max()
    dt = float(np.median(np.diff(times)))
    stride = max(1, int(round(5e-3 / dt)))      # the 0.5-3 Hz band needs no more than 200 Hz
    moving = np.zeros(times.size, dtype=bool) if moving is None else np.asarray(moving, dtype=bool)
    for name, start in payload_events(times, mass):
        again = np.flatnonzero(moving & (times > start))
        horizon = min(RING_DOWN_HORIZON, times[again[0]] - start) if again.size else RING_DOWN_HORIZON
        # filtered over 2 s more on each side, so that the window's ends see no filter start-up;
        # after the window the tensions are held (the motion that follows leaks into no sample)
        padded = np.flatnonzero((times >= start - 3.0) & (times <= start + horizon + 2.0))[::stride]
        t, y = times[padded], tensions[padded].copy()
        inside = (t >= start - 1.0) & (t <= start + horizon)
        y[t > start + horizon] = y[np.flatnonzero(inside)[-1]]
        basis = np.column_stack((np.ones(t.size), fraction[padded]))
        residual = y - basis @ np.linalg.lstsq(basis[inside], y[inside], rcond=None)[0]
        banded = band_pass(residual, dt * stride, *RING_DOWN_BAND)[inside]
        t = t[inside]
        after = t >= start
        magnitude = np.abs(banded[after])
        first = np.argmax(magnitude, axis=0)
        peaks = magnitude[first, np.arange(y.shape[1])]
        last = np.array([np.flatnonzero(magnitude[:, i] >= RING_DOWN_LEVEL * peaks[i]).max()
                         for i in range(y.shape[1])])
        decayed = np.all(last < magnitude.shape[0] - 1)
        ring = float(np.max(t[after][last] - t[after][first])) if decayed else None
        out[name] = RingDown(ring, start, t, banded, peaks)
    return out


def moving_desired(logs: dict, times: np.ndarray) -> np.ndarray:
    """Whether the desired pose moves (a twist above 1e-9) at ``times``."""
    t, twist = logs["twist_desired"]
    return np.interp(times, t, np.linalg.norm(twist, axis=1)) > 1e-9


def _first_time(times: np.ndarray, mask: np.ndarray):
    idx = np.flatnonzero(mask)
    return float(times[idx[0]]) if idx.size else None


def compute_metrics(model: CdprModel, logs: dict) -> dict:
    """The Table I metrics (and failure counts) of one run.

    ``logs`` maps signal names (`experiment.diagram.LOGGED_SIGNALS`) to (times (N,), values (N, k)).
    """
    t, pose = logs["pose"]
    if not (np.all(np.isfinite(pose)) and len(t)):
        raise ValueError("logs.pose: empty or non-finite; the run blew up before any valid sample")
    out = _tracking_errors(model, logs)
    out.update(_failure_counts(logs))
    out.update(_tension_metrics(model, logs))
    if "payload" in logs:        # logs without the payload schedule: no events to ring after
        out.update(_event_metrics(model, logs))
    return out


def _tracking_errors(model: CdprModel, logs: dict) -> dict:
    """The max and RMS pose errors, true and as the encoders estimate them (Table I)."""
    pte_mm, ote = pose_errors(logs)
    est_pos, est_ori = estimated_errors(model, logs["pose"][1], logs["q_desired"][1], logs["q"][1])
    out = {}
    out["max_pte_mm"], out["rms_pte_mm"] = max_rms(pte_mm)
    out["max_ote_rad"], out["rms_ote_rad"] = max_rms(ote)
    out["est_max_pte_mm"], out["est_rms_pte_mm"] = max_rms(1e3 * est_pos)
    out["est_max_ote_rad"], out["est_rms_ote_rad"] = max_rms(est_ori)
    return out


def _failure_counts(logs: dict) -> dict:
    """The tension distribution's failures, the slack samples and the forward kinematics'
    failures, with the first time of each."""
    out = {}
    tf, failures = logs["td_failures"]
    out["td_failures"] = int(failures[-1, 0])
    out["first_td_failure_s"] = _first_time(tf, failures[:, 0] > 0)
    ts, slack = logs["slack_cables"]
    out["slack_events"] = int(np.count_nonzero(slack[:, 0] > 0))
    out["first_slack_s"] = _first_time(ts, slack[:, 0] > 0)
    out["fk_failures"] = int(logs["fk_failures"][1][-1, 0])
    return out


def _tension_metrics(model: CdprModel, logs: dict) -> dict:
    """The tensions' range and overloads, the plant's own counts and the torques."""
    out = {}
    tt, tensions = logs["tensions"]
    # the rigid-cable plant applies any tension; above t_max the real cable or winch would not
    # hold it: samples with at least one cable over its limit on the platform side or, past a
    # drawing point's friction, on the drum side (NaN counts, as for slack)
    over = np.any(~(tensions <= model.tension_max), axis=1)
    if "drum_tensions" in logs:
        over |= np.any(~(logs["drum_tensions"][1] <= model.tension_max), axis=1)
    out["overload_events"] = int(np.count_nonzero(over))
    out["first_overload_s"] = _first_time(tt, over)
    out["min_tension_n"] = float(tensions.min())
    out["max_tension_n"] = float(tensions.max())
    if "drum_tensions" in logs:      # the winch side of the drawing points (capstan friction)
        out["max_drum_tension_n"] = float(logs["drum_tensions"][1].max())
    if "cable_stretch" in logs:      # elastic cables: s = l + d - L (< 0: slack, counted above)
        stretch = logs["cable_stretch"][1]
        out["min_cable_stretch_mm"] = float(1e3 * stretch.min())
        out["max_cable_stretch_mm"] = float(1e3 * stretch.max())
    if "solver_failures" in logs:    # catenary cables: Newton's running counts (`truth.catenary`)
        out["plant_solver_failures"] = int(logs["solver_failures"][1][-1, 0])
        out["plant_solver_iterations"] = int(logs["solver_iterations"][1][-1, 0])
        out["plant_solver_max_iterations"] = int(logs["solver_max_iterations"][1][-1, 0])
    commanded = logs["motor_torque"][1]
    out["max_abs_torque_nm"] = float(np.abs(commanded).max())
    if "motor_torque_applied" in logs:  # a torque limit is on: what reached the motors
        applied = logs["motor_torque_applied"][1]
        out["max_abs_applied_torque_nm"] = float(np.abs(applied).max())
        out["saturated_samples"] = int(np.count_nonzero(np.any(applied != commanded, axis=1)))
    return out


def _event_metrics(model: CdprModel, logs: dict) -> dict:
    """The ring-down after each payload event and the mass estimate's final value and spread
    after the pick."""
    out = {}
    tt, tensions = logs["tensions"]
    payload_t, payload = logs["payload"]
    for name, ring in ring_down_times(tt, tensions, np.interp(tt, payload_t, payload[:, 0]),
                                      moving_desired(logs, tt)).items():
        out[f"ring_down_{name.replace(' ', '_')}_s"] = ring.time
    if "parameter_estimates" in logs:
        te, theta = logs["parameter_estimates"]
        mass_col = layouts.theta_layout(model.num_cables).rows["mass"].start
        out["final_mass_estimate_kg"] = float(theta[-1, mass_col])
        picks = [start for name, start in payload_events(payload_t, payload[:, 0]) if name == "pick"]
        if picks:
            after = (te >= picks[0] + MASS_RINGING_WINDOW[0]) & (te <= picks[0] + MASS_RINGING_WINDOW[1])
            if np.any(after):
                out["mass_estimate_std_after_pick_kg"] = float(np.std(theta[after, mass_col]))
    return out
