"""The adaptive law of DualSpaceAdaptive (eq. 14-32) inside the controller and in closed loop.

- Khalil's projection holds in the controller: under large persistent errors, over many updates,
  every estimate stays in [a - delta, b + delta] and those pushed outward settle in the layer.
- The adaptation's sign: the platform held still 5 mm below x_d with the mass estimate 40 kg low
  makes the estimate rise (and 5 mm above with it 40 kg high makes it fall), for both s_x forms.
- Closed loop (make_diagram / simulate): a static hold with the mass estimate 40 kg low, no
  friction, no payload: the estimate rises toward 91 kg and the position error falls.
"""

import numpy as np
import pytest

from cdpr_drake.config import default_scenario_path, load_scenario
from cdpr_drake.experiment.simulation import simulate
from cdpr_drake.systems.adaptive import DualSpaceAdaptive
from cdpr_drake.systems.feedforward import NominalDynamics

from controller_inputs import PAPER_GAINS, adaptation
from test_controllers import angles, pinned, step, table_ii_vectors

TRUE_MASS = 91.058
MASS_COLUMN = 16  # theta = [F_s (8), F_v (8), m, m d (3), h (6)]
HOME = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])


def held_still(model, *, pose_d, pose, mass, s_x_form, gamma_q=0.0):
    """An adaptive controller, nominal friction 0, its encoders fixed at ``pose`` (q_dot = 0)
    while the references ask for ``pose_d`` at rest."""
    nominal = NominalDynamics.of(model, viscous=0.0, dry=0.0, mass=mass)
    law = adaptation(s_x_form=s_x_form, gamma_dry=gamma_q, gamma_viscous=gamma_q)
    system = DualSpaceAdaptive(model, nominal, adaptation=law, gains=PAPER_GAINS, initial_pose=pose_d)
    context = pinned(system, motor_angles=angles(model, pose), pose_desired=pose_d,
                     q_desired=angles(model, pose_d))
    return system, context


# --- projection within the controller --------------------------------------------------------

@pytest.mark.parametrize("direction", [+1.0, -1.0], ids=["platform_low", "platform_high"])
def test_estimates_never_leave_the_boundary_layer(direction, model, rng):
    """1500 updates (0.75 s) of large, persistent errors in pose and speed, with gains 100x
    Table II's: every estimate stays in [a - delta, b + delta] at every update, and the ones
    driven outward stop inside the layer."""
    gamma, lower, upper, delta = table_ii_vectors()
    law = adaptation(gamma_dry=50.0, gamma_viscous=1e-2,
                               gamma_x=tuple(100.0 * gamma[16:]))
    nominal = NominalDynamics.of(model, viscous=0.02, dry=2.0)
    system = DualSpaceAdaptive(model, nominal, adaptation=law, gains=PAPER_GAINS)
    pose = HOME - direction * np.array([0.05, -0.04, 0.10, 0.02, -0.03, 0.05])
    qdot = rng.uniform(-2.0, 2.0, 8)
    context = pinned(system, motor_angles=angles(model, pose), motor_speeds=qdot,
                     pose_desired=HOME, q_desired=angles(model, HOME),
                     twist_desired=[0.1, -0.2, 0.1, 0.05, 0.0, -0.05], accel_desired=[0.5, 0.2, -0.3, 0.1, 0.2, 0])
    history = []
    for _ in range(1500):
        theta = step(system, context)["parameter_estimates"]
        assert np.all(theta >= lower - delta) and np.all(theta <= upper + delta)
        history.append(theta)
    history = np.array(history)
    final = history[-1]
    outside = (final > upper) | (final < lower)
    # The test is not vacuous: most estimates were driven against a bound and sit in its layer.
    assert outside.sum() >= 13, outside
    in_layer = (final[outside] <= upper[outside] + delta[outside]) & (final[outside] >= lower[outside] - delta[outside])
    assert np.all(in_layer)
    # The mass went to the bound the error pushes it to: up (b + delta) if low, down if high.
    if direction > 0:
        assert upper[MASS_COLUMN] < final[MASS_COLUMN] <= upper[MASS_COLUMN] + delta[MASS_COLUMN]
    else:
        assert lower[MASS_COLUMN] - delta[MASS_COLUMN] <= final[MASS_COLUMN] < lower[MASS_COLUMN]
    # The discrete step's clamp holds the ones that would overshoot exactly at the layer's edge;
    # the others approach it with the outward rate scaled toward zero.
    at_edge = np.isclose(final, upper + delta, rtol=0, atol=1e-12) | np.isclose(final, lower - delta, rtol=0, atol=1e-12)
    assert at_edge.sum() >= 10


# --- the adaptation's sign -------------------------------------------------------------------

