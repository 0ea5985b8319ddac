"""What every plan export shares: the provenance a file records, the check that a plan may leave flatarm, and
flatarm's joint names."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base.errors import FlatarmError
from ..dynamics.simulation import ClosedFormMotion


@dataclass(frozen=True)
class Provenance:
    """What a file says it holds: flatarm's version, the scenario's name and the model's (``Arm.name``)."""

    scenario: str
    model: str
    version: str

    def line(self, what: str) -> str:
        """One line ``flatarm <version>; scenario <name>; model <name>; <what>`` (whitespace folded)."""
        return " ".join(f"flatarm {self.version}; scenario {self.scenario}; model {self.model}; {what}".split())


def check_exportable(plan) -> None:
    """Raise :class:`FlatarmError` unless the plan's torques move the arm along the plan's own polynomials.

    True of the exact damping model (to rounding: 1e-13 rad on the paper arm); the paper model's torques
    (eq. 14-17) leave the arm off its plan, by an amount this measures at tf on the closed-form response.
    """
    if plan.damping_model == "exact":
        return

    off = float(np.max(np.abs(ClosedFormMotion(plan).q_end - plan.q_end)))
    raise FlatarmError(f"damping_model = {plan.damping_model!r}: the paper's first-order damper (eq. 14-17) gives "
                       f"torques that move the arm off the planned polynomials ({off:.3g} rad from the plan's end at "
                       "tf), so a trajectory file cannot hold the motion; plan with damping_model 'exact' "
                       "(--damping-model exact)")


def joint_names(n: int) -> list[str]:
    """``joint1`` .. ``jointN``: the joints' names in flatarm's model files."""
    return [f"joint{i + 1}" for i in range(n)]


__all__ = ["Provenance", "check_exportable", "joint_names"]
