"""``compare.json`` of ``flatarm experiment compare``."""

import json
from types import SimpleNamespace

from flatarm.files.bench_files import COMPARISON_FILE, comparison_figure_stem, write_comparisons


def test_one_summary_per_run_and_the_figure_names(tmp_path):
    runs = [SimpleNamespace(tf_s=tf, summary=lambda tf=tf: {"tf_s": tf, "area_error_pct": 1.5}) for tf in (0.6, 0.75)]
    path = write_comparisons(tmp_path / "out" / COMPARISON_FILE, runs)
    assert json.loads(path.read_text()) == [{"tf_s": 0.6, "area_error_pct": 1.5}, {"tf_s": 0.75, "area_error_pct": 1.5}]
    assert [comparison_figure_stem(r) for r in runs] == ["paths_tf0.60", "paths_tf0.75"]