@pytest.mark.parametrize("s_x_form", ["as_printed", "unit_consistent"])
def test_mass_estimate_rises_when_the_platform_sags(s_x_form, model):
    """Held 5 mm below x_d with 40 kg too little mass believed: every update raises the mass
    estimate and the commanded upward force; the estimate passes the truth (the platform never
    rises: it is held) and is stopped by the projection below b + delta = 600.1 kg."""
    system, context = held_still(model, pose_d=HOME, pose=HOME - [0, 0, 0.005, 0, 0, 0],
                                 mass=TRUE_MASS - 40.0, s_x_form=s_x_form)
    mass, lift = [TRUE_MASS - 40.0], []
    for _ in range(40):
        out = step(system, context)
        mass.append(out["parameter_estimates"][MASS_COLUMN])
        lift.append(out["wrench_command"][2])
    assert np.all(np.diff(mass) > 0)
    assert np.all(np.diff(lift[1:]) > 0)
    # Rate: Gamma_m g s_x,z with s_x,z = lambda e_z (unit consistent) or lambda e_z / r: the
    # printed form adapts 1/r = 44 times faster.
    rate = (mass[-1] - mass[0]) / (40 * 5e-4)
    lam = 10.0 / (1.0 + np.linalg.norm(angles(model, HOME) - angles(model, HOME - [0, 0, 0.005, 0, 0, 0])))
    expected = 120.0 * 9.81 * lam * 0.005 / (model.winch_ratios[0] if s_x_form == "as_printed" else 1.0)
    np.testing.assert_allclose(rate, expected, rtol=0.02)
    # Friction estimates untouched (Gamma_q = 0).
    np.testing.assert_array_equal(out["parameter_estimates"][:16], 0.0)
    if s_x_form == "as_printed":
        for _ in range(1000):
            out = step(system, context)
        final = out["parameter_estimates"][MASS_COLUMN]
        assert 600.0 < final <= 600.1


@pytest.mark.parametrize("s_x_form", ["as_printed", "unit_consistent"])
def test_mass_estimate_falls_when_the_platform_rides_high(s_x_form, model):
    system, context = held_still(model, pose_d=HOME, pose=HOME + [0, 0, 0.005, 0, 0, 0],
                                 mass=TRUE_MASS + 40.0, s_x_form=s_x_form)
    mass = [TRUE_MASS + 40.0]
    for _ in range(20):
        mass.append(step(system, context)["parameter_estimates"][MASS_COLUMN])
    assert np.all(np.diff(mass) < 0)


def test_sag_off_centre_raises_the_mass_estimate(model):
    """The same at a pose away from the centre and the reference: the sign does not depend on
    where the platform is (e_x = -J^+ R e_q points up)."""
    pose_d = np.array([-1.5, 1.0, 2.0, 0.02, -0.01, 0.05])
    system, context = held_still(model, pose_d=pose_d, pose=pose_d - [0, 0, 0.005, 0, 0, 0],
                                 mass=TRUE_MASS - 40.0, s_x_form="unit_consistent", gamma_q=0.5)
    mass = [TRUE_MASS - 40.0]
    for _ in range(20):
        out = step(system, context)
        mass.append(out["parameter_estimates"][MASS_COLUMN])
    assert np.all(np.diff(mass) > 0)


# --- closed loop -----------------------------------------------------------------------------

#: A static hold at the home pose: no payload, no true friction, the adaptive controller's
#: nominal mass 40 kg below the platform's 91.058 kg and its nominal friction 0.
STATIC_HOLD = """
trajectory:
  - {{time: 0.0, pose: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]}}
payload: {{mass: 0.0}}
plant: {{friction: {{viscous: [0.0], dry: [0.0]}}}}
controllers:
  adaptive: !DualSpaceAdaptiveConfig
    nominal: {{mass: 51.058, viscous: [0.0], dry: [0.0]}}
    s_x_form: {s_x_form}
controller: adaptive
duration: 3.0
"""


@pytest.mark.parametrize("s_x_form", ["as_printed", "unit_consistent"])
def test_closed_loop_hold_learns_the_mass(s_x_form):
    """The platform sags under the 40 kg it is not told about; the mass estimate rises toward
    91 kg and the position error falls. Measured here (3 s, Table II gains):
    as_printed: estimate 91.06 kg at 3 s (overshoot to ~117 kg at 50 ms), max PTE ~1 mm early,
    ~1e-4 mm at the end; unit_consistent (Gamma_x effectively / 44): 86.9 kg at 3 s, max PTE
    ~4.8 mm at 0.1 s, ~0.08 mm at the end."""
    scenario = load_scenario(default_scenario_path(), overrides=[STATIC_HOLD.format(s_x_form=s_x_form)])
    result = simulate(scenario)
    assert result.status == "complete", result.reason
    assert result.metrics["td_failures"] == 0 and result.metrics["slack_events"] == 0
    t_theta, theta = result.logs["parameter_estimates"]
    mass = theta[:, MASS_COLUMN]
    assert mass[0] == pytest.approx(TRUE_MASS - 40.0)
    final = mass[-1]
    # Rises toward the truth: at the end within 5 kg (printed form: 0.5 kg), and still rising or settled.
    assert abs(final - TRUE_MASS) < (0.5 if s_x_form == "as_printed" else 5.0)
    assert abs(mass[t_theta > 2.0] - TRUE_MASS).max() < abs(mass[0] - TRUE_MASS)
    if s_x_form == "unit_consistent":
        assert np.all(np.diff(mass[t_theta > 1.0]) >= -1e-9)
    # The position error falls: the last half second's worst is a tenth of the first's.
    t, pose = result.logs["pose"]
    _, pose_d = result.logs["pose_desired"]
    pte = np.linalg.norm(pose[:, 0:3] - pose_d[:, 0:3], axis=1)
    early, late = pte[t <= 0.5].max(), pte[t >= 2.5].max()
    assert early > 5e-4  # the sag is real (> 0.5 mm)
    assert late < 0.1 * early
    assert pte[-1] < 2e-4
