"""Results of the bench as frozen records: attributes named with their units, a JSON summary, dict-style reading.

A record's field names are its JSON keys (``stiffness_nm_per_rad``), so
``record.summary()`` is what ``--json`` prints (arrays as lists, unset
optional fields left out, the earlier keys of :mod:`flatarm.model.parameters`
beside the new ones) and ``record["k3_nm_per_rad"]`` reads it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..model.parameters import with_legacy_keys


class Record:
    """Mixin of the bench's frozen dataclasses: :meth:`summary` and reading by JSON key."""

    def summary(self) -> dict:
        """Plain values by JSON key (arrays as lists, unset fields left out, legacy keys included)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            if isinstance(value, np.ndarray):
                value = value.tolist()
            elif isinstance(value, tuple):
                value = [list(v) if isinstance(v, tuple) else v for v in value]
            out[f.name] = value
        return with_legacy_keys(out)

    def __getitem__(self, key: str):
        return self.summary()[key]


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class Comparison(Record):
    """Measured against modelled motion of one run (Figures 14-16, Tables 5-6); see ``compare_run``."""

    tf_s: float
    area_measured_m2: float
    area_model_m2: float
    area_error_pct: float
    tip_rms_deviation_m: float
    tip_max_deviation_m: float
    back_end_rms_deviation_m: float
    back_end_max_deviation_m: float
    equivalent_area_m2: float
    reduction_measured_pct: float
    camera_offset_s: float
    fit_residual_rms_m: float
    marker_gaps: tuple
    dropped_frames: int
    encoder_outliers: int
    outlier_frames: int
    tip_m: np.ndarray
    back_end_m: np.ndarray
    model_tip_m: np.ndarray
    model_back_end_m: np.ndarray
    #: A closed-loop run only (its ``control.toml``): the controller's rate (Hz), and the rms of the passive joint's
    #: deviation from its target after tf, measured and on the model's closed loop (rad).
    closed_loop_rate_hz: float | None = None
    after_tf_rms_measured_rad: float | None = None
    after_tf_rms_model_rad: float | None = None

    def scalars(self) -> dict:
        """The summary without the paths (what the command line prints)."""
        return {k: v for k, v in self.summary().items() if not k.endswith(("tip_m", "back_end_m"))}


@dataclass(frozen=True)
class Identification(Record):
    """A fitted spring and damper with standard deviations and the checks of the fit; see ``identify_run``."""

    stiffness_nm_per_rad: float
    stiffness_std: float
    damping_nm_s_per_rad: float
    damping_std: float
    residual_rms_rad: float
    expected_noise_rad: float
    n_frames: int
    method: str
    nominal_stiffness_nm_per_rad: float
    nominal_damping_nm_s_per_rad: float
    warnings: tuple[str, ...] = ()
    camera_offset_s: float | None = None
    camera_offset_std: float | None = None
    damped_frequency_hz: float | None = None
    inertia_kg_m2: float | None = None
    inertia_std: float | None = None
    nominal_inertia_kg_m2: float | None = None
    encoder_outliers: int = 0
    outlier_frames: int = 0


@dataclass(frozen=True, eq=False)  # holds arrays: records compare by identity
class MarkerTrack:
    """Marker positions per frame.

    Attributes
    ----------
    t : ndarray (N,)
        Frame times (s).
    xy : ndarray (N, 3, 2)
        Marker positions in the work cell (m); NaN where a marker was lost.
    gaps : list of (marker, first_time, last_time, frames)
        Runs of frames where a marker was lost.
    dropped : int
        Frames missing from the time base (gaps between frames longer than 1.5 periods).
    """

    t: np.ndarray
    xy: np.ndarray
    gaps: list = field(default_factory=list)
    dropped: int = 0
