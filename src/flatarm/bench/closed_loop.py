"""Closed-loop runs on the bench: the controller's settings beside the run, and the model's closed loop to compare.

A run made with the controller in the loop carries, beside ``run.toml``, the
settings the controller ran with::

    control.toml
    [control]
    rate_hz = 1000.0              # the controller's rate (Hz)
    delay_samples = 1             # computation delay (samples)
    encoder_counts = 16384        # counts per revolution of its encoders (one, or one per joint)
    noise_rad = 0.0               # reading noise (rad) and its seed
    seed = 0
    settle_tolerance_rad = 0.001
    [limits]
    torque_nm = [0.05]            # where it saturated (N m), one or one per motor; optional

(the keys of :class:`flatarm.control.ControlSettings`; until a scenario's own
``[control]`` table is read by the files layer, this file is where a run says
it was closed-loop).  :func:`read_control` reads it; :func:`model_motion`
is then the model's closed loop on the run's scenario (the controller on the
nominal arm), what :func:`flatarm.bench.comparison.compare_run` and the
camera's clock alignment compare the measurement with.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import FlatarmError, MeasurementError
from ..base.io import read_toml
from ..control import ClosedLoopMotion, Controller, ControlSettings
from ..control.controller import torque_limits
from ..dynamics.simulation import ClosedFormMotion
from ..planning import plan

#: The file of a closed-loop run's controller settings, beside ``run.toml``.
CONTROL_FILE = "control.toml"
#: The keys of its ``[control]`` table (those of ControlSettings a real controller is set with).
CONTROL_KEYS = ("rate_hz", "delay_samples", "encoder_counts", "noise_rad", "seed", "settle_tolerance_rad")
#: How long past tf the model's closed loop is run (s); after it the model is held at its last state (at rest: the
#: nominal arm's loop settles within a fraction of a second).
MODEL_SPAN_S = 2.0


@dataclass(frozen=True)
class ClosedLoopSetup:
    """How a closed-loop run's controller ran.

    Attributes
    ----------
    settings : ControlSettings
    torque_limit_nm : tuple of float or None
        Where its torques saturated (N m), one per motor; None: no limit.
    """

    settings: ControlSettings
    torque_limit_nm: tuple | None = None

    def __post_init__(self) -> None:
        default = ControlSettings()
        kept = [name for name in ("decay_rate_per_s", "feedforward", "estimate_spring")
                if getattr(self.settings, name) != getattr(default, name)]
        if self.settings.weights is not None or kept:
            name = "weights" if self.settings.weights is not None else kept[0]
            raise FlatarmError(f"control.{name} is not one of the keys a run's {CONTROL_FILE} carries "
                               f"({', '.join(CONTROL_KEYS)}): leave it at its default for a bench run")

    def to_document(self) -> dict:
        """The ``control.toml`` document of this setup."""
        s = self.settings
        counts = list(s.encoder_counts) if isinstance(s.encoder_counts, tuple) else s.encoder_counts
        doc = {"control": {"rate_hz": s.rate_hz, "delay_samples": s.delay_samples, "encoder_counts": counts,
                           "noise_rad": s.noise_rad, "seed": s.seed, "settle_tolerance_rad": s.settle_tolerance_rad}}
        if self.torque_limit_nm is not None:
            doc["limits"] = {"torque_nm": list(self.torque_limit_nm)}
        return doc


def _unknown(where: str, table: dict, known, what: str) -> None:
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise MeasurementError(f"{where} {what}: unknown key {unknown[0]!r} (known: {', '.join(known)})")


def read_control(folder: str | Path, n_motors: int) -> ClosedLoopSetup | None:
    """The controller setup of the run in ``folder`` (its ``control.toml``), or None for an open-loop run.

    Every key is checked: an unknown one, or a value out of its range (the
    one-line messages of :class:`flatarm.control.ControlSettings`), raises a
    :class:`flatarm.base.errors.MeasurementError` naming the file.
    """
    path = Path(folder) / CONTROL_FILE
    if not path.exists():
        return None
    doc = read_toml(path, error=MeasurementError)
    _unknown(str(path), doc, ("control", "limits"), "tables")
    table, limits = doc.get("control", {}), doc.get("limits", {})
    if not isinstance(table, dict) or not isinstance(limits, dict):
        raise MeasurementError(f"{path}: [control] and [limits] must be tables")
    _unknown(str(path), table, CONTROL_KEYS, "[control]")
    _unknown(str(path), limits, ("torque_nm",), "[limits]")
    counts = table.get("encoder_counts")
    if isinstance(counts, list):
        table = {**table, "encoder_counts": tuple(counts)}
    try:
        settings = ControlSettings(**table)
        limit = torque_limits(limits.get("torque_nm"), n_motors)
    except FlatarmError as exc:  # the settings' and limits' own one-line messages, named with the file
        raise MeasurementError(f"{path}: {exc}") from None
    return ClosedLoopSetup(settings, None if limit is None else tuple(limit.tolist()))


class HeldMotion:
    """A motion evaluable on its span, held at its last state after it (the model's closed loop, at rest)."""

    def __init__(self, motion):
        self._motion, self.plan, self.arm, self.t_end = motion, motion.plan, motion.arm, motion.t_end

    def q(self, t) -> np.ndarray:
        """Joint angles (N, n) at ``t`` (N,) >= 0 (rad)."""
        return self._motion.q(np.minimum(np.asarray(t, dtype=float), self.t_end))

    def theta(self, t) -> np.ndarray:
        """Absolute link angles (N, n) (rad)."""
        return np.cumsum(self.q(t), axis=1)

    def motor_torque(self, t) -> np.ndarray:
        """Motor torques (N, n_motors) the model applies (N m)."""
        return self._motion.motor_torque(np.minimum(np.asarray(t, dtype=float), self.t_end))


def model_motion(scenario, control: ClosedLoopSetup | None = None):
    """What the bench was driven with, on the model: the plan's closed form, or with ``control`` the model's
    closed loop on the scenario's (nominal) arm, held after :data:`MODEL_SPAN_S` past tf."""
    planned = plan(scenario)
    if control is None:
        return ClosedFormMotion(planned)
    controller = Controller(planned, control.settings, limits=control.torque_limit_nm)
    return HeldMotion(ClosedLoopMotion(planned, controller, t_after=MODEL_SPAN_S))


__all__ = ["CONTROL_FILE", "ClosedLoopSetup", "HeldMotion", "model_motion", "read_control"]
