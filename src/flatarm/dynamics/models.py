"""One registry of motion models, and :func:`make_motion`, the only place that chooses one.

In the manner of scipy's ``solve_ivp(method=...)``: :data:`MOTIONS` maps a
name to a Motion class (the contract of :mod:`flatarm.dynamics.base`), and
``make_motion(plan, model, **options)`` takes a name or a class.  Each class
declares the options of :data:`flatarm.dynamics.base.MOTION_OPTIONS` it
honours (``options``) and those it needs (``required_options``).

The rule, in full:

1. ``model`` is a name of :data:`MOTIONS` (None: :data:`DEFAULT_MOTION`) or a
   Motion class.  A class is built as it is, with no stand-in.
2. An option asks for something unless it is neutral (None, 0, empty).
3. A name is a model family.  When its class does not take an option that
   asks, the name's stand-in for that option, if it has one, takes its place
   with the same options; options are resolved in the order of
   ``MOTION_OPTIONS`` (the world first), and stand-ins chain.  The built-in
   stand-ins: with nonlinear joint torques ``closed-form`` is ``ode`` (the
   closed form is the linear model); in a vertical plane
   (``gravity_m_s2 > 0``) ``closed-form`` and ``ode`` are ``vertical-torque``
   and ``servo`` is ``vertical-servo`` (the general chain of
   :mod:`flatarm.dynamics.gravity`); with finite ``servo_gains`` ``servo`` is
   ``servo-pd``.
4. An option that asks and that the class reached cannot take is refused, in
   one line naming the option, its value, what led there and the motions
   that take it; so is a missing required option.  It is never dropped.
5. The class is built by ``cls.from_options(plan, **taken)``, ``taken`` the
   options given that it takes; neutral options it does not take ask for
   nothing and are left out.

A higher layer adds a motion with :func:`register_motion` (the closed-loop
motion of :mod:`flatarm.control`: ``register_motion("closed-loop",
ClosedLoopMotion)``), so dynamics imports nothing above it; the name then
works in ``evaluate(motion=...)``, studies and the command line.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..base.errors import FlatarmError
from ..planning.plans import Plan
from .base import MOTION_OPTIONS, Motion
from .closed_form import ClosedFormMotion
from .gravity import VerticalMotion, VerticalServoMotion
from .ode import OdeMotion
from .servo import PDServoMotion, ServoMotion

#: Motion classes by name (registration order); a name is also each class's ``method``.
MOTIONS: dict[str, type] = {"closed-form": ClosedFormMotion, "ode": OdeMotion, "servo": ServoMotion,
                            "servo-pd": PDServoMotion, "vertical-torque": VerticalMotion,
                            "vertical-servo": VerticalServoMotion}
#: Per name, the registered name that stands in for it when an option it cannot take is given (rule 3).
STAND_INS: dict[str, dict[str, str]] = {
    "closed-form": {"joint_torques": "ode", "gravity_m_s2": "vertical-torque"},
    "ode": {"gravity_m_s2": "vertical-torque"},
    "servo": {"gravity_m_s2": "vertical-servo", "servo_gains": "servo-pd"},
}


class _RegisteredNames(Sequence):
    """The names of :data:`MOTIONS`, live: read as a tuple (``in``, iteration, indexing, its repr), never stale after
    :func:`register_motion`, wherever it was imported."""

    def __getitem__(self, index):
        return tuple(MOTIONS)[index]

    def __len__(self) -> int:
        return len(MOTIONS)

    def __eq__(self, other) -> bool:
        return tuple(self) == (tuple(other) if isinstance(other, Sequence) and not isinstance(other, str) else other)

    __hash__ = None

    def __repr__(self) -> str:
        return repr(tuple(MOTIONS))


#: The registered names, as ``evaluate(..., motion=...)``, studies and ``--motion`` take them (a live tuple).
MOTION_MODELS = _RegisteredNames()
#: The model of ``make_motion(plan)`` and ``evaluate(scenario)``.
DEFAULT_MOTION = "closed-form"
#: The model each drive names (``--drive``, a scenario's drive): the rule's stand-ins then add what the arm has
#: (the ODE for joint torques, the vertical plane's chain for gravity, the PD loop for servo gains).
DRIVE_MOTIONS = {"torque": DEFAULT_MOTION, "servo": "servo"}
#: How an option is called in messages (the others by their keyword).
_LABELS = {"joint_torques": "joint torques", "servo_gains": "servo gains"}


def _label(option: str) -> str:
    return _LABELS.get(option, option)


def _asks(value) -> bool:
    """Whether an option's value asks for something (rule 2): not None, 0 or empty."""
    if value is None:
        return False
    if isinstance(value, np.ndarray):
        return value.size > 0
    if isinstance(value, (dict, list, tuple, set, frozenset)):
        return len(value) > 0
    if isinstance(value, (int, float, np.number)):
        return value != 0  # NaN asks (and is refused by the motion that takes it)
    return True


