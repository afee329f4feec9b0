"""The payload (Section V-B's 110 kg pallet), its smooth pick and drop, and PayloadSchedule."""

import numpy as np
import pytest

from cdpr_drake.dynamics import body_parameters
from cdpr_drake.payload import Payload, PayloadSchedule, pallet
from cdpr_drake.systems.payload_schedule import PayloadSchedule as PayloadScheduleSystem

PALLET = pallet()
SCHEDULE = PayloadSchedule()  # the paper's task: pick at 19 s, drop at 40 s, 1 s each


def test_default_pallet_of_the_paper():
    assert PALLET.mass == 110.0
    np.testing.assert_array_equal(PALLET.com, [0.0, 0.0, -0.30])
    m = 110.0
    np.testing.assert_allclose(np.diag(PALLET.inertia_at_com),
                               [m / 12 * (0.8**2 + 0.3**2), m / 12 * (1.2**2 + 0.3**2),
                                m / 12 * (1.2**2 + 0.8**2)])
    np.testing.assert_array_equal(PALLET.body_parameters(),
                                  body_parameters(m, PALLET.com, PALLET.inertia_at_com))
    assert (SCHEDULE.pick_time, SCHEDULE.drop_time, SCHEDULE.transition) == (19.0, 40.0, 1.0)


def test_body_parameters_are_a_copy():
    theta = PALLET.body_parameters()
    theta[0] = 0.0
    assert PALLET.body_parameters()[0] == 110.0


def test_schedule_carries_nothing_then_the_pallet_then_nothing():
    full = PALLET.body_parameters()
    for t in (-10.0, 0.0, 18.0, 19.0):
        np.testing.assert_array_equal(SCHEDULE.parameters(t), 0.0)
    for t in (20.0, 25.0, 40.0):
        np.testing.assert_array_equal(SCHEDULE.parameters(t), full)
    for t in (41.0, 50.0, 1e6):
        np.testing.assert_array_equal(SCHEDULE.parameters(t), 0.0)


def test_transitions_are_smooth_and_the_mass_monotone():
    h = 1e-5
    for t0, sign in ((19.0, 1.0), (40.0, -1.0)):
        times = np.linspace(t0 - 0.2, t0 + 1.2, 1401)
        fractions = np.array([SCHEDULE.fraction(t) for t in times])
        masses = np.array([SCHEDULE.parameters(t)[0] for t in times])
        assert np.all(sign * np.diff(masses) >= 0)
        assert np.all((fractions >= 0) & (fractions <= 1))
        np.testing.assert_allclose(masses, fractions * 110.0)
        # C^1: one-sided differences agree at every sample, the ends of the lift included.
        for t in np.concatenate((times[::50], [t0, t0 + 1.0])):
            left = (SCHEDULE.fraction(t) - SCHEDULE.fraction(t - h)) / h
            right = (SCHEDULE.fraction(t + h) - SCHEDULE.fraction(t)) / h
            assert left == pytest.approx(right, abs=1e-3)
    # Halfway through the lift, half the pallet is carried (the smoothstep is symmetric).
    assert SCHEDULE.fraction(19.5) == pytest.approx(0.5)
    assert SCHEDULE.fraction(40.5) == pytest.approx(0.5)


def test_scaled_parameters_are_those_of_a_scaled_pallet():
    # theta is linear in m for a fixed COM and I_G / m: a part of the pallet is a lighter pallet.
    fraction = SCHEDULE.fraction(19.3)
    lighter = pallet(mass=110.0 * fraction)
    np.testing.assert_allclose(SCHEDULE.parameters(19.3), lighter.body_parameters(), atol=1e-12)


def test_empty_schedule_carries_nothing():
    empty = PayloadSchedule.empty()
    assert empty.payload is None
    for t in (0.0, 19.5, 30.0, 40.5, 60.0):
        assert empty.fraction(t) == 0.0
        np.testing.assert_array_equal(empty.parameters(t), np.zeros(10))


def test_never_dropped_payload():
    kept = PayloadSchedule(PALLET, pick_time=5.0, drop_time=np.inf, transition=2.0)
    assert kept.fraction(4.0) == 0.0 and kept.fraction(1e9) == 1.0


