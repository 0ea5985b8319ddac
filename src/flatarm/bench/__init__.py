"""The bench: drive profiles out, measured runs in, the model checked against them.

Modules, one job each:

- :func:`drive_profile` (from :mod:`flatarm.files.drive_profile`): torque (and motor current) profiles at a
  drive's sample rate.
- :mod:`.camera`: camera calibration, pixels to the work cell.
- :mod:`.readers`: encoder and marker-track CSV readers.
- :mod:`.pose`: a link's pose from its markers (rigid fit).
- :mod:`.clock`: camera-to-trigger clock alignment.
- :mod:`.checks`: plausibility checks and repairs of a run.
- :mod:`.runs`: a run folder read and checked (:class:`Run`).
- :mod:`.comparison`: measured against modelled paths and areas.
- :mod:`.identification`: spring and damper fitted with honest uncertainties.
- :mod:`.records`: the results as frozen records (:class:`Comparison`, :class:`Identification`).
- :mod:`.synthetic`: synthetic runs of any one-motor scenario, with their truth.
"""

from ..files.drive_profile import drive_profile
from .camera import Calibration, read_calibration
from .comparison import compare_folder_runs, compare_run
from .identification import IdentificationError, identify_run
from .readers import MarkerTrack, read_encoder, read_markers
from .records import Comparison, Identification
from .runs import Run, find_runs, load_run, measured_joint_angles
from .synthetic import synthesize

__all__ = ["Calibration", "Comparison", "Identification", "IdentificationError", "MarkerTrack", "Run",
           "compare_folder_runs", "compare_run", "drive_profile", "find_runs", "identify_run", "load_run",
           "measured_joint_angles", "read_calibration", "read_encoder", "read_markers", "synthesize"]
