"""Feedback around the flat plan: a sampled-data controller and the closed-loop Motion.

The layer between the motion models (:mod:`flatarm.dynamics`) and geometry.
Its parts, each one job:

- :mod:`.settings`: :class:`ControlSettings`, the rate, delay, encoders,
  noise, settle tolerance and weights, checked;
- :mod:`.linearised`: the arm as the controller sees it (drive, linearised
  about the plan, held over a sample, delayed);
- :mod:`.gains`: the discrete LQR and its physical default weights;
- :mod:`.estimator`: quantised encoders and the Kalman filter;
- :mod:`.controller`: :class:`Controller`, the law that ties them;
- :mod:`.plant`: the real arm between samples (exact or integrated);
- :mod:`.closed_loop`: :class:`ClosedLoopMotion`, the loop as a Motion;
- :mod:`.settle`: settle time and tracking error of any motion.
"""

from ..dynamics.models import register_motion
from .closed_loop import CLOSED_LOOP_OPTIONS, ClosedLoopMotion
from .controller import Controller
from .settings import ControlSettings, ControlSettingsError
from .settle import settle_time, tracking_error

# The one place motions are chosen (dynamics.models) learns the closed loop from here, the layer above it.
register_motion("closed-loop", ClosedLoopMotion, new_options=CLOSED_LOOP_OPTIONS)

__all__ = ["CLOSED_LOOP_OPTIONS", "ClosedLoopMotion", "ControlSettings", "ControlSettingsError", "Controller",
           "settle_time", "tracking_error"]
