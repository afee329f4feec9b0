"""The closed-loop vibration modes (`cdpr_drake.vibration`) against the elastic plant's own step.

Independent reference: the elastic plant's compiled step (`cables.elastic_step_into`, the
`test_cables.Rig`) with each motor held by a joint PD computed from the state at every plant
step, started along the linearised mode's shape; the platform's z is then a damped sinusoid
whose frequency (zero crossings) and damping ratio (logarithmic decrement of its peaks) are
compared with the eigenvalue's.
"""

import numpy as np
import pytest
from pydrake.systems.analysis import DiscreteTimeApproximation

from cdpr_drake import dynamics, vibration
from cdpr_drake.systems import elastic_linearisation
from cdpr_drake.model import cogiro
from test_cables import HOME, STEP, Rig

EA, BETA, KP, KD = 2.5e5, 1e-2, 30.0, 1.0
DRUM_SIDE = 3.0     # the Rig's


@pytest.fixture(scope="module")
def model():
    return cogiro()


def platform_theta(model):
    return dynamics.to_base_frame(dynamics.body_parameters(
        model.platform_mass, model.platform_com, model.platform_inertia), np.eye(3))


def most_vertical(modes) -> int:
    """The mode whose platform motion is most along z."""
    return int(np.argmax([abs(modes.shapes[2, i]) / np.linalg.norm(modes.shapes[0:6, i])
                          for i in range(len(modes.frequencies))]))


def test_without_the_pd_the_modes_are_the_cables_alone(model):
    """K_p = K_d = 0, beta = 0: the platform on its cables with the motors free, undamped; its
    most vertical mode is the one `test_cables` simulates at EA = 5e5 N (5.496 Hz linearised
    there, 5.498 Hz in the plant step). With the PD in series the slowest mode is slower."""
    rig = Rig(model, axial_stiffness=5e5)
    free = vibration.closed_loop_modes(model, HOME, platform_theta(model), rig.t0, axial_stiffness=5e5,
                                       damping=0.0, drum_side_length=DRUM_SIDE, kp=0.0, kd=0.0)
    assert len(free.frequencies) == model.num_cables          # rank of B^T diag(k) B
    np.testing.assert_allclose(free.damping_ratios, 0.0, atol=1e-9)
    vertical = most_vertical(free)
    assert abs(free.frequencies[vertical] - 5.496) < 0.002
    held = vibration.closed_loop_modes(model, HOME, platform_theta(model), rig.t0, axial_stiffness=5e5,
                                       damping=BETA, drum_side_length=DRUM_SIDE, kp=KP, kd=KD)
    assert len(held.frequencies) == 6 + model.num_cables
    assert held.frequencies[0] < 0.8 * free.frequencies[0]
    assert np.all(held.damping_ratios > 0) and np.all(np.diff(held.frequencies) >= 0)


def test_most_vertical_mode_matches_the_plant_step_under_a_joint_pd(model):
    rig = Rig(model, axial_stiffness=EA, damping=BETA)
    modes = vibration.closed_loop_modes(model, HOME, platform_theta(model), rig.t0, axial_stiffness=EA,
                                        damping=BETA, drum_side_length=DRUM_SIDE, kp=KP, kd=KD)
    n = 6 + model.num_cables
    vertical = most_vertical(modes)
    shape = modes.shapes[:, vertical]
    shape = shape / shape[n + 2]                          # real, unit z velocity at t = 0
    rig.kick(0.005 * shape[n:n + 6].real, qdot=0.005 * shape[n + 6:].real)
    q0, tau0 = rig["motor_angles"].copy(), rig.tau.copy()
    z = []
    for _ in range(int(4.0 / STEP)):
        rig.tau = tau0 - KP * (rig["motor_angles"] - q0) - KD * rig["motor_speeds"]
        rig.step()
        z.append(rig.x[2] - HOME[2])
    z = np.array(z)
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = (up + z[up] / (z[up] - z[up + 1])) * STEP
    assert len(crossings) >= 4
    f_sim = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    peaks = [z[a:b].max() for a, b in zip(up[:-1], up[1:])]
    delta = np.log(peaks[0] / peaks[-1]) / (len(peaks) - 1)     # logarithmic decrement
    zeta_sim = delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)
    f_model, zeta_model = modes.frequencies[vertical], modes.damping_ratios[vertical]
    assert abs(f_sim - f_model) < 0.02 * f_model, (f_sim, f_model)
    assert abs(zeta_sim - zeta_model) < 0.05 * zeta_model, (zeta_sim, zeta_model)


