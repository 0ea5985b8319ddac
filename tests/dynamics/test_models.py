"""The motion registry: every motion by name and by class, every refusal in one line, and a motion added from above."""

import numpy as np
import pytest

import flatarm
from flatarm import evaluate
from flatarm.analysis.sensitivity import perturbed_arm
from flatarm.base.errors import FlatarmError
from flatarm.dynamics.closed_form import ClosedFormMotion
from flatarm.dynamics.gravity import DRIVES, STANDARD_GRAVITY, VerticalMotion, VerticalServoMotion
from flatarm.dynamics.models import (
    DRIVE_MOTIONS,
    MOTION_MODELS,
    MOTIONS,
    make_motion,
    motion_class,
    register_motion,
    unregister_motion,
)
from flatarm.dynamics.ode import OdeMotion
from flatarm.dynamics.servo import PDServoMotion, ServoMotion

FRICTION = {"coulomb_friction": {"torque_nm": 2e-4}}
GAINS = (5.0, 0.05)
T_AFTER = 0.25
#: Times a motion is compared at: inside the motion and past tf (s).
TIMES = np.array([0.0, 0.13, 0.3, 0.59, 0.6, 0.7, 0.85])


def _built_directly(plan, name):
    """Each registered motion built by its own constructor, as the registry should build it (the independent path)."""
    return {"closed-form": lambda: ClosedFormMotion(plan),
            "ode": lambda: OdeMotion(plan, t_after=T_AFTER),
            "servo": lambda: ServoMotion(plan, t_after=T_AFTER),
            "servo-pd": lambda: PDServoMotion(plan, kp=GAINS[0], kd=GAINS[1], t_after=T_AFTER),
            "vertical-torque": lambda: VerticalMotion(plan, g=STANDARD_GRAVITY, drive="torque", t_after=T_AFTER),
            "vertical-servo": lambda: VerticalMotion(plan, g=STANDARD_GRAVITY, drive="servo", t_after=T_AFTER)}[name]()


def _options(name):
    """The options a registered motion needs to exist, beside t_after."""
    return {"servo-pd": {"servo_gains": GAINS},
            "vertical-torque": {"gravity_m_s2": STANDARD_GRAVITY},
            "vertical-servo": {"gravity_m_s2": STANDARD_GRAVITY}}.get(name, {})


def test_the_registry_holds_the_models_each_named_by_its_method():
    """Six of dynamics' own, then the closed loop that flatarm.control registers from the layer above."""
    assert tuple(MOTION_MODELS) == ("closed-form", "ode", "servo", "servo-pd", "vertical-torque", "vertical-servo",
                                    "closed-loop")
    assert all(cls.method == name for name, cls in MOTIONS.items())
    assert set(DRIVE_MOTIONS) == set(DRIVES) and set(DRIVE_MOTIONS.values()) <= set(MOTION_MODELS)


@pytest.mark.parametrize("drive, gravity, torques, gains, method", [
    ("torque", 0.0, None, None, "closed-form"), ("torque", 0.0, FRICTION, None, "ode"),
    ("torque", 9.81, FRICTION, None, "vertical-torque"), ("servo", 0.0, None, GAINS, "servo-pd"),
    ("servo", 9.81, None, None, "vertical-servo")])
def test_a_drive_names_a_model_and_the_arm_picks_its_stand_in(drive, gravity, torques, gains, method):
    """What the command line's --drive and friction flags chose by hand is the rule's (cli/simulate.py)."""
    cls = motion_class(DRIVE_MOTIONS[drive], gravity_m_s2=gravity, joint_torques=torques, servo_gains=gains)
    assert cls is MOTIONS[method]


@pytest.mark.parametrize("name", ["closed-form", "ode", "servo", "servo-pd", "vertical-torque", "vertical-servo"])
def test_each_motion_by_name_and_by_class_is_its_constructor_s(paper, vertical_paper, name):
    """By name, by class and by its own constructor: the same motion, to the last bit."""
    plan = flatarm.plan(vertical_paper if name.startswith("vertical") else paper)
    by_name = make_motion(plan, name, t_after=T_AFTER, **_options(name))
    by_class = make_motion(plan, MOTIONS[name], t_after=T_AFTER, **_options(name))
    direct = _built_directly(plan, name)
    assert type(by_name) is type(by_class) is MOTIONS[name] and by_name.method == name
    for motion in (by_class, direct):
        np.testing.assert_array_equal(motion.q(TIMES), by_name.q(TIMES))
        np.testing.assert_array_equal(motion.dq(TIMES), by_name.dq(TIMES))
        np.testing.assert_array_equal(motion.motor_torque(TIMES), by_name.motor_torque(TIMES))
        assert motion.residual_amplitude == by_name.residual_amplitude


