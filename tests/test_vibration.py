"""The closed-loop vibration modes (`cdpr_drake.vibration`) against the elastic plant's own step.

Independent reference: the elastic plant's compiled step (`cables.elastic_step_into`, the
`test_cables.Rig`) with each motor held by a joint PD computed from the state at every plant
step, started along the linearised mode's shape; the platform's z is then a damped sinusoid
whose frequency (zero crossings) and damping ratio (logarithmic decrement of its peaks) are
compared with the eigenvalue's.
"""

import numpy as np
import pytest

from cdpr_drake import dynamics, vibration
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
