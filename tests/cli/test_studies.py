"""``flatarm paper``, ``map`` and ``study run``: the checkpoint interval is checked and reaches the batch run."""

import pytest

from flatarm.cli import main
from flatarm.cli.studies import MAX_CHECKPOINT_S

STUDY = '[study]\nscenario = "paper"\noutputs = ["torque_cost"]\n[parameters]\ntf = [0.5, 0.6]\n'


def _commands(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(STUDY)
    return {"study run": (["study", "run", str(study)], tmp_path / "s.nc"),
            "map": (["map", "--tf", "0.5:0.6:2", "--period", "0.7:0.8:2"], tmp_path / "m.nc"),
            "paper": (["paper", "--quick"], tmp_path / "paper")}


@pytest.mark.parametrize("command", ["study run", "map", "paper"])
@pytest.mark.parametrize("value", ["nan", "inf", "-1", "-inf", "1e9"])
def test_checkpoint_outside_its_range_is_refused_before_any_work(tmp_path, capsys, command, value):
    """Issue 19: NaN or inf never rewrote the file before the end (``elapsed >= nan`` is False), -1 meant nothing."""
    argv, out = _commands(tmp_path)[command]
    assert main(argv + ["--out", str(out), "--workers", "1", "--quiet", "--checkpoint", value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"flatarm: error: --checkpoint = {float(value)!r} must be seconds in [0, {MAX_CHECKPOINT_S:g}] "
                   "between rewrites of the result file (0: after every chunk)"]
    assert not out.exists()


def test_paper_passes_its_checkpoint_to_the_map(tmp_path, monkeypatch):
    """The paper's --checkpoint was taken and ignored: its map rewrote every 1 s whatever was given."""
    import flatarm.paper
    import flatarm.paper.studies

    seen = {}
    monkeypatch.setattr(flatarm.paper, "reproduce_paper", lambda out, **kw: seen.update(kw) or out)
    assert main(["paper", "--quick", "--out", str(tmp_path), "--quiet", "--checkpoint", "7.5"]) == 0
    assert seen["write_every"] == 7.5

    def run_study(study, out, **kw):
        seen["run_study"] = kw["write_every"]
        raise KeyboardInterrupt  # stop here: the pass-through is what is checked

    monkeypatch.setattr(flatarm.paper.studies, "run_study", run_study)
    with pytest.raises(KeyboardInterrupt):
        flatarm.paper.studies.period_time_map(flatarm.load_preset("paper"), (0.5, 0.6), (0.7, 0.8),
                                              out=tmp_path / "m.nc", write_every=7.5)
    assert seen["run_study"] == 7.5