#: What each name becomes under one option alone (the registry's stated rule): its own class, a stand-in, or None
#: (refused).  Written out by hand, not derived from the registry.
RULE = {
    "closed-form": {"arm": "closed-form", "joint_torques": "ode", "gravity_m_s2": "vertical-torque",
                    "servo_gains": None, "t_after": "closed-form"},
    "ode": {"arm": None, "joint_torques": "ode", "gravity_m_s2": "vertical-torque", "servo_gains": None,
            "t_after": "ode"},
    "servo": {"arm": "servo", "joint_torques": None, "gravity_m_s2": "vertical-servo", "servo_gains": "servo-pd",
              "t_after": "servo"},
    "servo-pd": {"arm": "servo-pd", "joint_torques": None, "gravity_m_s2": None, "servo_gains": "servo-pd",
                 "t_after": "servo-pd"},
    "vertical-torque": {"arm": None, "joint_torques": "vertical-torque", "gravity_m_s2": "vertical-torque",
                        "servo_gains": None, "t_after": "vertical-torque"},
    "vertical-servo": {"arm": None, "joint_torques": "vertical-servo", "gravity_m_s2": "vertical-servo",
                       "servo_gains": None, "t_after": "vertical-servo"},
}
#: The motions that take each option themselves, as the refusals must list them (the closed loop, registered by
#: flatarm.control, takes a real arm, joint torques and gravity too).
TAKERS = {"arm": "'closed-form', 'servo', 'servo-pd' or 'closed-loop'", "servo_gains": "'servo-pd'",
          "joint_torques": "'ode', 'vertical-torque', 'vertical-servo' or 'closed-loop'",
          "gravity_m_s2": "'vertical-torque', 'vertical-servo' or 'closed-loop'"}
LABELS = {"arm": "arm", "joint_torques": "joint torques", "gravity_m_s2": "gravity_m_s2", "servo_gains": "servo gains"}


def _samples(paper):
    return {"arm": perturbed_arm(paper.arm, stiffness_error=0.1), "joint_torques": FRICTION,
            "gravity_m_s2": STANDARD_GRAVITY, "servo_gains": GAINS, "t_after": T_AFTER}


@pytest.mark.parametrize("name", list(RULE))
@pytest.mark.parametrize("option", ["arm", "joint_torques", "gravity_m_s2", "servo_gains", "t_after"])
def test_each_option_is_honoured_by_the_stated_rule_or_refused_in_one_line(paper, name, option):
    value = _samples(paper)[option]
    options = {**_options(name), option: value}  # a motion that needs an option has it, beside the one tried
    expected = RULE[name][option]
    if expected is not None:
        assert motion_class(name, **options) is MOTIONS[expected]
        return
    with pytest.raises(FlatarmError) as refusal:
        motion_class(name, **options)
    message = str(refusal.value)
    shown = "<Arm>" if option == "arm" else repr(value)
    assert "\n" not in message and message.startswith(f"{LABELS[option]} = {shown}")
    assert f"motion = {name!r}" in message and f"need motion = {TAKERS[option]}" in message


@pytest.mark.parametrize("name, needed", [("servo-pd", "servo gains"), ("vertical-torque", "gravity_m_s2"),
                                          ("vertical-servo", "gravity_m_s2")])
def test_a_motion_without_what_it_needs_is_refused(paper, name, needed):
    """A horizontal scenario passes gravity_m_s2 = 0: a vertical motion must not assume standard gravity."""
    with pytest.raises(FlatarmError, match=f"^motion = '{name}' needs {needed}"):
        make_motion(flatarm.plan(paper), name, gravity_m_s2=0.0, t_after=T_AFTER)


def test_the_review_s_servo_gains_in_a_vertical_plane_are_refused_not_dropped(vertical_paper):
    """make_motion(plan, 'servo', gravity_m_s2=..., servo_gains=...) used to return a VerticalMotion without gains."""
    with pytest.raises(FlatarmError, match=r"^servo gains = \(5.0, 0.05\) with gravity_m_s2 = 9.80665: motion = "
                                           r"'servo' \(that is 'vertical-servo' with gravity_m_s2\)"):
        make_motion(flatarm.plan(vertical_paper), "servo", gravity_m_s2=STANDARD_GRAVITY, servo_gains=GAINS)


def test_a_class_is_built_as_it_is_and_a_name_through_its_stand_ins(paper):
    """The closed form's name stands the ODE in for joint torques (evaluate's rule for a scenario's friction); the
    class itself refuses them."""
    plan = flatarm.plan(paper)
    motion = make_motion(plan, "closed-form", joint_torques=FRICTION, t_after=T_AFTER)
    np.testing.assert_array_equal(motion.q(TIMES), OdeMotion(plan, joint_torques=FRICTION, t_after=T_AFTER).q(TIMES))
    with pytest.raises(FlatarmError, match=r"^joint torques = .*: motion = ClosedFormMotion cannot honour"):
        make_motion(plan, ClosedFormMotion, joint_torques=FRICTION)
    with pytest.raises(FlatarmError, match=r"^motion = 'euler' must be one of \('closed-form', 'ode'"):
        make_motion(plan, "euler")
    with pytest.raises(FlatarmError, match=r"^motion option 'gains' is not one of"):
        make_motion(plan, "servo", gains=GAINS)


