"""The paper reproduced: its studies computed, its tables as DataFrames, its figures and a report.

- :mod:`.reference`: the paper's printed values and the grids of its studies.
- :mod:`.studies`: the studies as Datasets (stiffness, motion time, the map, the prototype, Table 2, sampling).
- :mod:`.compute`: every study run and saved under ``OUT/data`` (:func:`compute_paper`), or reloaded.
- :mod:`.tables`: Tables 2-6 and the sampling check as pandas DataFrames.
- :mod:`.report`: figures (drawn by :mod:`flatarm.drawing.paper`) and ``report.html`` from a Jinja2 template.
"""

from .compute import PaperData, compute_paper, load_paper_data
from .reference import PAPER
from .report import reproduce_paper, write_report
from .tables import paper_tables

__all__ = ["PAPER", "PaperData", "compute_paper", "load_paper_data", "paper_tables", "reproduce_paper",
           "write_report"]
