"""Options every scenario command shares: --end-rad, --config with a model file."""

import json

import pytest

from flatarm import load_preset
from flatarm.cli import main
from flatarm.cli.common import Parser, add_scenario_options, scenario_from_args


def _args(*argv):
    parser = Parser(prog="test")
    add_scenario_options(parser)
    return parser.parse_args(list(argv))


def test_end_rad_replaces_the_scenarios_end():
    scenario = scenario_from_args(_args("--preset", "paper", "--end-rad", "1,-0.5,0"))
    assert scenario.q_end == (1.0, -0.5, 0.0)
    assert scenario.q_start == load_preset("paper").q_start


@pytest.mark.parametrize("value", ["1,2", "1,nan,0", "a,b,c"])
def test_a_bad_end_rad_is_one_line_exit_2(capsys, value):
    assert main(["simulate", "--end-rad", value, "--no-area"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--end-rad" in err[0] and "must be 3 finite joint angles" in err[0]


def test_a_model_file_moves_from_zero_to_end_rad_in_one_natural_period(tmp_path, capsys):
    from flatarm.files.sdf import write_model

    arm = load_preset("paper").arm
    path = write_model(tmp_path / "paper.sdf", arm)
    scenario = scenario_from_args(_args("--config", str(path), "--end-rad", "0.5,0.2,0"))
    assert scenario.q_start == (0.0, 0.0, 0.0) and scenario.q_end == (0.5, 0.2, 0.0)
    assert scenario.tf == pytest.approx(arm.natural_period, rel=1e-12)
    assert main(["simulate", "--config", str(path), "--end-rad", "0.5,0.2,0", "--no-area", "--json"]) == 0
    assert max(map(abs, json.loads(capsys.readouterr().out)["final_joint_error_rad"])) < 1e-9
