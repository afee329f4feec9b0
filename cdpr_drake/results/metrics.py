"""Table I metrics from logged signals (seed paper, Section V-B), vectorised over the samples.

PTE is the position tracking error |p_d - p| of P [mm]; OTE the orientation tracking error, the
angle of the rotation Q_d^T Q [rad]. Both from the true pose, and, separately, from the paper's
own estimate e_x = J^+ R e_q (Section V-B; -J^+ R e_q with the winding sign of eq. 1), which is
all the real robot could measure.
"""

from __future__ import annotations

import numpy as np

from .. import _kernels as _k
from .. import kinematics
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
    pte_mm, ote = pose_errors(logs)
    est_pos, est_ori = estimated_errors(model, pose, logs["q_desired"][1], logs["q"][1])
    out = {}
    out["max_pte_mm"], out["rms_pte_mm"] = max_rms(pte_mm)
    out["max_ote_rad"], out["rms_ote_rad"] = max_rms(ote)
    out["est_max_pte_mm"], out["est_rms_pte_mm"] = max_rms(1e3 * est_pos)
    out["est_max_ote_rad"], out["est_rms_ote_rad"] = max_rms(est_ori)
    tf, failures = logs["td_failures"]
    out["td_failures"] = int(failures[-1, 0])
    out["first_td_failure_s"] = _first_time(tf, failures[:, 0] > 0)
    ts, slack = logs["slack_cables"]
    out["slack_events"] = int(np.count_nonzero(slack[:, 0] > 0))
    out["first_slack_s"] = _first_time(ts, slack[:, 0] > 0)
    out["fk_failures"] = int(logs["fk_failures"][1][-1, 0])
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
    if "parameter_estimates" in logs:
        theta = logs["parameter_estimates"][1]
        mass_col = 2 * model.num_cables
        out["final_mass_estimate_kg"] = float(theta[-1, mass_col])
    return out