def test_options_are_keyword_only():
    with pytest.raises(TypeError):
        PayloadSchedule(PALLET, 19.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(mass=-1.0), r"mass: -1.0 given; a mass >= 0 required"),
    (dict(mass=np.nan), r"mass: .*non-finite"),
    (dict(com=[0.0, 0.0]), r"com: shape \(2,\) given; \(3,\) required"),
    (dict(inertia_at_com=[[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
     r"inertia_at_com: .*symmetric positive semi-definite"),
    (dict(inertia_at_com=np.diag([1.0, -1.0, 1.0])), r"inertia_at_com: .*semi-definite"),
    (dict(inertia_at_com=np.eye(2)), r"inertia_at_com: shape \(2, 2\) given"),
    (dict(mass="heavy"), r"mass: 'heavy' is not numeric"),
])
def test_invalid_payload_is_rejected(kwargs, match):
    args = dict(mass=10.0, com=np.zeros(3), inertia_at_com=np.eye(3))
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Payload(**args)


def test_invalid_pallet_is_rejected():
    with pytest.raises(ValueError, match=r"size: \[1.0, -1.0, 1.0\] given; box dimensions >= 0"):
        pallet(size=(1.0, -1.0, 1.0))


@pytest.mark.parametrize("kwargs, match", [
    (dict(transition=0.0), r"transition: 0.0 given; a finite duration > 0"),
    (dict(transition=-1.0), r"transition: -1.0 given"),
    (dict(drop_time=19.5), r"drop_time: 19.5 given; drop_time > pick_time \+ transition = 20.0"),
    (dict(drop_time=20.0), r"drop_time: 20.0 given"),
    (dict(pick_time=np.nan), r"pick_time: nan given; a finite time"),
    (dict(pick_time="soon"), r"pick_time/drop_time/transition: 'soon'"),
    (dict(payload="pallet"), r"payload: str given; a Payload or None required"),
])
def test_invalid_schedule_is_rejected(kwargs, match):
    args = dict(payload=PALLET)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        PayloadSchedule(args.pop("payload"), **args)


def test_invalid_time_is_rejected():
    with pytest.raises(ValueError, match=r"t: nan given; a finite time required"):
        SCHEDULE.parameters(np.nan)


def _schedules():
    from cdpr_drake.payload import SuddenDrop
    return {
        "paper": SCHEDULE,
        "never dropped": PayloadSchedule(PALLET, pick_time=5.0, drop_time=np.inf, transition=2.0),
        "empty": PayloadSchedule.empty(),
        # the fall overlaps the lift: a product of two moving quintics (degree 10)
        "fall during the lift": SuddenDrop(PALLET, fall_time=19.4, fall_duration=0.3),
        "fall while carried": SuddenDrop(PALLET, fall_time=30.0, fall_duration=1e-3),
    }


@pytest.mark.parametrize("name", list(_schedules()))
def test_parameters_trajectory_is_the_schedule(name):
    schedule = _schedules()[name]
    trajectory = schedule.parameters_trajectory()
    times = np.concatenate((np.linspace(-5.0, 70.0, 30001), [19.0, 19.4, 19.7, 20.0, 40.0, 41.0]))
    expected = np.array([schedule.parameters(t) for t in times])
    got = np.array([trajectory.value(t)[:, 0] for t in times])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * 110.0)
    if name == "fall during the lift":          # the product: both ramps matter there
        assert 0.0 < schedule.fraction(19.5) < SCHEDULE.fraction(19.5)
        assert schedule.fraction(19.8) == 0.0


# --- PayloadSchedule (the system) -------------------------------------------------------------

def test_system_output_equals_the_schedule():
    system = PayloadScheduleSystem(SCHEDULE)
    assert system.get_name() == "payload_schedule"
    assert system.num_input_ports() == 0
    context = system.CreateDefaultContext()
    port = system.GetOutputPort("payload")
    for t in (0.0, 19.0, 19.25, 19.7, 30.0, 40.4, 41.0, 55.0):
        context.SetTime(t)
        # a polynomial evaluated by Drake instead of the smoothstep's Horner form: rounding
        np.testing.assert_allclose(port.Eval(context), SCHEDULE.parameters(t), rtol=1e-13, atol=1e-12)
    context.SetTime(30.0)
    np.testing.assert_array_equal(port.Eval(context), PALLET.body_parameters())


def test_system_rejects_other_schedules():
    with pytest.raises(ValueError, match=r"schedule: Payload given; a "
                                         r"cdpr_drake.payload.PayloadSchedule required"):
        PayloadScheduleSystem(PALLET)
    assert PayloadScheduleSystem(PayloadSchedule.empty()).schedule.payload is None