def test_the_servo_name_with_gains_is_the_pd_servo_through_evaluate(paper):
    """evaluate no longer chooses: its motion is make_motion's, the PD servo for gains."""
    ev = evaluate(paper, motion="servo", servo_gains=GAINS, area=False, t_after=T_AFTER)
    assert isinstance(ev.motion, PDServoMotion)
    direct = PDServoMotion(flatarm.plan(paper), kp=GAINS[0], kd=GAINS[1], t_after=T_AFTER)
    assert ev.summary()["residual_amplitude_rad"] == direct.residual_amplitude


def test_a_vertical_scenario_evaluates_the_vertical_stand_ins(vertical_paper):
    plan = flatarm.plan(vertical_paper)
    torque = evaluate(vertical_paper, area=False, plan=plan)
    servo = evaluate(vertical_paper, motion="servo", area=False, plan=plan)
    assert type(torque.motion) is VerticalMotion and type(servo.motion) is VerticalServoMotion
    inside = TIMES[plan.tf >= TIMES]
    direct = VerticalMotion(plan, g=STANDARD_GRAVITY, drive="servo")
    np.testing.assert_array_equal(servo.motion.q(inside), direct.q(inside))


class SpringErrorMotion(ClosedFormMotion):
    """The plan's torques on an arm whose springs are off by a relative error: a motion with an option of its own."""

    method = "spring-error"
    options = frozenset({"spring_error", "t_after"})

    @classmethod
    def from_options(cls, plan, *, spring_error: float = 0.0, t_after: float = 0.0):
        return cls(plan, perturbed_arm(plan.arm, stiffness_error=spring_error))


@pytest.fixture
def spring_error_registered():
    register_motion("spring-error", SpringErrorMotion, new_options={"spring_error": "relative error of the springs"},
                    stand_ins={"joint_torques": "ode"})
    yield
    unregister_motion("spring-error")
    from flatarm.dynamics.base import MOTION_OPTIONS

    MOTION_OPTIONS.pop("spring_error")


#: The plain plan's residual after a 10 % spring error, closed form on the perturbed arm (rad): what the registered
#: motion must reproduce exactly, and well above the nominal arm's (the plan ends at rest there).
SPRING_ERROR = 0.1


def test_a_registered_motion_works_through_make_motion_and_evaluate(paper, spring_error_registered):
    names = MOTION_MODELS  # imported before the registration: a live view, not a stale tuple
    assert "spring-error" in names and names[-1] == "spring-error"
    plan = flatarm.plan(paper)
    real = ClosedFormMotion(plan, perturbed_arm(paper.arm, stiffness_error=SPRING_ERROR))
    motion = make_motion(plan, "spring-error", spring_error=SPRING_ERROR)
    np.testing.assert_array_equal(motion.q(TIMES), real.q(TIMES))
    summary = evaluate(paper, motion="spring-error", motion_options={"spring_error": SPRING_ERROR}, area=False,
                       plan=plan).summary()
    nominal = evaluate(paper, area=False, plan=plan).summary()
    assert summary["residual_amplitude_rad"] == real.residual_amplitude > 100 * nominal["residual_amplitude_rad"]
    assert type(make_motion(plan, "spring-error", joint_torques=FRICTION)) is OdeMotion  # its own stand-in
    with pytest.raises(FlatarmError, match=r"^servo gains = .*: motion = 'spring-error' cannot honour servo gains"):
        evaluate(paper, motion="spring-error", servo_gains=GAINS, area=False, plan=plan)
    with pytest.raises(FlatarmError, match=r"^motion_options = .*'t_after' is an argument of evaluate"):
        evaluate(paper, motion="spring-error", motion_options={"t_after": 1.0}, area=False, plan=plan)


def test_bad_registrations_are_refused_in_one_line():
    class Unnamed(ClosedFormMotion):
        """A class whose method is not its name."""

    class Greedy(ClosedFormMotion):
        """A class taking an option nobody described."""

        method = "greedy"
        options = frozenset({"wishes"})

    with pytest.raises(FlatarmError, match=r"^motion 'unnamed': its class's method is 'closed-form'"):
        register_motion("unnamed", Unnamed)
    with pytest.raises(FlatarmError, match=r"^motion 'greedy': options \['wishes'\]"):
        register_motion("greedy", Greedy)
    with pytest.raises(FlatarmError, match=r"^motion 'ode' is already registered"):
        register_motion("ode", SpringErrorMotion)
    with pytest.raises(FlatarmError, match=r"^motion 'ode' is built in"):
        unregister_motion("ode")
    assert "greedy" not in MOTION_MODELS and "unnamed" not in MOTION_MODELS
