"""Is the cables' compliance observable from the forward kinematics' residual? The numbers behind
docs/studies/true_pose.md, "EA believed wrong".

Simulates SCENARIO with CONTROLLER (a stretch-aware entry) and, offline on what that controller
read (the delayed encoders, the tension sensors), forms the stretch-aware chords of eq. S5 with
the compliance scaled by kappa (EA = EA_believed / kappa), fits them by the nominal forward
kinematics and prints, for kappa = 1 (the belief) and the scenario's truth:

- the residual's sensitivity to kappa, phi = d e / d kappa (finite differences of the forward
  kinematics; in the 2 of 8 directions of the left null space of J), its size over time and its
  Fisher information against the tension sensors' noise (the Cramer-Rao bound on kappa);
- the part of the residual the calibration errors leave, -P_N (eps(x) - eps(x0)) with eps = the
  true geometry's chords less the nominal's at the true pose (the encoders homed at x0 absorb
  eps(x0)), and the residual differenced against the homing sample's (eq. S32);
- the batch least-squares kappa over the run (eq. S33 on all of it, no prior, no forgetting), raw and differenced, with the
  sensors' readings and with the platform-side tensions (the capstan's share of the bias).

    python benchmarks/compliance_observability.py [SCENARIO] [--controller adaptive+elastic]
        [--duration 60] [--believed EA] [--every 10] [--logs RESULTS/CONTROLLER/logs.npz]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cdpr_drake import kinematics, stretch  # noqa: E402
from cdpr_drake.config import build_model, load_scenario  # noqa: E402
from cdpr_drake.experiment import simulate  # noqa: E402
from cdpr_drake.experiment.blocks import plant_parameters  # noqa: E402


def chords(model, EA, d, q, t, q0, t0):
    """Eq. S3-S5: the chords the encoders ``q`` and tensions ``t`` imply, homed at (q0, t0)."""
    l0, r = model.reference_lengths, model.winch_ratios
    homing = stretch.stretch_at_length(EA, l0 - r * q0 + d, t0)
    encoder = l0 - r * q
    return encoder - homing + stretch.stretch(EA, encoder + d - homing, t)


def residual(model, lengths, guess):
    """(pose, e = l(pose) - lengths) of the nominal least-squares forward kinematics."""
    fk = kinematics.forward_kinematics(model, lengths, guess, residual_tolerance=np.inf)
    return fk.pose, kinematics.cable_lengths(model, fk.pose) - lengths


def null_projector(model, pose):
    """P_N = I - J (J^T J)^-1 J^T at ``pose``: the left null space of J."""
    J = kinematics.jacobian(model, pose)
    return np.eye(J.shape[0]) - J @ np.linalg.solve(J.T @ J, J.T)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenario", nargs="?", default="scenarios/cogiro_realistic.yaml")
    parser.add_argument("--controller", default="adaptive+elastic")
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--believed", type=float, default=None, help="EA believed [N] (default: the entry's)")
    parser.add_argument("--every", type=int, default=10, help="analyse every n-th logged sample")
    parser.add_argument("--logs", default=None, help="a results folder's logs.npz of CONTROLLER on SCENARIO "
                        "(instead of simulating)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, overrides=[f"{{duration: {args.duration}}}"])
    if args.logs is None:
        logs = simulate(scenario, controller=args.controller).logs
        logged_period = scenario.logging_period
    else:
        saved = np.load(args.logs)
        logs = {name[:-2]: (saved[name], saved[name[:-2]]) for name in saved.files if name.endswith("_t")}
        logged_period = float(np.median(np.diff(logs["q_measured"][0])))
    model = build_model(scenario)
    truth, _ = plant_parameters(scenario, model)
    m = model.num_cables
    belief = scenario.controllers[args.controller].elasticity
    columns = belief.columns(m)
    EA_b = columns[:, 0] if args.believed is None else np.full(m, args.believed)
    d = columns[:, 1]
    EA_true = np.asarray(scenario.plant.cables.axial_stiffness, dtype=float) * np.ones(m)
    kappa_true = float(np.mean(EA_b / EA_true))
    times, q = logs["q_measured"]
    _, t_sensor = logs["measured_tensions"]
    _, t_platform = logs["tensions"]
    _, pose_true = logs["pose"]
    period = scenario.control_period
    sigma_t = scenario.plant.tension_sensors.noise_std
    idx = np.arange(0, len(times), args.every)
    print(f"{args.scenario}, {args.controller}, {args.duration:g} s; EA believed {EA_b[0]:.4g} N, true "
          f"{EA_true[0]:.4g} N: kappa = EA_b / EA = {kappa_true:.3f}; {len(idx)} samples analysed")

    def calibration(pose):
        """eps(x) = l_true(x) - l_nominal(x); the encoders homed at x0 read l_true - eps(x0)."""
        return kinematics.cable_lengths(truth, pose) - kinematics.cable_lengths(model, pose)

    pick, drop = scenario.payload.pick_time, scenario.payload.drop_time
    windows = ((0.0, pick), (pick, pick + 6.0), (pick + 6.0, drop), (drop, drop + 6.0), (drop + 6.0, args.duration))
    for label, tensions in (("sensors", t_sensor), ("platform-side", t_platform)):
        q0, t0 = q[0], tensions[0]
        pose = pose_true[0].copy()
        e, phi, calib = np.empty((len(idx), m)), np.empty((len(idx), m)), np.empty((len(idx), m))
        for n, k in enumerate(idx):
            lengths = chords(model, EA_b, d, q[k], tensions[k], q0, t0)
            pose, e[n] = residual(model, lengths, pose)
            h = 1e-3
            _, e_plus = residual(model, chords(model, EA_b / (1 + h), d, q[k], tensions[k], q0, t0), pose)
            phi[n] = (e_plus - e[n]) / h
            # the calibration's part: the true chords at the true pose through the nominal FK
            P = null_projector(model, pose)
            calib[n] = -P @ (calibration(pose_true[k]) - calibration(pose_true[0]))
        # differenced against the homing sample: the homing residual carried to the current null space
        e_diff = np.array([e[n] - null_projector(model, pose_true[k]) @ e[0] for n, k in enumerate(idx)])
        phi2 = np.sum(phi * phi, axis=1)
        info = np.sum(phi2) * args.every * (logged_period / period) / (sigma_t * np.mean(
            model.reference_lengths + d) / EA_true[0]) ** 2
        print(f"\n[{label} tensions]")
        print(f"  |phi| = |d e / d kappa|: median {1e3 * np.median(np.sqrt(phi2)):.3g} mm, p95 "
              f"{1e3 * np.percentile(np.sqrt(phi2), 95):.3g} mm, max {1e3 * np.sqrt(phi2.max()):.3g} mm")
        print(f"  |e| (residual at the belief): median {1e3 * np.median(np.linalg.norm(e, axis=1)):.3g} mm, "
              f"max {1e3 * np.linalg.norm(e, axis=1).max():.3g} mm; calibration's part |P_N eps|: median "
              f"{1e3 * np.median(np.linalg.norm(calib, axis=1)):.3g} mm; differenced residual |e - P_N e_0|: "
              f"median {1e3 * np.median(np.linalg.norm(e_diff, axis=1)):.3g} mm")
        print(f"  Cramer-Rao std of kappa from the sensors' noise ({sigma_t:g} N) alone: {info ** -0.5:.2g}")
        # batch least squares on e(kappa) ~ e(1) + (kappa - 1) phi, linear in kappa (eq. S33)
        for name, r in (("raw", e), ("differenced", e_diff)):
            kappa = 1.0 - np.sum(phi * r) / np.sum(phi2)
            print(f"  batch least-squares kappa ({name}): {kappa:.3f} (truth {kappa_true:.3f})")
        for lo, hi in windows:
            w = (times[idx] >= lo) & (times[idx] < hi)
            if np.any(w):
                k_raw = 1.0 - np.sum(phi[w] * e[w]) / np.sum(phi2[w])
                k_diff = 1.0 - np.sum(phi[w] * e_diff[w]) / np.sum(phi2[w])
                print(f"  {lo:5.1f}-{hi:5.1f} s: RMS |phi| {1e3 * np.sqrt(np.mean(phi2[w])):.3g} mm; kappa "
                      f"raw {k_raw:.3f}, differenced {k_diff:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