def _shown(value) -> str:
    """An option's value for a one-line message."""
    if isinstance(value, np.ndarray):
        value = tuple(value.tolist())
    elif isinstance(value, list):
        value = tuple(value)
    text = repr(value)
    return text if len(text) <= 120 else f"<{type(value).__name__}>"


def _or(names) -> str:
    quoted = [repr(n) for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def _name_of(cls) -> str:
    """The registered name of a class, else its class name."""
    return next((name for name, known in MOTIONS.items() if known is cls), cls.__name__)


def _walk(model, options: dict) -> tuple[type, str, list[str], tuple | None]:
    """Rules 1-4 for ``model`` and ``options``: the class reached, its name, the options whose stand-ins led there,
    and what stops it (None, ``("refused", option)`` or ``("required", option)``)."""
    if isinstance(model, type):
        cls, name, stand_ins = model, _name_of(model), {}
    else:
        model = DEFAULT_MOTION if model is None else model
        if not isinstance(model, str) or model not in MOTIONS:
            raise FlatarmError(f"motion = {model!r} must be one of {MOTION_MODELS} or a Motion class")
        cls, name, stand_ins = MOTIONS[model], model, STAND_INS
    asked = [o for o in MOTION_OPTIONS if o in options and _asks(options[o])]
    via: list[str] = []
    while missing := [o for o in asked if o not in cls.options]:
        stand = next((o for o in missing if o in stand_ins.get(name, {})), None)
        if stand is None or stand in via:  # no stand-in, or one already taken (a loop of stand-ins)
            return cls, name, via, ("refused", missing[0])
        name = stand_ins[name][stand]
        cls = MOTIONS[name]
        via.append(stand)
    required = [o for o in sorted(cls.required_options) if not _asks(options.get(o))]
    return cls, name, via, ("required", required[0]) if required else None


def _resolve(model, options: dict) -> type:
    """The class rules 1-4 reach for ``model`` and ``options``, or the one-line refusal."""
    cls, name, via, problem = _walk(model, options)
    if problem is None:
        return cls
    kind, option = problem
    if kind == "refused":
        raise FlatarmError(_refusal(model, name, option, options, via))
    given = f" (given {_shown(options[option])})" if option in options else ""
    raise FlatarmError(f"motion = {name!r} needs {_label(option)}{given}: {MOTION_OPTIONS[option]}")


def _refusal(model, name: str, option: str, options: dict, via: list[str]) -> str:
    """The one-line refusal of ``option`` by the class ``name`` reached from ``model`` through the stand-ins ``via``."""
    label, asked = _label(option), {o: v for o, v in options.items() if _asks(v)}
    head = f"{label} = {_shown(options[option])}" + "".join(f" with {_label(o)} = {_shown(options[o])}" for o in via)
    requested = model if isinstance(model, str) else getattr(model, "__name__", repr(model))
    what = f"motion = {requested!r}" if isinstance(model, str) else f"motion = {requested}"
    if via:
        what += f" (that is {name!r} with {', '.join(_label(o) for o in via)})"
    alone = [n for n, cls in MOTIONS.items() if option in cls.options]
    if not alone:
        return f"{head}: {what} cannot honour {label}; no registered motion takes {label}"
    tail = f"{label} need motion = {_or(alone)}"
    others = [_label(o) for o in asked if o != option]
    if others and not any(_resolves(n, asked) for n in alone):
        tail += f" (not with {', '.join(others)}: no registered motion takes them together)"
    return f"{head}: {what} cannot honour {label}; {tail}"


def _resolves(name: str, options: dict) -> bool:
    return _walk(name, options)[3] is None


def motion_class(model=DEFAULT_MOTION, **options) -> type:
    """The Motion class :func:`make_motion` builds for ``model`` and ``options``, or a one-line refusal.

    What a study checks before it runs a point (the options it knows, such as
    the scenario's gravity and joint torques).
    """
    unknown = sorted(set(options) - set(MOTION_OPTIONS))
    if unknown:
        raise FlatarmError(f"motion option {unknown[0]!r} is not one of {tuple(MOTION_OPTIONS)}")
    return _resolve(model, options)


def make_motion(plan: Plan, model=DEFAULT_MOTION, **options) -> Motion:
    """The plan's motion under ``model``, a name of :data:`MOTIONS` or a Motion class, with ``options``.

    The rule that picks the class is the module's (a name's stand-ins, then
    the class's options); an option the motion cannot honour is refused in one
    line, never dropped.

    Parameters
    ----------
    plan : Plan
    model : str or type, optional
        ``'closed-form'`` (the default: the exact linear model, torque-driven),
        ``'ode'`` (the ODE, with nonlinear joint torques), ``'servo'`` (the
        motors follow the plan exactly, :class:`flatarm.dynamics.servo.ServoMotion`),
        ``'servo-pd'`` (finite PD gains), ``'vertical-torque'`` or
        ``'vertical-servo'`` (the general chain in a vertical plane), any name
        :func:`register_motion` added, or a Motion class.
    **options
        Those of :data:`flatarm.dynamics.base.MOTION_OPTIONS`: ``arm`` (the arm
        that really moves), ``joint_torques`` (``{name: {parameter: value}}`` of
        :data:`flatarm.dynamics.joint_torques.JOINT_TORQUES`), ``gravity_m_s2``
        (above 0: a vertical plane, m/s^2), ``servo_gains`` (``(kp, kd)``, N m/rad
        and N m s/rad, one or one per motor), ``t_after`` (s past tf).

    Returns
    -------
    Motion

    Examples
    --------
    Coulomb friction of 1e-4 N m in the passive joint leaves it off its rest angle at tf:

    >>> from flatarm import load_preset, plan
    >>> s = load_preset("paper")
    >>> motion = make_motion(plan(s), "ode", joint_torques={"coulomb_friction": {"torque_nm": 1e-4}})
    >>> q = motion.q([s.tf])[0]
    >>> bool(abs(q[2]) > 1e-3), round(float(q[0]), 3)
    (True, 3.142)

    Finite servo gains make the servo drive a PD loop; a vertical plane cannot take them:

    >>> make_motion(plan(s), "servo", servo_gains=(5.0, 0.05)).method
    'servo-pd'
    >>> make_motion(plan(s), "servo", servo_gains=(5.0, 0.05), gravity_m_s2=9.81)
    Traceback (most recent call last):
    ...
    flatarm.base.errors.FlatarmError: servo gains = (5.0, 0.05) with gravity_m_s2 = 9.81: ...
    """
    cls = motion_class(model, **options)
    return cls.from_options(plan, **{o: v for o, v in options.items() if o in cls.options})


def register_motion(name: str, cls: type, *, stand_ins: dict | None = None, new_options: dict | None = None,
                    replace: bool = False) -> None:
    """Add a motion class to :data:`MOTIONS` under ``name``, for a layer above dynamics.

    Parameters
    ----------
    name : str
        Its name in ``make_motion``, ``evaluate(motion=...)``, studies and
        ``--motion``; the class's ``method`` must be it.
    cls : type
        A class following the contract of :mod:`flatarm.dynamics.base`:
        ``from_options(plan, **options)``, ``state``, ``options`` and
        ``required_options`` (names of ``MOTION_OPTIONS``).
    stand_ins : dict, optional
        ``{option: registered name}``: what stands in for ``name`` when an
        option it cannot take is given (rule 3).
    new_options : dict, optional
        ``{option: description}`` of options no motion had, added to
        ``MOTION_OPTIONS`` (a controller's settings, say).
    replace : bool
        Allow another class under a name already taken.

    Examples
    --------
    >>> from flatarm.dynamics.closed_form import ClosedFormMotion
    >>> class Exact(ClosedFormMotion):
    ...     '''The closed form under another name.'''
    ...     method = "exact"
    >>> register_motion("exact", Exact)
    >>> "exact" in MOTION_MODELS
    True
    >>> unregister_motion("exact")
    """
    for option, description in (new_options or {}).items():
        if option in MOTION_OPTIONS and MOTION_OPTIONS[option] != description:
            raise FlatarmError(f"new option {option!r} is already a motion option: {MOTION_OPTIONS[option]}")
    if name in MOTIONS and MOTIONS[name] is not cls and not replace:
        raise FlatarmError(f"motion {name!r} is already registered ({MOTIONS[name].__name__}): pass replace=True")
    known = set(MOTION_OPTIONS) | set(new_options or {})
    _check_class(name, cls, known)
    for option, target in (stand_ins or {}).items():
        if option not in known or target not in MOTIONS or option not in MOTIONS[target].options:
            raise FlatarmError(f"stand-in {option!r} -> {target!r} of motion {name!r} must name an option and a "
                               f"registered motion that takes it (one of {MOTION_MODELS})")
    MOTION_OPTIONS.update(new_options or {})
    MOTIONS[name] = cls
    if stand_ins:
        STAND_INS[name] = dict(stand_ins)


def unregister_motion(name: str) -> None:
    """Remove a motion :func:`register_motion` added (its stand-ins too); the built-in ones stay."""
    if name in _BUILT_IN:
        raise FlatarmError(f"motion {name!r} is built in; only a registered one can be removed")
    if name not in MOTIONS:
        raise FlatarmError(f"motion {name!r} is not registered (one of {MOTION_MODELS})")
    if any(name in targets.values() for targets in STAND_INS.values()):
        raise FlatarmError(f"motion {name!r} stands in for another; remove that one first")
    del MOTIONS[name]
    STAND_INS.pop(name, None)


def _check_class(name: str, cls, known: set) -> None:
    """Refuse a class that does not follow the contract, in one line."""
    if not isinstance(name, str) or not name:
        raise FlatarmError(f"motion name = {name!r} must be a non-empty string")
    missing = [a for a in ("from_options", "state", "options", "required_options") if not hasattr(cls, a)]
    if not isinstance(cls, type) or missing:
        raise FlatarmError(f"motion {name!r}: {cls!r} must be a class with {missing or 'from_options, state, options'}"
                           " (flatarm.dynamics.base.MotionMethods gives the defaults)")
    if getattr(cls, "method", None) != name:
        raise FlatarmError(f"motion {name!r}: its class's method is {getattr(cls, 'method', None)!r}, not its name")
    unknown = sorted(set(cls.options) - known)
    if unknown or not set(cls.required_options) <= set(cls.options):
        raise FlatarmError(f"motion {name!r}: options {sorted(cls.options)} (required {sorted(cls.required_options)}) "
                           f"must be among {sorted(known)} (new ones through new_options)")


_BUILT_IN = frozenset(MOTIONS)
for _name, _cls in MOTIONS.items():
    _check_class(_name, _cls, set(MOTION_OPTIONS))

__all__ = ["DEFAULT_MOTION", "DRIVE_MOTIONS", "MOTIONS", "MOTION_MODELS", "STAND_INS", "make_motion", "motion_class",
           "register_motion", "unregister_motion"]
