"""Arm model: links, passive elastic joints, derived inertias and frequencies.

The arm is a planar serial chain of ``n`` links moving in the horizontal
plane.  The first ``n - m`` joints are driven by motors; the last ``m`` joints
are passive, each with a torsional spring ``k_j`` and a viscous damper
``c_j``.  When the flatness mass conditions hold (the centre of mass of links
``i..n`` lies on joint axis ``i`` for ``i >= 2``) the kinetic energy is
diagonal in the links' absolute angles ``theta_i = q_1 + ... + q_i``::

    T = 1/2 * sum_i J_i * theta_i'^2

with constant link inertias ``J_i``.  The paper's ``I_i*`` (eq. 1) are the
partial sums ``I_i* = J_i + ... + J_n``; the joint-space mass matrix is
``M[a, b] = I*_{max(a, b)}``.

Everything here is SI (kg, m, s, rad); no I/O, no plotting.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import linalg

from ..base.errors import (
    FlatarmError,
    GeometryError,
    MassConditionError,
    check_finite,
    check_nonnegative,
    check_positive,
)
from .parameters import SPRING_RANGE

#: Relative tolerance on the first moment of mass when checking the flatness
#: mass conditions (1e-6 of the largest moment involved: exact data passes,
#: any physical imbalance does not).
MASS_CONDITION_RTOL = 1e-6


@dataclass(frozen=True)
class LinkMass:
    """Mass properties of one link, as the columns of the paper's Table 1.

    Parameters
    ----------
    mass : float
        ``m_i``, mass of the link before balancing (kg).
    counterbalance_mass : float
        ``m_ci``, counterbalancing mass (kg), a point mass behind the joint.
    inertia_cog : float
        ``I_Gi``, barycentric moment of inertia before balancing (kg m^2).
    length : float
        ``a_i``, joint-to-joint length (for the last link: joint to tip) (m).
    cog_distance : float
        ``a_Gi``, distance of the link's centre of mass from its joint (m).
    counterbalance_distance : float
        ``a_ci``, distance of the counterbalancing mass behind the joint (m).
    """

    mass: float
    counterbalance_mass: float
    inertia_cog: float
    length: float
    cog_distance: float
    counterbalance_distance: float

    def __post_init__(self) -> None:
        check_positive("mass", self.mass, unit="kg")
        check_nonnegative("counterbalance_mass", self.counterbalance_mass, unit="kg")
        check_nonnegative("inertia_cog", self.inertia_cog, unit="kg m^2")
        check_positive("length", self.length, unit="m")
        check_finite("cog_distance", self.cog_distance)
        check_nonnegative("counterbalance_distance", self.counterbalance_distance, unit="m")


@dataclass(frozen=True)
class Outline:
    """Shape of a link in its own frame (x along the link, origin at its joint).

    Parameters
    ----------
    points : tuple of (x, y)
        Two points for a segment, three or more for a closed polygon (m).
    """

    points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise GeometryError(f"outline points must have shape (n >= 2, 2), got {pts.shape}")
        check_finite("outline points", pts)
        object.__setattr__(self, "points", tuple(map(tuple, pts.tolist())))

    @property
    def back(self) -> float:
        """How far the outline reaches behind the joint along the link axis (m, >= 0)."""
        return max(0.0, -min(p[0] for p in self.points))

    @property
    def is_segment(self) -> bool:
        """True for a segment outline (two points)."""
        return len(self.points) == 2

    @classmethod
    def segment(cls, back: float, front: float) -> Outline:
        """A segment from ``-back`` to ``+front`` along the link axis (m)."""
        return cls(((-float(back), 0.0), (float(front), 0.0)))

    @classmethod
    def bar(cls, back: float, front: float, width: float) -> Outline:
        """A rectangle of the given ``width`` around the segment ``-back..front`` (m)."""
        check_positive("width", width, unit="m")
        h = width / 2
        return cls(((-back, -h), (front, -h), (front, h), (-back, h)))


@dataclass(frozen=True)
class Arm:
    """A planar serial arm with motor joints followed by passive elastic joints.

    Build one with :meth:`from_inertias` or :meth:`from_links` rather than
    calling the constructor.

    Attributes
    ----------
    inertias : tuple of float, length n
        ``I_i*`` of eq. (1): inertia about joint ``i`` of links ``i..n`` (kg m^2).
    n_passive : int
        Number ``m`` of passive joints (the last ``m`` joints).
    stiffness : tuple of float, length m
        Torsional stiffness of each passive joint (N m / rad).
    damping : tuple of float, length m
        Viscous damping of each passive joint (N m s / rad).
    lengths : tuple of float, length n
        Joint-to-joint lengths ``a_i``; the last is joint ``n`` to the tip (m).
    outlines : tuple of Outline, length n
        Shape of each link in its own frame, for swept areas and drawings.
    name : str
        A label for reports.
    """

    inertias: tuple[float, ...]
    n_passive: int
    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    lengths: tuple[float, ...]
    outlines: tuple[Outline, ...]
    name: str = "arm"
    source: str = field(default="inertias", compare=False)
    #: The links' mass properties when built from them (:meth:`from_links`): what gravity needs.
    links: tuple = field(default=(), compare=False)

    def __post_init__(self) -> None:
        n, m = len(self.inertias), self.n_passive
        if n < 1:
            raise FlatarmError("inertias must name at least one link")
        if not isinstance(m, (int, np.integer)) or not 1 <= m <= n - 1:
            raise FlatarmError(f"n_passive = {m!r} must be an integer in [1, {n - 1}] for a {n}-link arm")
        for i, val in enumerate(self.inertias):
            check_positive(f"inertias[{i}] (I_{i + 1}*)", val, unit="kg m^2")
        J = self.link_inertias
        for i in range(n - 1):
            if not J[i] > 0:
                raise FlatarmError(
                    f"inertias[{i}] = {self.inertias[i]!r} (I_{i + 1}*) must be > inertias[{i + 1}] = "
                    f"{self.inertias[i + 1]!r} (I_{i + 2}*): each link has positive inertia"
                )
        if len(self.stiffness) != m or len(self.damping) != m:
            raise FlatarmError(f"stiffness and damping need {m} values (one per passive joint), got "
                               f"{len(self.stiffness)} and {len(self.damping)}")
        for j, (k, c) in enumerate(zip(self.stiffness, self.damping)):
            _check_spring(f"stiffness[{j}] (k{n - m + j + 1})", k, f"damping[{j}] (c{n - m + j + 1})", c)
        if len(self.lengths) != n or len(self.outlines) != n:
            raise FlatarmError(f"lengths and outlines need {n} values, got {len(self.lengths)} and "
                               f"{len(self.outlines)}")
        for i, a in enumerate(self.lengths):
            check_positive(f"lengths[{i}] (a{i + 1})", a, unit="m")

    # ------------------------------------------------------------------ build
    @classmethod
    def from_inertias(
        cls,
        inertias: Sequence[float],
        stiffness: Sequence[float] | float,
        *,
        damping: Sequence[float] | float | None = None,
        damping_ratio: float | None = None,
        lengths: Sequence[float],
        back_lengths: Sequence[float] | None = None,
        outlines: Sequence[Outline] | None = None,
        n_passive: int | None = None,
        name: str = "arm",
    ) -> Arm:
        """Build an arm from the inertias ``I_i*`` of eq. (1).

        Parameters
        ----------
        inertias : sequence of float, length n
            ``I_1* > I_2* > ... > I_n* > 0`` (kg m^2).
        stiffness : float or sequence of float, length m
            Spring stiffness of the passive joints (N m / rad); its length sets
            ``m`` unless ``n_passive`` is given.
        damping, damping_ratio
            Either the damper coefficients (N m s / rad) or one damping ratio
            (eq. 23); neither means no damping.
        lengths : sequence of float, length n
            Joint-to-joint lengths, the last to the tip (m).
        back_lengths : sequence of float, optional
            How far each link's outline reaches behind its joint (m); default 0.
        outlines : sequence of Outline, optional
            Link shapes; default: the segments ``-back_lengths..lengths``.
        """
        stiffness = tuple(float(k) for k in np.atleast_1d(stiffness))
        m = len(stiffness) if n_passive is None else n_passive
        lengths = tuple(float(a) for a in lengths)
        if outlines is None:
            back = [0.0] * len(lengths) if back_lengths is None else list(back_lengths)
            if len(back) != len(lengths):
                raise FlatarmError(f"back_lengths needs {len(lengths)} values, got {len(back)}")
            outlines = tuple(Outline.segment(check_nonnegative(f"back_lengths[{i}]", b, unit="m"), a)
                             for i, (b, a) in enumerate(zip(back, lengths)))
        arm = cls(inertias=tuple(float(x) for x in inertias), n_passive=m, stiffness=stiffness,
                  damping=(0.0,) * len(stiffness), lengths=lengths, outlines=tuple(outlines), name=name)
        return arm.with_spring(damping=damping, damping_ratio=damping_ratio)

    @classmethod
    def from_links(
        cls,
        links: Sequence[LinkMass],
        stiffness: Sequence[float] | float,
        *,
        damping: Sequence[float] | float | None = None,
        damping_ratio: float | None = None,
        outlines: Sequence[Outline] | None = None,
        enforce_mass_conditions: bool = True,
        name: str = "arm",
    ) -> Arm:
        """Build an arm from link mass properties (the paper's Table 1).

        The flatness mass conditions are checked first; if they fail a
        :class:`MassConditionError` names the counterbalance masses that would
        satisfy them.  With ``enforce_mass_conditions=False`` the inertias are
        computed as if the conditions held (links ``i+1..n`` lumped at joint
        ``i+1``), which is what the paper's tables imply.
        """
        links = list(links)
        bad = unbalanced_links(links) if enforce_mass_conditions else []
        if bad:
            residual, need = mass_condition_residuals(links), required_counterbalance_masses(links)
            parts = [f"link {i + 1}: centre of mass of links {i + 1}..{len(links)} is "
                     f"{residual[i] / _chain_mass(links, i):+.4g} m from joint {i + 1}; counterbalance_mass = "
                     f"{links[i].counterbalance_mass:g} kg at {links[i].counterbalance_distance:g} m, "
                     f"needs {need[i]:.4g} kg" for i in bad]
            raise MassConditionError("flatness mass conditions violated (" + "; ".join(parts) +
                                     "); fix the masses or pass enforce_mass_conditions=False")
        J = link_inertias_from_masses(links)
        inertias = np.cumsum(J[::-1])[::-1]
        if outlines is None:
            outlines = [Outline.segment(link.counterbalance_distance, link.length) for link in links]
        arm = cls.from_inertias(
            inertias, stiffness, damping=damping, damping_ratio=damping_ratio,
            lengths=[link.length for link in links], outlines=outlines, name=name,
        )
        return replace(arm, source="links", links=tuple(links))

    def with_spring(
        self,
        stiffness: Sequence[float] | float | None = None,
        *,
        damping: Sequence[float] | float | None = None,
        damping_ratio: float | None = None,
    ) -> Arm:
        """Return a copy with new springs and/or dampers.

        ``damping_ratio`` gives ``c = zeta * k / (pi * f_n)`` (eq. 23).  With
        several passive joints the damping is stiffness-proportional,
        ``C = (2 zeta / omega_1) K``, so that the lowest mode has exactly the
        ratio ``zeta`` (higher modes more).  If neither ``damping`` nor
        ``damping_ratio`` is given, the damping coefficients are kept.
        """
        arm = self
        if stiffness is not None:
            k = self._per_passive_joint("stiffness", stiffness)
            for j, kj in enumerate(k):
                _check_spring(f"stiffness[{j}]", kj)
            arm = replace(arm, stiffness=k)
        if damping is not None and damping_ratio is not None:
            raise FlatarmError("give damping or damping_ratio, not both")
        if damping is not None:
            c = self._per_passive_joint("damping", damping)
            for j, cj in enumerate(c):
                _check_spring(None, None, f"damping[{j}]", cj)
            arm = replace(arm, damping=c)
            ratio = float(arm.damping_ratios[0])
            if not ratio < 1:  # the same range as damping_ratio: an underdamped spring
                limit = f"[0, {c[0] / ratio:.4g})" if self.n_passive == 1 else \
                    "values giving a lowest-mode damping ratio < 1"
                raise FlatarmError(f"damping = {list(c)} N m s/rad must be in {limit} N m s/rad: it gives the damping "
                                   f"ratio {ratio:.4g}, and the damping ratio must be in [0, 1) (underdamped spring)")
        elif damping_ratio is not None:
            zeta = check_nonnegative("damping_ratio", damping_ratio)
            if zeta >= 1:
                raise FlatarmError(f"damping_ratio = {damping_ratio!r} must be in [0, 1) (underdamped spring)")
            omega1 = 2 * math.pi * arm.natural_frequencies[0]
            arm = replace(arm, damping=tuple(float(2 * zeta * k / omega1) for k in arm.stiffness))
        return arm

    def _per_passive_joint(self, name: str, values) -> tuple[float, ...]:
        """``values`` (one, or one per passive joint) as one float per passive joint; a wrong count is refused."""
        m = self.n_passive
        out = tuple(float(x) for x in np.atleast_1d(values))
        out = out * m if len(out) == 1 else out
        if len(out) != m:
            raise FlatarmError(f"{name} needs {m} values, got {len(out)}")
        return out

    # ---------------------------------------------------------------- derived
    @property
    def n_links(self) -> int:
        """Number of links ``n``."""
        return len(self.inertias)

    @property
    def n_motors(self) -> int:
        """Number of motor-driven joints ``n - m``."""
        return self.n_links - self.n_passive

    @property
    def link_inertias(self) -> np.ndarray:
        """``J_i = I_i* - I_{i+1}*``, shape (n,) (kg m^2)."""
        inertia = np.array((*self.inertias, 0.0), dtype=float)  # np.append cost more than a plan's arithmetic
        return inertia[:-1] - inertia[1:]

    def with_last_link_inertia(self, inertia: float) -> Arm:
        """A copy whose last link has inertia ``J_n = inertia`` (kg m^2), the other links' ``J_i`` kept."""
        J = self.link_inertias.copy()
        J[-1] = inertia
        return replace(self, inertias=tuple(float(x) for x in np.cumsum(J[::-1])[::-1]))

    @property
    def mass_matrix(self) -> np.ndarray:
        """Joint-space mass matrix of eq. (1), ``M[a, b] = I*_{max(a,b)}``, shape (n, n)."""
        idx = np.arange(self.n_links)
        return np.asarray(self.inertias)[np.maximum.outer(idx, idx)]

    @property
    def stiffness_matrix(self) -> np.ndarray:
        """Joint-space stiffness matrix, diagonal, shape (n, n) (N m / rad)."""
        return np.diag(np.concatenate([np.zeros(self.n_motors), self.stiffness]))

    @property
    def damping_matrix(self) -> np.ndarray:
        """Joint-space damping matrix, diagonal, shape (n, n) (N m s / rad)."""
        return np.diag(np.concatenate([np.zeros(self.n_motors), self.damping]))

    def _modes(self, locked: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The elastic modes' squared angular frequencies (m,) (rad^2/s^2), ascending, and damping ratios (m,).

        Motors free: links ``n-m..n`` in absolute angles (eq. 4), rigid mode dropped; ``locked``: the passive joints.
        Solved once per arm (it is frozen; ``replace`` makes a new one) and read-only: a plan asks several times."""
        cache = self.__dict__.setdefault("_modes_cache", {})  # not a field: equality, hash and repr ignore it
        if locked in cache:
            return cache[locked]
        m, n_a = self.n_passive, self.n_motors
        D = np.eye(m + 1)[1:] - np.eye(m + 1)[:-1]  # q_j = theta_j - theta_{j-1}
        M, T = (self.mass_matrix[n_a:, n_a:], np.eye(m)) if locked else (np.diag(self.link_inertias[n_a - 1:]), D)
        w2, V = linalg.eigh(T.T @ np.diag(self.stiffness) @ T, M)  # V.T M V = 1: modal damping below
        keep = np.argsort(w2)[-m:]  # motors free: the lowest is the rigid-body mode
        w2, V = np.clip(w2[keep], 0.0, None), V[:, keep]
        ratios = np.einsum("ir,ij,jr->r", V, T.T @ np.diag(self.damping) @ T, V) / (2 * np.sqrt(w2))
        w2.flags.writeable = ratios.flags.writeable = False
        cache[locked] = w2, ratios
        return w2, ratios

    @property
    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies with the motors free, shape (m,) (Hz): eq. (4) generalised."""
        return np.sqrt(self._modes()[0]) / (2 * math.pi)

    @property
    def natural_period(self) -> float:
        """Natural period of the lowest elastic mode, eq. (24) (s)."""
        return 1.0 / float(self.natural_frequencies[0])

    @property
    def damping_ratios(self) -> np.ndarray:
        """Modal damping ratios, shape (m,); for m = 1, ``c / (2 sqrt(k J_eff))`` (eq. 23)."""
        return self._modes()[1].copy()

    @property
    def locked_period(self) -> float:
        """Period (s) of the lowest mode with the motors held (a servo's, the shapers'): ``2 pi sqrt(J_n / k)``,
        m = 1."""
        return 2 * math.pi / math.sqrt(self._modes(locked=True)[0][0])

    @property
    def locked_damping_ratio(self) -> float:
        """Damping ratio of that mode (``c / (2 sqrt(k J_n))`` for one passive joint)."""
        return float(self._modes(locked=True)[1][0])

    def period_at_stiffness(self, stiffness):
        """Natural period (s), eq. (24), were every spring ``stiffness`` (N m/rad), any shape.

        ``T = T_1 / sqrt(k)``, ``T_1`` at unit springs; m = 1: ``2 pi sqrt(I3* (I2* - I3*) / (k I2*))``."""
        return replace(self, stiffness=(1.0,) * self.n_passive).natural_period / np.sqrt(np.asarray(stiffness, float))

    def stiffness_for_period(self, period: float) -> float:
        """Stiffness ``k`` giving natural period ``period`` (s), eq. (24): the inverse of
        :meth:`period_at_stiffness`."""
        check_positive("period", period, unit="s")
        if self.n_passive != 1:
            raise FlatarmError("stiffness_for_period needs an arm with one passive joint")
        with np.errstate(over="ignore", under="ignore"):
            k = float((self.period_at_stiffness(1.0) / np.float64(period)) ** 2)
        lo, hi = SPRING_RANGE
        if not lo <= k <= hi:
            raise FlatarmError(f"period = {period!r} s gives the stiffness {k:.4g} N m/rad, outside [{lo:g}, {hi:g}]: "
                               f"give a period in [{self.period_at_stiffness(hi):.4g}, "
                               f"{self.period_at_stiffness(lo):.4g}] s")
        return k

    def describe(self) -> dict:
        """Plain-number summary for reports and JSON."""
        f = self.natural_frequencies
        return {
            "name": self.name,
            "n_links": self.n_links,
            "n_passive": self.n_passive,
            "inertias_kg_m2": list(self.inertias),
            "stiffness_nm_per_rad": list(self.stiffness),
            "damping_nm_s_per_rad": list(self.damping),
            "natural_frequency_hz": float(f[0]) if len(f) == 1 else f.tolist(),
            "natural_period_s": self.natural_period,
        }


def _check_spring(k_name, k, c_name=None, c=None) -> None:
    """Raise :class:`FlatarmError` unless the stiffness is in :data:`SPRING_RANGE` and the damping in [0, its top]."""
    lo, hi = SPRING_RANGE
    if k_name is not None:
        check_positive(k_name, k, unit="N m/rad")
        if not lo <= float(k) <= hi:
            raise FlatarmError(f"{k_name} = {k!r} must be in [{lo:g}, {hi:g}] N m/rad")
    if c_name is not None:
        check_nonnegative(c_name, c, unit="N m s/rad")
        if float(c) > hi:
            raise FlatarmError(f"{c_name} = {c!r} must be in [0, {hi:g}] N m s/rad")


def _chain_mass(links: Sequence[LinkMass], i: int) -> float:
    return sum(link.mass + link.counterbalance_mass for link in links[i:])


def mass_condition_residuals(links: Sequence[LinkMass]) -> np.ndarray:
    """First moment of links ``i..n`` about joint ``i``, shape (n,) (kg m).

    The flatness mass conditions ask for zero at every ``i >= 2`` (index 1
    onwards).  Links after ``i`` are taken as a point mass at joint ``i + 1``,
    which is exact when the later conditions hold.
    """
    n = len(links)
    out = np.zeros(n)
    for i, link in enumerate(links):
        after = _chain_mass(links, i + 1) if i + 1 < n else 0.0
        out[i] = (link.mass * link.cog_distance - link.counterbalance_mass * link.counterbalance_distance
                  + after * link.length)
    return out


def unbalanced_links(links: Sequence[LinkMass]) -> list[int]:
    """Indices of the links (from the second) whose mass condition fails beyond ``MASS_CONDITION_RTOL``."""
    residual = mass_condition_residuals(links)
    scale = max(max(abs(link.mass * link.cog_distance), link.mass * link.length) for link in links)
    return [i for i, r in enumerate(residual) if i >= 1 and abs(r) > MASS_CONDITION_RTOL * scale]


def required_counterbalance_masses(links: Sequence[LinkMass]) -> np.ndarray:
    """Counterbalance masses (at the given distances) that satisfy the mass conditions, shape (n,) (kg).

    Computed from the last link backwards, each using the corrected masses of
    the links after it; ``nan`` where the counterbalance distance is zero and
    the link is unbalanced; the first link needs none (index 0 is 0).
    """
    n = len(links)
    need = np.zeros(n)
    after = 0.0
    for i in range(n - 1, -1, -1):
        link = links[i]
        moment = link.mass * link.cog_distance + (after * link.length if i + 1 < n else 0.0)
        if i == 0:
            need[i] = link.counterbalance_mass
        elif link.counterbalance_distance > 0:
            need[i] = moment / link.counterbalance_distance
        else:
            need[i] = 0.0 if abs(moment) == 0 else math.nan
        after += link.mass + (need[i] if np.isfinite(need[i]) else link.counterbalance_mass)
    return need


def link_inertias_from_masses(links: Sequence[LinkMass]) -> np.ndarray:
    """``J_i`` about joint ``i`` with links ``i+1..n`` lumped at joint ``i+1``, shape (n,) (kg m^2)."""
    n = len(links)
    J = np.empty(n)
    for i, link in enumerate(links):
        after = _chain_mass(links, i + 1) if i + 1 < n else 0.0
        J[i] = (link.inertia_cog + link.mass * link.cog_distance ** 2
                + link.counterbalance_mass * link.counterbalance_distance ** 2 + after * link.length ** 2)
    return J
