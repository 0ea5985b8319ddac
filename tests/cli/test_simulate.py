"""``flatarm simulate``: the options of the registry reach the scenario, and the library chooses the motion model."""

import json

import pytest

from flatarm import evaluate
from flatarm.cli import main
from flatarm.files.scenario_file import scenario_to_toml

#: Two runs of the same deterministic ODE: equal to the last digit.
SAME = 0.0


def run_json(capsys, *argv) -> dict:
    assert main(["simulate", "--json", "--no-area", *argv]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("option, key, value", [("--coulomb-friction", "coulomb_friction_nm", 2e-4),
                                                ("--stiffening", "stiffening_per_rad2", 0.5),
                                                ("--stops", "stops_rad", 1.0)])
def test_a_joint_torque_option_is_the_scenario_files_key(capsys, tmp_path, paper, option, key, value):
    """The option sets the scenario's joint torque as the ``[spring]`` key does; the library then runs the ODE."""
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(paper).replace("[spring]\n", f"[spring]\n{key} = {value}\n", 1))
    by_option, by_file = run_json(capsys, option, repr(value)), run_json(capsys, "--config", str(path))
    by_file["scenario"] = by_option["scenario"]
    assert by_option == by_file
    linear = run_json(capsys)
    assert by_option["max_abs_passive_rad"] != linear["max_abs_passive_rad"]  # the torque did act


def test_friction_runs_the_ode_chosen_by_the_library(capsys, paper):
    """The CLI no longer maps friction to 'ode': evaluate does, as for a scenario file's friction."""
    from dataclasses import replace

    friction = replace(paper, joint_torques=(("coulomb_friction", (("torque_nm", 2e-4),)),))
    library = evaluate(friction, area=False)
    assert library.motion.method == "ode"
    out = run_json(capsys, "--coulomb-friction", "2e-4")
    assert out["final_passive_offset_rad"] == library.summary()["final_passive_offset_rad"]
    assert abs(out["final_passive_offset_rad"][0]) > 1e-3  # friction leaves the passive joint off its rest angle


@pytest.mark.parametrize("argv, message", [
    (["--drive", "servo", "--coulomb-friction", "2e-4"], "motion = 'servo' cannot honour joint torques"),
    (["--motion", "servo", "--stops", "1"], "motion = 'servo' cannot honour joint torques"),
    (["--drive", "servo", "--motion", "closed-form"], "--drive servo is its own motion model"),
    (["--linear-range", "-1"], "--linear-range"),
    (["--motion", "euler"], "argument --motion: invalid choice: 'euler' (choose from 'closed-form', 'ode', 'servo'"),
])
def test_what_cannot_be_honoured_is_refused_in_one_line(capsys, argv, message):
    assert main(["simulate", "--no-area", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_the_linear_range_option_warns_beyond_it(capsys):
    summary = run_json(capsys, "--linear-range", "0.1")
    assert summary["max_abs_passive_rad"] > 0.1
    assert main(["simulate", "--no-area", "--linear-range", "0.1"]) == 0
    assert "beyond the spring's linear range 0.100 rad" in capsys.readouterr().err


def test_animate_compares_the_closed_loop_on_a_soft_spring_side_by_side(capsys, tmp_path):
    """``--compare closed-loop``: the open and the closed loop on one clock, on a spring 30 % soft; the closed loop
    settles within the issue's 0.3 s, the open loop not within the span shown."""
    from PIL import Image

    out = tmp_path / "loops.gif"
    assert main(["animate", "--compare", "closed-loop", "--stiffness-error", "-0.3", "--t-after", "0.4", "--fps", "5",
                 "--speed", "1", "--width", "480", "--height", "260", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    gif = Image.open(out)
    assert gif.n_frames == round((0.6 + 0.4) * 5) + 1 and gif.size == (960, 260)  # two panels on one clock
    closed = float(printed.split("closed loop (")[1].split("settles in ")[1].split(" s")[0])
    assert closed < 0.3 and "open loop (torque drive, real spring -30%): settles in 26.3 s" in printed
    assert main(["animate", "--compare", "closed-loop", "--stiffness-error", "-2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "stiffness error = -2.0 must be a relative error in [-0.9, 9]" in err
