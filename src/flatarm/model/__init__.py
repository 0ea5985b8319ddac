"""What an arm is: links, springs, dampers and outlines (:mod:`.arm`), its kinematics, limits and quantities."""

from ..base.deprecation import moved_names
from .arm import Arm, LinkMass, Outline

__all__ = ["Arm", "LinkMass", "Outline"]
__getattr__ = moved_names(__name__, "flatarm.model.arm")
