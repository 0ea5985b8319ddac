"""``flatarm export-plan``: every format written from the scenario options, bad values one line and exit 2."""

import numpy as np
import pytest

import flatarm
from flatarm import __version__, load_preset
from flatarm.cli import main
from flatarm.dynamics.gravity import drive_torque
from flatarm.files.scenario_file import scenario_to_toml

#: The CSV's 12 significant digits (relative).
CSV_RTOL = 5e-12


def run(capsys, *argv):
    status = main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.mark.parametrize("fmt, first", [("csv", "# flatarm"), ("ros2-yaml", "# flatarm"), ("c", "/* flatarm"),
                                        ("poly5", "# flatarm")])
def test_every_text_format_is_written_with_its_provenance(capsys, tmp_path, fmt, first):
    out = tmp_path / f"plan.{fmt}"
    status, stdout, err = run(capsys, "export-plan", "--preset", "prototype", "--format", fmt, "--out", str(out))
    assert (status, err) == (0, "") and stdout.strip() == f"wrote {out}"
    assert out.read_text().startswith(f"{first} {__version__}; scenario prototype; model prototype;")


def test_mcap_is_written(capsys, tmp_path):
    from mcap.reader import make_reader

    out = tmp_path / "plan.mcap"
    assert run(capsys, "export-plan", "--format", "mcap", "--rate", "50", "--out", str(out))[0] == 0
    with out.open("rb") as stream:
        (_, _, message), = make_reader(stream).iter_messages()
    assert len(message.data) > 100


def test_the_options_reach_the_plan_and_a_vertical_scenario_its_gravity(capsys, tmp_path, vertical_paper):
    """--tf and --rate change the samples; a vertical scenario's torques hold the arm against gravity."""
    config = tmp_path / "vertical.toml"
    config.write_text(scenario_to_toml(vertical_paper))
    out = tmp_path / "plan.csv"
    status, _, err = run(capsys, "export-plan", "--config", str(config), "--tf", "0.7", "--rate", "40", "--format",
                         "csv", "--out", str(out))
    assert (status, err) == (0, "")
    data = np.loadtxt(out, delimiter=",", comments="#", skiprows=out.read_text().count("# ") + 1)
    plan = flatarm.plan(vertical_paper.with_changes(tf=0.7))
    assert data.shape == (29, 1 + 3 * 3 + 2) and data[-1, 0] == 0.7
    want = drive_torque(plan, g=vertical_paper.gravity_m_s2, links=vertical_paper.arm.links)(data[:, 0])
    assert np.all(np.abs(data[:, -2:] - want) <= CSV_RTOL * np.abs(want))
    assert np.abs(want[0, 0]) > 0.1  # gravity's holding torque at the start: what a file without it would miss


@pytest.mark.parametrize("argv, message", [
    (["--format", "csv", "--rate", "0"], "rate = 0.0 Hz must be in (0, 166667] Hz"),
    (["--format", "ros2-yaml", "--rate", "-5"], "rate = -5.0 Hz must be in (0, 166667] Hz"),
    (["--format", "mcap", "--rate", "1e9"], "rate = 1000000000.0 Hz must be in (0, 166667] Hz"),
    (["--format", "csv", "--rate", "nan"], "rate = nan Hz"),
    (["--format", "c", "--rate", "100"], "--rate applies to the sampled formats csv, ros2-yaml, mcap"),
    (["--format", "csv", "--tolerance", "1e-6"], "--tolerance applies to --format poly5"),
    (["--format", "poly5", "--tolerance", "1"], "tolerance = 1.0 rad must be in [1e-12, 0.01] rad"),
    (["--format", "xml"], "argument --format: invalid choice: 'xml'"),
    (["--format", "c", "--damping-model", "paper"], "damping_model = 'paper'"),
])
def test_bad_values_are_one_line_and_exit_2(capsys, tmp_path, argv, message):
    out = tmp_path / "plan"
    status, stdout, err = run(capsys, "export-plan", *argv, "--out", str(out))
    assert status == 2 and stdout == "" and err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_an_unwritable_path_is_one_line_and_exit_2(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    for out in (blocker / "plan.h", tmp_path):  # under a file; a directory
        status, _, err = run(capsys, "export-plan", "--format", "c", "--out", str(out))
        assert status == 2 and err.count("\n") == 1 and str(out) in err


def test_joint_torques_the_plan_ignores_are_warned_about(capsys, tmp_path):
    config = tmp_path / "friction.toml"
    config.write_text(scenario_to_toml(load_preset("prototype")).replace("[spring]\n",
                                                                         "[spring]\ncoulomb_friction_nm = 1e-4\n"))
    status, _, err = run(capsys, "export-plan", "--config", str(config), "--format", "csv", "--out",
                         str(tmp_path / "p.csv"))
    assert status == 0 and "warning: the scenario's joint torques (coulomb_friction) are not in the plan" in err
