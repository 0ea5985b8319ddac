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

from dataclasses import dataclass

from ..base.errors import FlatarmError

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
    from ..base.errors import FlatarmError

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
    toml_key : str
        ``table.key`` in a scenario file ('' when a scenario file does not set it).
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

    @property
    def cli_flags(self) -> tuple[str, ...]:
        """The option and its accepted aliases, e.g. ``('--stiffness', '--k3')``."""
        first = self.cli_flag or "--" + self.name.replace("_", "-")
        return (first,) + tuple("--" + a.replace("_", "-") for a in self.aliases if len(a) > 1 or a.islower())

    def help(self) -> str:
        """The ``--help`` text: what it is, its unit and its valid range."""
        unit = f" ({self.unit})" if self.unit not in ("", "1") else ""
        valid = f"; {self.valid}" if self.valid else ""
        return f"{self.doc}{unit}{valid}"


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
       toml_key="spring.damping_nm_s_per_rad"),
    _q("damping_model", "", "damping model: exact flatness or the paper's Taylor expansion", "damping_model", cli=True,
       aliases=("damping",), choices=DAMPING_MODELS, study=True, toml_key="motion.damping_model"),
    _q("q_start", "rad", "joint angles at the start", "q_start_rad", study=True, toml_key="motion.start_rad"),
    _q("q_end", "rad", "joint angles at the end", "q_end_rad", study=True, toml_key="motion.end_rad"),
    _q("stiffness_std", "N m/rad", "standard deviation of a fitted stiffness", "stiffness_std",
       legacy_json_keys=("k3_std",)),
    _q("damping_std", "N m s/rad", "standard deviation of a fitted damping", "damping_std", legacy_json_keys=("c3_std",)),
    _q("max_abs_passive", "rad", "largest passive-joint excursion over every passive joint", "max_abs_passive_rad",
       legacy_json_keys=("max_abs_q3_rad",)),
])

#: Old study names -> the one name.
STUDY_ALIASES = {a: q.name for q in QUANTITIES.values() if q.study for a in q.aliases if a != "damping"}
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


__all__ = ["Quantity", "QUANTITIES", "DAMPING_MODELS", "SPRING_RANGE", "DAMPING_RATIO_RANGE", "TIME_SCALE_RANGE",
           "LENGTH_PREFIX",
           "GRAVITY_RANGE", "MAX_STUDY_POINTS", "check_gravity", "STANDARD_GRAVITY_M_S2", "STUDY_ALIASES", "OUTPUT_ALIASES", "canonical_study_name",
           "canonical_output", "study_unit", "with_legacy_keys"]