# --- the linearisation as Drake LinearSystems (systems.elastic_linearisation) ----------------------

def held_linearisation(model, rig, **gains):
    return vibration.linearise(model, HOME, platform_theta(model), rig.t0, axial_stiffness=EA, damping=BETA,
                               drum_side_length=DRUM_SIDE, **({"kp": KP, "kd": KD} | gains))


def test_continuous_linear_system_has_the_modes_of_closed_loop_modes(model):
    """The LinearSystem's A (eq. V2), read back from Drake, has closed_loop_modes' modes to 1e-9."""
    rig = Rig(model, axial_stiffness=EA, damping=BETA)
    system = elastic_linearisation.continuous_system(held_linearisation(model, rig))
    n = 6 + model.num_cables
    assert (system.num_states(), system.num_inputs(), system.num_outputs()) == (
        2 * n, model.num_cables, vibration.output_layout(model.num_cables).size)
    got = vibration.modes(system.A())
    expected = vibration.closed_loop_modes(model, HOME, platform_theta(model), rig.t0, axial_stiffness=EA,
                                           damping=BETA, drum_side_length=DRUM_SIDE, kp=KP, kd=KD)
    np.testing.assert_allclose(got.frequencies, expected.frequencies, rtol=1e-9)
    np.testing.assert_allclose(got.damping_ratios, expected.damping_ratios, rtol=1e-9)


def test_tension_rows_are_the_plants_tension_change(model):
    """C's tension rows (eq. V3) against the elastic plant's own tensions after displacing the
    platform by dp and the motors by dq: first order, to the t / L term of dt/dq = r (k + t / L)
    the linearisation leaves out (t / (k L) ~ 3e-3)."""
    rig = Rig(model, axial_stiffness=EA, damping=BETA)
    _, _, c, _ = held_linearisation(model, rig).state_space()
    rows = vibration.output_layout(model.num_cables).rows
    dp = np.array([2e-5, -1e-5, 3e-5])
    dq = 1e-3 * np.linspace(-1.0, 1.0, model.num_cables)
    rig.x[0:3] += dp
    rig["motor_angles"][:] += dq
    rig.refresh()
    n = 6 + model.num_cables
    x = np.zeros(2 * n)
    x[0:3], x[6:n] = dp, dq
    predicted = c[rows["tensions"]] @ x
    np.testing.assert_allclose(rig["tensions"] - rig.t0, predicted, rtol=5e-3, atol=1e-3 * np.abs(predicted).max())


def test_zero_order_hold_is_drakes(model):
    """vibration.zero_order_hold (eq. V4, Van Loan's exponential) against Drake's
    DiscreteTimeApproximation of the same LinearSystem, at the control period."""
    rig = Rig(model, axial_stiffness=EA, damping=BETA)
    system = elastic_linearisation.continuous_system(held_linearisation(model, rig))
    drake = DiscreteTimeApproximation(system, 5e-4)
    phi, gamma = vibration.zero_order_hold(system.A(), system.B(), 5e-4)
    np.testing.assert_allclose(phi, drake.A(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(gamma, drake.B(), rtol=0, atol=1e-12 * np.abs(drake.B()).max())


def test_sampled_loop_without_delay_tends_to_the_continuous_loop(model):
    """The sampled loop (eq. V5) at a vanishing period with no encoder delay: the PD's two
    holds cost a phase of ~2 h w, so its modes approach the continuous ones linearly in h."""
    rig = Rig(model, axial_stiffness=EA, damping=BETA)
    continuous = vibration.modes(held_linearisation(model, rig).state_space()[0])
    open_loop = held_linearisation(model, rig, kp=0.0, kd=0.0)
    errors = []
    for period in (1e-4, 1e-5):
        system = elastic_linearisation.sampled_system(open_loop, period=period, kp=KP, kd=KD,
                                                      winch_ratios=model.winch_ratios, encoder_delay=0)
        assert system.time_period() == period
        sampled = vibration.sampled_modes(system.A(), period)
        slow = sampled.frequencies < 20.0
        errors.append(np.abs(sampled.damping_ratios[slow][:3] - continuous.damping_ratios[:3]).max())
        np.testing.assert_allclose(sampled.frequencies[slow][:3], continuous.frequencies[:3], rtol=1e-3)
    assert errors[1] < 0.2 * errors[0] and errors[1] < 1e-3, errors
