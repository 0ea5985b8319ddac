"""One registry of the quantities a user names: one spelling each, its unit, range, keys and flags.

Every place a quantity appears (the scenario TOML, a CLI option, a study
dimension, a JSON or NetCDF key) is spelled from its :class:`Quantity`
here, so that a quantity has one name everywhere: ``stiffness`` is
``--stiffness`` on the command line, the study dimension ``stiffness``, the
key ``stiffness_nm_per_rad`` in TOML and JSON.  The names of earlier
versions stay accepted as aliases (``k3``, ``--k3``, ``T``, ``--period``,
``zeta``, ``c3``), and summaries still write the old JSON keys beside the
new ones (:func:`with_legacy_keys`), so scripts written for them keep working.

Examples
--------
>>> canonical_study_name("k3")
'stiffness'
>>> QUANTITIES["stiffness"].json_key
'stiffness_nm_per_rad'
>>> QUANTITIES["natural_period"].cli_flags
('--natural-period', '--period')
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError
from .control_settings import COUNTS_RANGE, MAX_DELAY_SAMPLES, RATE_RANGE_HZ

#: Stiffness (N m/rad) and damping (N m s/rad) that a float computation of the arm can carry.
SPRING_RANGE = (1e-100, 1e100)
#: Valid damping ratio: an underdamped spring, [0, 1).
DAMPING_RATIO_RANGE = (0.0, 1.0)
#: Motion times, in natural periods, that flatarm plans: below, the passive joints would swing about
#: (T / tf)^2 times the move (1e6 at the bound) and the closed form loses accuracy; above, the spring is
#: so stiff that the arm is rigid for all purposes and the time scales no longer fit one float.
TIME_SCALE_RANGE = (1e-3, 1e5)
#: Damping models of a plan: exact flatness of the damped chain, or the paper's Taylor expansion, eq. (14)-(17).
DAMPING_MODELS = ("exact", "paper")
#: Standard gravity (m/s²): a vertical plane's gravity unless its scenario file says otherwise.
STANDARD_GRAVITY_M_S2 = 9.80665
#: Gravity of a vertical plane (m/s²): (0, 10 g], which holds every planet's surface (Jupiter: 2.5 g).  Beyond,
#: the open-loop gravity-compensated motion, whose rounding errors grow at a rate rising as sqrt(g), is no longer
#: resolved: the paper's balanced arm's independent Lagrangian check ends 4e-9 rad from the target at 10 g,
#: 8e-7 rad at 20 g, 2e-3 rad at 50 g, and at 1e6 m/s² the integration runs for minutes.
GRAVITY_RANGE = (0.0, 98.0665)  # 10 g


def check_gravity(name: str, g, error=None) -> float:
    """``g`` (m/s²) as a float if it lies in :data:`GRAVITY_RANGE` (low end open), else ``error`` (default
    :class:`flatarm.base.errors.FlatarmError`) naming ``name``, the value and the range."""
    low, high = GRAVITY_RANGE
    if not (isinstance(g, (int, float)) and not isinstance(g, bool) and low < g <= high):
        raise (error or FlatarmError)(f"{name} = {g!r} must be in ({low:g}, {high:g}] m/s² (up to 10 g: beyond, the "
                                      "open-loop compensated motion is not resolved)")
    return float(g)
#: Most points of a study grid (so also values of one grid axis): its results stay in memory while it runs, about
#: 100 bytes a point with the default outputs (1 GB at the bound), and at 0.07 s a point it is 8 days on one core.
MAX_STUDY_POINTS = 10_000_000
#: Prefix of the study dimensions that vary one link's length: ``length_1`` .. ``length_n``.
LENGTH_PREFIX = "length_"


@dataclass(frozen=True)
class Quantity:
    """A named quantity and every spelling of it.

    Attributes
    ----------
    name : str
        The one name: API keyword, study dimension, dataset variable.
    unit : str
        SI unit ('' for none, '1' for a ratio).
    doc : str
        One line: what it is (used in ``--help`` and the docs).
    json_key : str
        Key in JSON summaries and NetCDF outputs.
    cli : bool
        Whether scenario commands take it as an option (``--<name>``).
    aliases : tuple of str
        Earlier study names (and, dashed, CLI flags) still accepted.
    legacy_json_keys : tuple of str
        Earlier JSON keys, still written beside :attr:`json_key`.
    valid : str
        The valid range, in words, for messages and help.
    per_passive_joint : bool
        One value per passive joint (a scalar sets them all).
    study : bool
        Whether a study may vary it.
    choices : tuple of str
        The values a named choice may take (empty: a number).
    cli_flag : str
        The option, when it is not ``--<name>`` (``--damping-coefficient``).
    toml_key : str
        ``table.key`` in a scenario file ('' when a scenario file does not set it); a test checks it against
        :mod:`flatarm.files.schema`.
    cli_aliases : tuple of str
        Further options of it that are no study names (``--damping``).
    deprecated_flags : tuple of str
        Options that meant this quantity in earlier releases and now mean another one: a value among
        :attr:`choices` given to them still sets it, with a DeprecationWarning (``--damping paper``).
    metavar : str
        The value's name in ``--help``.
    count : int
        Numbers the option takes: 1 (one number), 0 (one or more, comma-separated) or that many, comma-separated;
        several are read as text and by :meth:`parse`.
    minimum : float, optional
        Least value :meth:`parse` accepts (finite), when the library does not check it.
    joint_torque : (str, str)
        ``(torque, parameter)`` when the quantity is the parameter of a named nonlinear joint torque of
        :data:`flatarm.dynamics.joint_torques.JOINT_TORQUES` (see :func:`joint_torques_from`).
    """

    name: str
    unit: str
    doc: str
    json_key: str
    cli: bool = False
    aliases: tuple[str, ...] = ()
    legacy_json_keys: tuple[str, ...] = ()
    valid: str = ""
    per_passive_joint: bool = False
    study: bool = False
    choices: tuple[str, ...] = ()
    cli_flag: str = ""
    toml_key: str = ""
    cli_aliases: tuple[str, ...] = ()
    deprecated_flags: tuple[str, ...] = ()
    metavar: str = ""
    count: int = 1
    minimum: float | None = None
    joint_torque: tuple[str, str] = ()

    @property
    def cli_flags(self) -> tuple[str, ...]:
        """The option and its accepted aliases, e.g. ``('--stiffness', '--k3')``."""
        first = self.cli_flag or "--" + self.name.replace("_", "-")
        aliases = tuple("--" + a.replace("_", "-") for a in self.aliases if len(a) > 1 or a.islower())
        return (first, *self.cli_aliases, *aliases)

    def help(self) -> str:
        """The ``--help`` text: what it is, its unit, its valid range and its key in a scenario file."""
        unit = f" ({self.unit})" if self.unit not in ("", "1") else ""
        valid = f"; {self.valid}" if self.valid else ""
        table, _, key = self.toml_key.partition(".")
        toml = f"; [{table}] {key} in a scenario file" if key else ""
        return f"{self.doc}{unit}{valid}{toml}"

    def parse(self, text: str, flag: str | None = None) -> tuple[float, ...]:
        """The numbers of a comma-separated option value (``--servo-gains 10,1``), :attr:`count` of them.

        Raises
        ------
        FlatarmError
            Naming the flag, the value and :attr:`valid` when ``text`` is not that many numbers (finite and at least
            :attr:`minimum`, if it is set).
        """
        flag = flag or self.cli_flags[0]
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        finite = self.minimum is None or all(math.isfinite(v) and v >= self.minimum for v in values)
        if not values or (self.count and len(values) != self.count) or not finite:
            raise FlatarmError(f"{flag} = {text!r} must be {self.valid}")
        return values


def _q(*args, **kwargs) -> tuple[str, Quantity]:
    quantity = Quantity(*args, **kwargs)
    return quantity.name, quantity


#: Every quantity a user sets or reads, by its one name.
QUANTITIES: dict[str, Quantity] = dict([
    _q("stiffness", "N m/rad", "stiffness of the passive joint spring(s)", "stiffness_nm_per_rad", cli=True,
       aliases=("k3",), legacy_json_keys=("k3_nm_per_rad",), valid=f"in [{SPRING_RANGE[0]:g}, {SPRING_RANGE[1]:g}]",
       per_passive_joint=True, study=True, toml_key="spring.stiffness_nm_per_rad"),
    _q("natural_period", "s", "natural period T of the lowest mode; sets the stiffness by eq. (24)", "natural_period_s",
       cli=True, aliases=("T", "period"), study=True),
    _q("tf", "s", "motion time", "tf_s", cli=True, study=True, toml_key="motion.tf_s",
       valid=f"{TIME_SCALE_RANGE[0]:g} to {TIME_SCALE_RANGE[1]:g} natural periods"),
    _q("damping_ratio", "1", "damping ratio of the lowest mode, eq. (23)", "damping_ratio", cli=True,
       aliases=("zeta",), valid="in [0, 1)", study=True, toml_key="spring.damping_ratio"),
    _q("damping", "N m s/rad", "damping coefficient(s) of the passive joint(s), instead of the damping ratio",
       "damping_nm_s_per_rad", cli=True, aliases=("c3",), legacy_json_keys=("damping_c3", "c3_nm_s_per_rad"),
       valid="giving a damping ratio in [0, 1)", per_passive_joint=True, study=True, cli_flag="--damping-coefficient",
       cli_aliases=("--damping",), toml_key="spring.damping_nm_s_per_rad"),
    _q("damping_model", "", "damping model: exact flatness or the paper's Taylor expansion", "damping_model", cli=True,
       choices=DAMPING_MODELS, study=True, toml_key="motion.damping_model", deprecated_flags=("--damping",)),
    _q("q_start", "rad", "joint angles at the start", "q_start_rad", study=True, toml_key="motion.start_rad"),
    _q("q_end", "rad", "joint angles at the end", "q_end_rad", study=True, toml_key="motion.end_rad"),
    _q("stiffness_std", "N m/rad", "standard deviation of a fitted stiffness", "stiffness_std",
       legacy_json_keys=("k3_std",)),
    _q("damping_std", "N m s/rad", "standard deviation of a fitted damping", "damping_std",
       legacy_json_keys=("c3_std",)),
    _q("max_abs_passive", "rad", "largest passive-joint excursion over every passive joint", "max_abs_passive_rad",
       legacy_json_keys=("max_abs_q3_rad",)),
    # options of one command each (cli=False: not every scenario command takes them)
    _q("coulomb_friction", "N m", "Coulomb friction torque in the passive joints",
       "coulomb_friction_nm", valid=">= 0; implies --motion ode", metavar="N_M",
       toml_key="spring.coulomb_friction_nm",
       joint_torque=("coulomb_friction", "torque_nm")),
    _q("stiffening", "1/rad^2", "stiffening spring k (1 + beta q^2): beta",
       "stiffening_per_rad2", valid="finite; implies --motion ode", metavar="PER_RAD2",
       toml_key="spring.stiffening_per_rad2",
       joint_torque=("stiffening_spring", "beta_per_rad2")),
    _q("stops", "rad", "hard stops of the passive joints at +-RAD (an elastic contact 1e4 times as stiff as the "
       "spring)", "stops_rad", valid="> 0; implies --motion ode", metavar="RAD", toml_key="spring.stops_rad",
       joint_torque=("hard_stops", "stops_rad")),
    _q("linear_range", "rad", "the spring's linear range: warn when the passive joint goes beyond it",
       "linear_range_rad", valid="> 0", toml_key="spring.linear_range_rad"),
    _q("servo_gains", "", "finite PD gains of the servo drive (with --drive servo): torque feed-forward plus PD on the "
       "motors instead of ideal tracking", "servo_gains", valid="KP,KD: two non-negative gains (N m/rad, N m s/rad)",
       metavar="KP,KD", count=2, minimum=0.0),
    _q("torque_limit", "N m", "largest |torque| per motor, one value or one per motor, instead of the scenario's",
       "torque_limit_nm", valid="numbers separated by commas, e.g. 0.3,0.1", metavar="T1,T2", count=0,
       toml_key="limits.torque_nm"),
    # the feedback controller's (flatarm control)
    _q("control_rate", "Hz", "rate of the feedback controller: it reads the encoders and updates its command once a "
       "period", "rate_hz", valid=f"in [{RATE_RANGE_HZ[0]:g}, {RATE_RANGE_HZ[1]:g}] Hz and at least twice the arm's "
       "highest natural frequency", cli_flag="--rate", metavar="HZ", toml_key="control.rate_hz"),
    _q("delay_samples", "", "computation delay of the controller: a command is applied this many samples after the "
       "readings it comes from", "delay_samples", valid=f"an integer in [0, {MAX_DELAY_SAMPLES}]", metavar="N",
       toml_key="control.delay_samples"),
    _q("encoder_counts", "", "encoder resolution in counts per revolution, one for every joint or one per joint "
       "(the passive ones included)", "encoder_counts", valid=f"integers in [{COUNTS_RANGE[0]}, {COUNTS_RANGE[1]}], "
       "one or one per joint, e.g. 16384 or 16384,16384,4096", metavar="N[,N...]", count=0,
       toml_key="control.encoder_counts"),
])

#: Old study names -> the one name.
STUDY_ALIASES = {a: q.name for q in QUANTITIES.values() if q.study for a in q.aliases}
#: Old output keys -> the one key.
OUTPUT_ALIASES = {old: q.json_key for q in QUANTITIES.values() for old in q.legacy_json_keys}


def canonical_study_name(name: str) -> str:
    """The one name of a study dimension given by it or an alias (``k3`` -> ``stiffness``).

    Raises
    ------
    FlatarmError
        If ``name`` is not a study parameter, ``length_<i>`` or an alias of one.
    """
    name = STUDY_ALIASES.get(name, name)
    if name.startswith(LENGTH_PREFIX) or (name in QUANTITIES and QUANTITIES[name].study):
        return name
    names = sorted(q.name for q in QUANTITIES.values() if q.study)
    raise FlatarmError(f"parameter {name!r} is not one of {names} or length_<i> (aliases: "
                       f"{', '.join(f'{a} = {c}' for a, c in sorted(STUDY_ALIASES.items()))})")


def study_unit(name: str) -> str:
    """Unit of a study dimension (by its one name)."""
    return "m" if name.startswith(LENGTH_PREFIX) else QUANTITIES[name].unit


def canonical_output(key: str) -> str:
    """The one output key of ``key`` or its legacy spelling (``max_abs_q3_rad`` -> ``max_abs_passive_rad``)."""
    return OUTPUT_ALIASES.get(key, key)


def with_legacy_keys(summary: dict, prefixes: tuple[str, ...] = ("", "nominal_")) -> dict:
    """``summary`` with every legacy JSON key written beside its new one (the same value).

    Keys with a prefix in ``prefixes`` (``nominal_stiffness_nm_per_rad``) get
    the prefixed legacy key too (``nominal_k3_nm_per_rad``).

    Examples
    --------
    >>> with_legacy_keys({"stiffness_nm_per_rad": 2.6e-3})
    {'stiffness_nm_per_rad': 0.0026, 'k3_nm_per_rad': 0.0026}
    """
    out = dict(summary)
    for old, new in OUTPUT_ALIASES.items():
        for prefix in prefixes:
            if prefix + new in summary:
                out[prefix + old] = summary[prefix + new]
    return out


#: Quantities that are parameters of a named nonlinear joint torque, in the order a scenario holds them.
JOINT_TORQUE_QUANTITIES = tuple(q.name for q in QUANTITIES.values() if q.joint_torque)


def joint_torques_from(values: Mapping[str, float | None], given: tuple = ()) -> tuple:
    """``Scenario.joint_torques`` from joint-torque quantities by name, over those already ``given``.

    The one table from the quantities (``coulomb_friction``, ``stiffening``,
    ``stops``: options, ``[spring]`` keys) to the named torques of
    :data:`flatarm.dynamics.joint_torques.JOINT_TORQUES` and their parameters.

    Parameters
    ----------
    values : mapping
        Quantity name -> value (its unit, :data:`QUANTITIES`); None or absent: not set here.
    given : tuple
        Joint torques already set, as ``Scenario.joint_torques`` holds them: a value given here replaces its torque's.

    Returns
    -------
    tuple
        ``((torque, ((parameter, value),)), ...)``, hashable, in the order of :data:`JOINT_TORQUE_QUANTITIES`;
        torques of ``given`` that no quantity names follow, unchanged.

    Examples
    --------
    >>> joint_torques_from({"coulomb_friction": 2e-4, "stops": None})
    (('coulomb_friction', (('torque_nm', 0.0002),)),)
    >>> joint_torques_from({"stops": 1.0}, given=(("coulomb_friction", (("torque_nm", 1e-4),)),))
    (('coulomb_friction', (('torque_nm', 0.0001),)), ('hard_stops', (('stops_rad', 1.0),)))
    """
    torques = dict(given)
    for name in JOINT_TORQUE_QUANTITIES:
        torque, parameter = QUANTITIES[name].joint_torque
        if values.get(name) is not None:
            torques[torque] = ((parameter, values[name]),)
    order = [QUANTITIES[name].joint_torque[0] for name in JOINT_TORQUE_QUANTITIES]
    return tuple(sorted(torques.items(), key=lambda item: order.index(item[0]) if item[0] in order else len(order)))


#: The forms of a range option: two bounds, or bounds and a count (a linspace).
RANGE_FORMS = {False: ("LOW:HIGH", "two numbers"), True: ("START:STOP:N", "two numbers and a count")}


def parse_range(text: str, flag: str, unit: str = "", example: str = "", *, count: bool = True,
                max_points: int = MAX_STUDY_POINTS, why: str = "the most points of a study") -> tuple[float, ...]:
    """The one parser of range options: ``LOW:HIGH`` (two bounds) or ``START:STOP:N`` (N values, a linspace).

    Parameters
    ----------
    text : str
        The option's value, say ``"-0.3:0.3"`` or ``"0.3:1.0:30"``.
    flag : str
        The option named in errors (``"--tf-range"``; ``"tf-range"`` gets its dashes).
    unit : str
        What the bounds are (their unit, a range), named in errors.
    example : str
        A valid value, named in errors (default: one of the form).
    count : bool
        Whether the form is ``START:STOP:N`` (True) or ``LOW:HIGH`` (False).
    max_points : int
        Largest N, checked before any value is made; ``why`` says why, in errors.

    Returns
    -------
    tuple of float
        ``(low, high)`` as given (the library checks their range), or the N values from START to STOP.

    Raises
    ------
    FlatarmError
        One line: ``<flag> = '<text>' must be <form> (<unit>), <parts> such as <example>``, or for N out of
        range ``<flag> = '<text>': N = <N> must be in [1, <max_points>] (<why>)``.

    Examples
    --------
    >>> parse_range("-0.3:0.3", "--robust-band", count=False)
    (-0.3, 0.3)
    >>> parse_range("0:1:3", "--tf")
    (0.0, 0.5, 1.0)
    >>> parse_range("0.3", "--tf-range", "s", "0.3:0.6", count=False)
    Traceback (most recent call last):
    ...
    flatarm.base.errors.FlatarmError: --tf-range = '0.3' must be LOW:HIGH (s), two numbers such as 0.3:0.6
    """
    flag = flag if flag.startswith("-") else "--" + flag
    form, parts = RANGE_FORMS[count]
    example = example or ("0.3:1.0:30" if count else "0.3:0.6")
    words = text.split(":")
    try:
        if len(words) != (3 if count else 2):
            raise ValueError
        low, high = float(words[0]), float(words[1])
        num = int(words[2]) if count else 2
    except ValueError:
        what = f" ({unit})" if unit else ""
        raise FlatarmError(f"{flag} = {text!r} must be {form}{what}, {parts} such as {example}") from None
    if not count:
        return low, high
    if not 1 <= num <= max_points:  # before linspace allocates N values
        limit = f"must be in [1, {max_points}]" if max_points >= 1 else "leaves no room for one"
        raise FlatarmError(f"{flag} = {text!r}: N = {num} {limit} ({why})")
    with np.errstate(all="ignore"):  # infinite bounds (or a span beyond a float) are refused just below
        values = np.linspace(low, high, num)
    if not np.all(np.isfinite(values)):
        raise FlatarmError(f"{flag} = {text!r}: the bounds must be finite")
    return tuple(float(v) for v in values)


__all__ = [
    "DAMPING_MODELS",
    "DAMPING_RATIO_RANGE",
    "GRAVITY_RANGE",
    "JOINT_TORQUE_QUANTITIES",
    "LENGTH_PREFIX",
    "MAX_STUDY_POINTS",
    "OUTPUT_ALIASES",
    "QUANTITIES",
    "RANGE_FORMS",
    "SPRING_RANGE",
    "STANDARD_GRAVITY_M_S2",
    "STUDY_ALIASES",
    "TIME_SCALE_RANGE",
    "Quantity",
    "canonical_output",
    "canonical_study_name",
    "check_gravity",
    "joint_torques_from",
    "parse_range",
    "study_unit",
    "with_legacy_keys",
]
