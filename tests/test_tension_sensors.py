"""Tests of the cable-tension sensors (`cdpr_drake.truth.tension_sensors`) and the plant's
``drum_tensions`` / ``measured_tensions`` outputs: ideal by default, seeded noise reproducible and
of the stated statistics, bias and quantisation as specified, and the drum-side reading.
"""

import math

import numpy as np
import pytest

from cdpr_drake import _kernels
from cdpr_drake.truth.cables import DrawingPointFriction
from cdpr_drake.model import cogiro
from cdpr_drake.systems.plant import CdprPlant
from cdpr_drake.truth.tension_sensors import TensionSensors, measure

M = 8
POSE = np.array([0.4, -0.3, 1.6, 0.02, -0.01, 0.03])


@pytest.fixture(scope="module")
def model():
    return cogiro()


def stepped_plant(model, *, steps=20, **options):
    """A discrete rigid plant held by R t0 (+5 %, so that it moves), stepped ``steps`` times:
    its context's outputs."""
    plant = CdprPlant(model, initial_pose=POSE, **options)
    context = plant.CreateDefaultContext()
    t0 = plant.GetOutputPort("tensions").Eval(context).copy()
    plant.GetInputPort("motor_torque").FixValue(context, 1.05 * model.winch_ratios * t0)
    plant.GetInputPort("friction").FixValue(context, np.zeros(2 * M))
    out = []
    for k in range(steps):
        context.SetTime(k * plant.time_step)
        update = plant.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(update)
        context.SetTime((k + 1) * plant.time_step)
        out.append({name: plant.GetOutputPort(name).Eval(context).copy()
                    for name in ("tensions", "drum_tensions", "measured_tensions")})
    return out


def test_default_sensors_read_the_platform_tensions_exactly(model):
    for sample in stepped_plant(model):
        np.testing.assert_array_equal(sample["measured_tensions"], sample["tensions"])
        np.testing.assert_array_equal(sample["drum_tensions"], sample["tensions"])   # no capstan


def test_bias_and_quantisation_as_specified(model):
    bias = np.linspace(-20.0, 15.0, M)
    quantum = 2.5
    biased = stepped_plant(model, tension_sensors=TensionSensors(bias=list(bias)))
    for sample in biased:
        np.testing.assert_allclose(sample["measured_tensions"], sample["tensions"] + bias, rtol=0, atol=1e-12)
    rounded = stepped_plant(model, tension_sensors=TensionSensors(bias=list(bias), resolution=quantum))
    for sample in rounded:
        reading = sample["measured_tensions"]
        np.testing.assert_allclose(reading / quantum, np.round(reading / quantum), rtol=0, atol=1e-9)
        assert np.all(np.abs(reading - (sample["tensions"] + bias)) <= 0.5 * quantum + 1e-9)
        # round to nearest: the reading is the multiple of the quantum nearest the value
        np.testing.assert_allclose(reading, quantum * np.floor((sample["tensions"] + bias) / quantum + 0.5))


def test_seeded_noise_is_reproducible_and_depends_on_seed_sample_and_cable(model):
    sensors = TensionSensors(noise_std=3.0, seed=42)
    first = stepped_plant(model, tension_sensors=sensors)
    again = stepped_plant(model, tension_sensors=sensors)
    other = stepped_plant(model, tension_sensors=TensionSensors(noise_std=3.0, seed=43))
    noise = np.array([s["measured_tensions"] - s["tensions"] for s in first])
    np.testing.assert_array_equal(noise, [s["measured_tensions"] - s["tensions"] for s in again])
    assert not np.allclose(noise, [s["measured_tensions"] - s["tensions"] for s in other])
    assert len(np.unique(np.round(noise, 12))) == noise.size      # every sample and cable differs
    # the reading of a sample is a function of (seed, sample, cable) alone
    t = first[4]["tensions"]
    np.testing.assert_array_equal(measure(sensors, t, t, 5), first[4]["measured_tensions"])


def test_noise_has_the_stated_statistics():
    """200 000 draws of the counter-based generator: mean 0 and std 1 to their sampling error
    (3 sigma), the fractions within 1 and 2 sigma those of a normal law, lag-1 correlation ~ 0."""
    n = np.array([_kernels.standard_normal(7, k, i) for k in range(25_000) for i in range(M)])
    size = n.size
    assert abs(n.mean()) < 3 / math.sqrt(size)
    assert abs(n.std() - 1.0) < 3 * math.sqrt(0.5 / size)
    for k, expected in ((1.0, math.erf(1 / math.sqrt(2))), (2.0, math.erf(2 / math.sqrt(2)))):
        fraction = np.mean(np.abs(n) < k)
        assert abs(fraction - expected) < 3 * math.sqrt(expected * (1 - expected) / size)
    assert abs(np.corrcoef(n[:-1], n[1:])[0, 1]) < 3 / math.sqrt(size)


def test_drum_sensors_read_the_capstan_side(model):
    friction = DrawingPointFriction(coefficient=0.3)
    samples = stepped_plant(model, drawing_point_friction=friction, tension_sensors=TensionSensors(at="drum"))
    moving = samples[-1]
    assert not np.allclose(moving["drum_tensions"], moving["tensions"])   # the winches turn
    for sample in samples:
        np.testing.assert_array_equal(sample["measured_tensions"], sample["drum_tensions"])


@pytest.mark.parametrize("field, value, message", [
    ("at", "winch", "tension_sensors.at: 'winch' given; one of platform, drum"),
    ("noise_std", -1.0, "tension_sensors.noise_std: -1.0 given"),
    ("resolution", float("nan"), "tension_sensors.resolution: nan given"),
    ("seed", -3, r"tension_sensors.seed: -3 given; an integer in \[0, 2\*\*53\)"),
    ("bias", [1.0, 2.0], r"tension_sensors.bias: \[1.0, 2.0\] given; one finite value or 8"),
])
def test_bad_sensor_fields_are_refused_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        TensionSensors(**{field: value}).vector(M)
