"""``flatarm control``: the closed loop's figures per real arm beside the open loop's; bad settings in one line."""

import json

import pytest

from flatarm.cli import build_parser, main
from flatarm.cli.control import _scenario
from flatarm.files.scenario_file import load_scenario, preset_path

#: The issue's motors (N m): the paper preset has no [limits] of its own.
LIMITS = "0.7,0.3"


def run(capsys, *argv):
    status = main(list(argv))
    out = capsys.readouterr()
    return status, out.out, out.err


def refusal(capsys, *argv) -> str:
    status, _, err = run(capsys, *argv)
    assert status == 2 and "Traceback" not in err and err.count("\n") == 1, err  # one line, exit 2
    return err


def test_the_goal_of_issue_21_within_the_limits(capsys):
    status, out, _ = run(capsys, "control", "--preset", "paper", "--torque-limit", LIMITS,
                         "--stiffness-error=-0.3:0.3:7", "--no-area", "--json")
    summary = json.loads(out)
    assert status == 0 and len(summary["settle_time_s"]) == 7
    assert all(t is not None and t <= 0.3 for t in summary["settle_time_s"])
    assert all(t > 20.0 for e, t in zip(summary["stiffness_error"], summary["open_loop_settle_time_s"], strict=True)
               if abs(e) > 0.05)  # the open loop beside it: about 26 s at +-30 %
    assert all(p <= lim * (1 + 1e-9) for peaks in summary["peak_torque_nm"] for p, lim in zip(peaks, (0.7, 0.3),
                                                                                                strict=True))
    assert summary["within_torque_limit"] is True and summary["torque_limit_nm"] == [0.7, 0.3]
    for key in ("tracking_error_rad", "swept_area_m2", "open_loop_tracking_error_rad", "open_loop_peak_torque_nm"):
        assert len(summary[key]) == 7, key


def test_the_table_and_the_damping_errors(capsys):
    status, out, _ = run(capsys, "control", "--torque-limit", LIMITS, "--damping-error=-0.5:1.0:2", "--no-area",
                         "--t-after", "0.5")
    lines = out.splitlines()
    assert status == 0 and lines[0].startswith("paper: flat plan, torque drive, controller at 1000 Hz, delay 1")
    assert lines[2].startswith("c     -50.0% |") and lines[3].startswith("c    +100.0% |")
    assert lines[-1].startswith("worst settle time: closed loop")


def test_the_files_and_figures_written(tmp_path, capsys):
    status, out, _ = run(capsys, "control", "--torque-limit", LIMITS, "--stiffness-error=0:0:1", "--no-area",
                         "--t-after", "0.3", "--out", str(tmp_path / "run"))
    assert status == 0 and "wrote" in out
    for name in ("gains.csv", "drive.csv", "observer.csv", "summary.json", "settle_time.png", "settling.png"):
        assert (tmp_path / "run" / name).stat().st_size > 0, name
    err = refusal(capsys, "control", "--stiffness-error=0:0:1", "--no-area", "--out", str(tmp_path / "run"))
    assert "exists and is not empty" in err


def test_the_options_are_the_files_control_keys(tmp_path):
    """--rate, --delay-samples and --encoder-counts set the scenario's [control] as its keys do."""
    path = tmp_path / "s.toml"
    path.write_text(preset_path("paper").read_text() + "\n[control]\nrate_hz = 500.0\ndelay_samples = 2\n"
                    "encoder_counts = [4096, 4096, 8192]\n")
    args = build_parser().parse_args(["control", "--rate", "500", "--delay-samples", "2", "--encoder-counts",
                                      "4096,4096,8192"])
    from_options, from_file = _scenario(args), load_scenario(path)
    assert from_options.control == from_file.control and from_options.control.encoder_counts == (4096, 4096, 8192)


@pytest.mark.parametrize("argv, message", [
    (["--rate", "2"], r"--rate = 2 must be in \[2.83882, 100000\] Hz: at least twice the highest natural frequency"),
    (["--rate", "0"], r"--rate = 0.0 must be a number in \[0.001, 100000\] Hz"),
    (["--delay-samples", "-1"], r"--delay-samples = -1 must be an integer in \[0, 100\] \(samples\)"),
    (["--encoder-counts", "0"], r"--encoder-counts = 0 must be an integer in \[1, 2147483648\]"),
    (["--encoder-counts", "1.5"], r"--encoder-counts = '1.5' must be integers in \[1, 2147483648\]"),
    (["--encoder-counts", "4096,4096"], r"--encoder-counts = \[4096, 4096\] must be one count or one per joint \(3\)"),
    (["--stiffness-error=-1.2:0:3"], r"stiffness error = -1.2 must be finite and > -1"),
    (["--stiffness-error=-0.3:0.3:500"], r"--stiffness-error = '-0.3:0.3:500': N = 500 must be in \[1, 201\]"),
    (["--drive", "servo"], r"--drive servo needs --servo-gains KP,KD"),
    (["--servo-gains", "1,0.1"], r"--servo-gains needs --drive servo"),
])
def test_bad_values_are_one_line_and_exit_2(capsys, argv, message):
    import re

    assert re.search(message, refusal(capsys, "control", "--no-area", *argv))


@pytest.mark.parametrize("table, message", [
    ("rate_hz = 2.0", r"s.toml \[control\]: rate_hz = 2 must be in \[2.83882, 100000\] Hz: at least twice"),
    ("delay_samples = -1", r"s.toml \[control\]: delay_samples = -1 must be an integer in \[0, 100\]"),
    ("encoder_counts = 0", r"s.toml \[control\]: encoder_counts = 0 must be an integer in \[1, 2147483648\]"),
    ("[control.weights]\nstate = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\ntorque = [1.0, 0.0]",
     r"s.toml \[control\]: weights.torque has smallest eigenvalue 0: it must be positive definite"),
    ("[control.weights]\nstate = [1.0, 1.0, 1.0, 1.0, 1.0, -1.0]\ntorque = [1.0, 1.0]",
     r"s.toml \[control\]: weights.state has smallest eigenvalue -1: it must be positive semi-definite"),
])
def test_bad_control_tables_are_one_line_and_exit_2(tmp_path, capsys, table, message):
    import re

    path = tmp_path / "s.toml"
    path.write_text(preset_path("paper").read_text() + "\n[control]\n" + table + "\n")
    assert re.search(message, refusal(capsys, "control", "--config", str(path), "--no-area"))
