"""What ``flatarm experiment compare --out`` writes as data: the comparison of every run, as JSON.

The path figures beside it are drawn by :func:`flatarm.drawing.results.comparison_figure`; the identified
scenario of ``experiment identify --write-scenario`` is :func:`flatarm.files.design_file.write_identified_scenario`.
"""

from __future__ import annotations

from pathlib import Path

from ..base.io import write_json

#: File of ``flatarm experiment compare --out``: one summary per run.
COMPARISON_FILE = "compare.json"


def comparison_figure_stem(comparison) -> str:
    """The name (without suffix) of a run's path figure: ``paths_tf0.60`` for tf = 0.6 s."""
    return f"paths_tf{comparison.tf_s:.2f}"


def write_comparisons(path: str | Path, comparisons) -> Path:
    """Every run's comparison (:class:`flatarm.bench.records.Comparison`) as a JSON list of its summaries.

    Returns
    -------
    Path
        The file written (atomically).
    """
    return write_json(path, [c.summary() for c in comparisons])


__all__ = ["COMPARISON_FILE", "comparison_figure_stem", "write_comparisons"]
