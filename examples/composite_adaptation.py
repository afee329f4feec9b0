"""Composite adaptation from the cable-tension sensors against the paper's adaptive law.

Prints the figures of the README's section "Composite adaptation" and draws its mass-estimate
figure (the Fig. 10 analogue of both controllers):

    python examples/composite_adaptation.py paper       # Table I scenario: errors, convergence, figure
    python examples/composite_adaptation.py hold        # 120 s static holds with imperfect sensors
    python examples/composite_adaptation.py trade       # kappa and the filter bandwidth
    python examples/composite_adaptation.py realistic   # cogiro_realistic.yaml, sensor on either side, with/without mu

Every run is a scenario (a shipped file plus YAML overrides) simulated by `simulate`; the
sensors' noise, bias and quantisation are the plant's (`plant.tension_sensors`), seeded.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from cdpr_drake.truth.cables import lumped_cable_mass
from cdpr_drake.config import build_model, default_scenario_path, load_scenario
from cdpr_drake.experiment.simulation import simulate
from cdpr_drake.results.metrics import COMPLETED

SCENARIOS = default_scenario_path().parent
MASS = 16                  # row of m in theta = [F_s (8), F_v (8), m, m d (3), h (6), (mu)]
MU = 26                    # row of the drawing-point friction estimate, when there is one
PLATFORM = 91.058          # kg, CoGiRo's CAD platform
LOADED = PLATFORM + 110.0  # kg, with the pallet


def settled_at(t, mass, truth, start, stop, tolerance=0.05):
    """First time in [start, stop) from which the estimate stays within ``tolerance`` of ``truth``."""
    window = (t >= start) & (t < stop)
    outside = np.flatnonzero(window & (np.abs(mass - truth) > tolerance * truth))
    return float(t[window][0]) if outside.size == 0 else float(t[outside[-1] + 1])


def run(scenario, name):
    result = simulate(scenario, controller=name)
    if result.status not in COMPLETED:
        raise SystemExit(f"{name}: {result.status}: {result.reason}")
    return result


def paper(figure: Path) -> None:
    """The paper's pick-and-place: Table I rows and the mass estimate's settling times."""
    scenario = load_scenario(SCENARIOS / "cogiro_pick_and_place.yaml")
    runs = {name: run(scenario, name) for name in ("adaptive", "composite")}
    print(f"{'':24}{'adaptive':>12}{'composite':>12}")
    for key, label in (("max_pte_mm", "max PTE [mm]"), ("rms_pte_mm", "RMS PTE [mm]"),
                       ("max_ote_rad", "max OTE [rad]"), ("rms_ote_rad", "RMS OTE [rad]"),
                       ("td_failures", "TD failures"), ("slack_events", "slack samples")):
        print(f"{label:24}" + "".join(f"{r.metrics[key]:>12.3g}" for r in runs.values()))
    for label, truth, start, stop, end in (("lift (19-20 s)", LOADED, 19.0, 40.0, 20.0),
                                           ("drop (40-41 s)", PLATFORM, 40.0, 60.0, 41.0)):
        times = [settled_at(r.logs["parameter_estimates"][0], r.logs["parameter_estimates"][1][:, MASS],
                            truth, start, stop) for r in runs.values()]
        print(f"{'within 5 % after ' + label:24}" + "".join(f"{t - end:>+11.2f}s" for t in times))
    draw(runs, figure)


def draw(runs, path: Path) -> None:
    """The mass estimates of both controllers with the truth: the whole run, then the pick and
    the drop enlarged."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), gridspec_kw={"width_ratios": [2.2, 1, 1]})
    t, payload = runs["adaptive"].logs["payload"]
    for ax, (start, stop) in zip(axes, ((0, 60), (18.5, 24.0), (39.5, 45.0))):
        ax.plot(t, PLATFORM + payload[:, 0], "k--", lw=1.2, label="truth")
        for name, result in runs.items():
            times, theta = result.logs["parameter_estimates"]
            ax.plot(times, theta[:, MASS], lw=1.2, label=name)
        ax.set_xlim(start, stop)
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("mass estimate [kg]")
    axes[0].legend(loc="center right", fontsize=9)
    axes[1].set_title("pick (lift 19-20 s)", fontsize=10)
    axes[2].set_title("drop (40-41 s)", fontsize=10)
    fig.suptitle("Mass estimate: the paper's adaptive law and composite adaptation (the Fig. 10 analogue)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


#: The static hold: home pose, no payload, the mass believed 40 kg low, the friction believed
#: inside the projection's bounds (0.025 of b = 0.03: a held platform does not excite it).
HOLD = """
trajectory: [{time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}]
payload: {mass: 0.0}
duration: 120.0
controllers:
  adaptive: !DualSpaceAdaptiveConfig {nominal: {mass: 51.058, viscous: [0.025], dry: [1.2]}}
  composite: !DualSpaceCompositeAdaptiveConfig {nominal: {mass: 51.058, viscous: [0.025], dry: [1.2]}}
"""
SENSORS = (("ideal", "{}"), ("5 N noise", "{noise_std: 5.0}"),
           ("10 N bias, cable 1", "{bias: [10.0, 0, 0, 0, 0, 0, 0, 0]}"),
           ("10 N quantum", "{resolution: 10.0}"),
           ("all: 5 N, 10 N, 1 N", "{noise_std: 5.0, bias: [10.0, 0, 0, 0, 0, 0, 0, 0], resolution: 1.0}"))


def hold() -> None:
    """120 s static holds: the estimates' range and margin to the bounds, the position error."""
    base = load_scenario(SCENARIOS / "static_hold.yaml", overrides=[HOLD])
    adaptive = base.controllers["adaptive"]
    lower = np.r_[np.full(8, adaptive.dry_bounds[0]), np.full(8, adaptive.viscous_bounds[0]), adaptive.lower_x]
    upper = np.r_[np.full(8, adaptive.dry_bounds[1]), np.full(8, adaptive.viscous_bounds[1]), adaptive.upper_x]
    print(f"{'':32}{'max PTE':>9}{'RMS PTE':>9}{'RMS 60-120 s':>13}{'5 % at':>8}{'mass 60-120 s':>18}"
          f"{'m d_x, m d_y':>16}{'margin':>8}")
    print(f"{'':32}{'[mm]':>9}{'[mm]':>9}{'[um]':>13}{'[s]':>8}{'[kg]':>18}{'[kg m]':>16}{'':>8}")
    cases = [("adaptive", "adaptive", "{}")] + [("composite, " + label, "composite", text) for label, text in SENSORS]
    for label, name, sensors in cases:
        scenario = load_scenario(SCENARIOS / "static_hold.yaml",
                                 overrides=[HOLD, f"{{plant: {{tension_sensors: {sensors}}}}}"])
        result = run(scenario, name)
        t, theta = result.logs["parameter_estimates"]
        _, pose = result.logs["pose"]
        _, pose_d = result.logs["pose_desired"]
        pte = 1e3 * np.linalg.norm(pose_d[:, 0:3] - pose[:, 0:3], axis=1)
        late = t >= 60.0
        margin = np.minimum(theta - lower, upper - theta)[t >= 1.0].min()
        mass = theta[late, MASS]
        print(f"{label:32}{pte.max():>9.4f}{np.sqrt(np.mean(pte ** 2)):>9.4f}"
              f"{1e3 * np.sqrt(np.mean(pte[late] ** 2)):>13.3f}"
              f"{settled_at(t, theta[:, MASS], PLATFORM, 0.0, 120.0):>8.2f}"
              f"{f'[{mass.min():.2f}, {mass.max():.2f}]':>18}"
              f"{f'{theta[-1, MASS + 1]:.3f}, {theta[-1, MASS + 2]:.3f}':>16}{margin:>8.4f}")


#: (kappa, bandwidth [rad/s]) of the trade-off table.
TRADE = ((5e-4, 30.0), (1e-3, 30.0), (2e-3, 30.0), (5e-3, 30.0), (2e-2, 30.0), (2e-3, 10.0), (2e-3, 100.0))


def trade() -> None:
    """kappa and the bandwidth: the paper scenario's errors and settling, and the mass
    estimate's spread in a 20 s hold with 5 N of sensor noise."""
    print(f"{'kappa':>8}{'a [rad/s]':>10}{'max PTE [mm]':>14}{'RMS PTE [mm]':>14}{'5 % after lift [s]':>20}"
          f"{'hold: mass std [kg]':>21}")
    for kappa, bandwidth in TRADE:
        entry = (f"{{controllers: {{composite: !DualSpaceCompositeAdaptiveConfig {{kappa: {kappa}, "
                 f"bandwidth: {bandwidth}}}}}}}")
        paper_run = run(load_scenario(SCENARIOS / "cogiro_pick_and_place.yaml", overrides=[entry]), "composite")
        t, theta = paper_run.logs["parameter_estimates"]
        settled = settled_at(t, theta[:, MASS], LOADED, 19.0, 40.0) - 20.0
        held = run(load_scenario(SCENARIOS / "static_hold.yaml", overrides=[
            HOLD, "{duration: 20.0, plant: {tension_sensors: {noise_std: 5.0}}}",
            entry.replace("{kappa", "{nominal: {mass: 51.058, viscous: [0.025], dry: [1.2]}, kappa")]), "composite")
        th, theta_h = held.logs["parameter_estimates"]
        spread = theta_h[th >= 10.0, MASS].std()
        print(f"{kappa:>8g}{bandwidth:>10g}{paper_run.metrics['max_pte_mm']:>14.2f}"
              f"{paper_run.metrics['rms_pte_mm']:>14.2f}{settled:>+20.2f}{spread:>21.3f}")


#: The realistic runs: (label, sensor side, controller, the composite entry's change, the
#: drawing-point friction coefficient of the plant (None: the file's)).
REALISTIC = (("adaptive", "drum", "adaptive", "{}", None),
             ("composite, 26 estimates", "drum", "composite", "{drawing_point_friction: null}", None),
             ("composite, 26 estimates", "platform", "composite", "{drawing_point_friction: null}", None),
             ("composite + mu (the file's)", "drum", "composite", "{}", None),
             ("composite + mu", "platform", "composite", "{drawing_point_friction: {sensors_at: platform}}", None),
             ("composite + mu, not compensated", "drum", "composite",
              "{drawing_point_friction: {sensors_at: drum, compensate: false}}", None),
             ("composite + mu, v0 = 5 mm/s", "drum", "composite",
              "{drawing_point_friction: {sensors_at: drum, sliding_speed: 0.005}}", None),
             ("composite + mu, v0 = 0.2 mm/s", "drum", "composite",
              "{drawing_point_friction: {sensors_at: drum, sliding_speed: 0.0002}}", None),
             ("composite + mu, kappa 5e-4", "drum", "composite", "{kappa: 0.0005}", None),
             ("composite + mu, a = 10 rad/s", "drum", "composite", "{bandwidth: 10.0}", None),
             ("adaptive, plant mu = 0", "drum", "adaptive", "{}", 0.0),
             ("composite + mu, plant mu = 0", "drum", "composite", "{}", 0.0),
             ("adaptive, plant mu = 0.25", "drum", "adaptive", "{}", 0.25),
             ("composite, 26 est., plant mu = 0.25", "drum", "composite", "{drawing_point_friction: null}", 0.25),
             ("composite + mu, plant mu = 0.25", "drum", "composite", "{}", 0.25))


def realistic() -> None:
    """cogiro_realistic.yaml: adaptive and composite, with and without the drawing-point
    friction estimate mu, the sensor at the drum or at the platform."""
    print(f"{'':36}{'sensors':>9}{'est. max/RMS PTE':>18}{'true max/RMS PTE':>18}{'est. max/RMS OTE':>20}"
          f"{'TD':>4}{'slack':>6}{'carried':>9}{'std':>6}{'final':>7}{'mu 20-60 s':>12}{'mu end':>8}")
    peaks = {}
    for label, at, name, entry, mu in REALISTIC:
        friction = "" if mu is None else f", drawing_point_friction: {{coefficient: {mu}}}"
        scenario = load_scenario(SCENARIOS / "cogiro_realistic.yaml", overrides=[
            f"{{plant: {{tension_sensors: {{at: {at}}}{friction}}}}}",
            f"{{controllers: {{composite: !DualSpaceCompositeAdaptiveConfig {entry}}}}}"])
        r = run(scenario, name)
        m, (t, theta) = r.metrics, r.logs["parameter_estimates"]
        carried = theta[(t >= 25.0) & (t < 40.0), MASS].mean()
        after_lift = theta[(t >= 20.0) & (t < 30.0), MASS]
        ringing = after_lift.std()
        if label.endswith("(the file's)"):
            true_mu = scenario.plant.drawing_point_friction.coefficient
            near = np.abs(theta[:, MU] - true_mu) <= 0.1 * true_mu
            held = {s: theta[np.searchsorted(t, s), MU] for s in (20.0, 40.0)}
            tracking = (f"{label}: mu within 10 % of {true_mu} first at {t[np.flatnonzero(near)[0]]:.2f} s; "
                        f"{held[20.0]:.3f} at 20 s, {held[40.0]:.3f} at 40 s")
        if label.endswith("(the file's)") or "kappa" in label:
            spectrum = np.abs(np.fft.rfft(after_lift - after_lift.mean()))
            peaks[label] = np.fft.rfftfreq(after_lift.size, t[1] - t[0])[np.argmax(spectrum)]
        estimate = (f"{theta[t >= 20.0, MU].mean():>12.4f}{theta[-1, MU]:>8.4f}" if theta.shape[1] > MU
                    else f"{'-':>12}{'-':>8}")
        print(f"{label:36}{at:>9}{m['est_max_pte_mm']:>9.2f}/{m['est_rms_pte_mm']:<8.3f}"
              f"{m['max_pte_mm']:>9.1f}/{m['rms_pte_mm']:<8.1f}"
              f"{m['est_max_ote_rad']:>10.2e}/{m['est_rms_ote_rad']:<9.2e}{m['td_failures']:>4}"
              f"{m['slack_events']:>6}{carried:>9.1f}{ringing:>6.1f}{theta[-1, MASS]:>7.1f}{estimate}")
    scenario = load_scenario(SCENARIOS / "cogiro_realistic.yaml")
    model = build_model(scenario)
    cable = lumped_cable_mass(model, scenario.trajectory[0].pose, scenario.plant.cables)[0][0]
    print(tracking)
    for label, peak in peaks.items():
        print(f"{label}: the mass estimate's spectrum over 20-30 s peaks at {peak:.2f} Hz")
    print(f"truth: {LOADED + cable:.1f} kg carried, {PLATFORM + cable:.1f} kg at the end (with "
          f"the {cable:.2f} kg of cable lumped on the platform); "
          f"mu = {scenario.plant.drawing_point_friction.coefficient}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("part", choices=("paper", "hold", "trade", "realistic"))
    parser.add_argument("--figure", type=Path, default=Path("docs/composite_mass_estimates.png"))
    args = parser.parse_args()
    if args.part == "paper":
        paper(args.figure)
    elif args.part == "hold":
        hold()
    elif args.part == "trade":
        trade()
    else:
        realistic()


if __name__ == "__main__":
    main()
