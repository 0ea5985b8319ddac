"""Closed-loop bench runs: the controller in the synthetic loop, its settings beside the run, and the comparison
with the model's closed loop."""

import math

import numpy as np
import pytest

import flatarm
from flatarm import MeasurementError
from flatarm.analysis.evaluate import motion_swept_area
from flatarm.bench import load_run
from flatarm.bench.closed_loop import CONTROL_FILE, ClosedLoopSetup, HeldMotion, read_control
from flatarm.bench.comparison import compare_run
from flatarm.bench.runs import measured_joint_angles
from flatarm.bench.synthetic import synthesize
from flatarm.cli import main
from flatarm.control import ClosedLoopMotion, Controller, ControlSettings

#: The synthetic run's spring error (the default of ``synthesize``) and encoder (counts per revolution, Hz).
STIFFNESS_ERROR, COUNTS, RATE = 0.03, 5000, 1000.0
#: The camera's noise on the passive joint (rad): 0.5 px at 0.3 mm/px on markers 25-55 mm apart, a few mrad; the
#: held arm's measured deviation after tf must stay within it.
CAMERA_NOISE_RAD = 6e-3
#: The open loop on the same arm swings after tf (39 mrad rms measured over the 2 s recorded) at least this many
#: times more than the held closed loop (3.6 mrad, the camera's noise).
HOLD_GAIN = 5.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    setup = ClosedLoopSetup(ControlSettings(rate_hz=500.0, delay_samples=2), (0.2,))
    closed = synthesize(tmp_path_factory.mktemp("closed"), seed=3, closed_loop=setup)
    open_ = synthesize(tmp_path_factory.mktemp("open"), seed=3)
    return setup, closed, open_


def test_the_synthetic_run_is_the_controller_on_the_real_arm(runs, prototype):
    setup, closed, _ = runs
    plan = flatarm.plan(prototype)
    real = prototype.arm.with_spring((1 + STIFFNESS_ERROR) * prototype.arm.stiffness[0],
                                     damping=prototype.arm.damping[0])
    controller = Controller(plan, ControlSettings(rate_hz=500.0, delay_samples=2), limits=(0.2,))
    loop = ClosedLoopMotion(plan, controller, arm=real, t_after=2.0)
    lines = [ln for ln in (closed / "encoder.csv").read_text().splitlines() if not ln.startswith("#")][1:]
    rows = np.array([[float(x) for x in ln.split(",")] for ln in lines])
    expected = np.round(loop.q(rows[:, 0])[:, 0] / (2 * math.pi) * COUNTS)
    np.testing.assert_array_equal(rows[:, 1], expected)  # the recorded motor angle is the loop's, to the count
    assert read_control(closed, 1).to_document() == setup.to_document()  # written beside the run, read back
    assert not (runs[2] / CONTROL_FILE).exists() and read_control(runs[2], 1) is None


def test_compare_uses_the_models_closed_loop_and_the_loop_holds_the_arm_after_tf(runs, prototype):
    setup, closed, open_ = runs
    run = load_run(closed, interpolate_gaps=True)
    result = compare_run(run)
    plan = flatarm.plan(prototype)
    model = HeldMotion(ClosedLoopMotion(plan, Controller(plan, setup.settings, limits=(0.2,)), t_after=2.0))
    assert result["area_model_m2"] == motion_swept_area(prototype.arm, model).area  # the same computation
    assert result["closed_loop_rate_hz"] == 500.0
    assert result["after_tf_rms_measured_rad"] < CAMERA_NOISE_RAD  # the loop holds it: what is left is the camera
    assert result["after_tf_rms_model_rad"] < 1e-3  # the model's loop holds the nominal arm at its target
    t, q = measured_joint_angles(load_run(open_, interpolate_gaps=True))
    swing = np.sqrt(np.mean((q[t > prototype.tf, -1] - prototype.q_end[-1]) ** 2))
    assert swing > HOLD_GAIN * result["after_tf_rms_measured_rad"]  # the open loop on the same arm keeps swinging
    assert "after_tf_rms_measured_rad" not in compare_run(load_run(open_, interpolate_gaps=True)).summary()


def test_the_cli_makes_and_compares_a_closed_loop_run(tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert main(["experiment", "synth", "--closed-loop", "--rate", "800", "--encoder-counts", "4096", "--out",
                 str(out)]) == 0
    assert CONTROL_FILE in capsys.readouterr().out
    assert read_control(out, 1).settings.encoder_counts == 4096
    assert main(["experiment", "compare", str(out), "--interpolate-gaps", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["closed_loop_rate_hz"] == 800.0
    assert main(["experiment", "synth", "--rate", "800", "--out", str(tmp_path / "other")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--rate sets the controller of a closed-loop run: it needs --closed-loop" in err


@pytest.mark.parametrize(("text", "message"), [
    ("[control]\nrate = 1000.0\n", "control.toml [control]: unknown key 'rate' (known: rate_hz, delay_samples"),
    ("[control]\nrate_hz = -5.0\n", "control.toml: control.rate_hz = -5.0 must be a number in [0.001, 100000] Hz"),
    ("[limits]\ntorque_nm = [0.1, 0.2]\n", "control.toml: limits.torque_nm = [0.1, 0.2] must be one positive torque"),
    ("[gains]\n", "control.toml tables: unknown key 'gains'"),
])
def test_a_bad_control_file_is_one_line_naming_it(runs, tmp_path, capsys, text, message):
    import shutil

    folder = tmp_path / "bad"
    shutil.copytree(runs[1], folder)
    (folder / CONTROL_FILE).write_text(text)
    with pytest.raises(MeasurementError) as info:
        load_run(folder)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert main(["experiment", "compare", str(folder)]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_settings_a_control_file_cannot_carry_are_refused():
    with pytest.raises(flatarm.FlatarmError, match=r"control\.decay_rate_per_s is not one of the keys a run.s "):
        ClosedLoopSetup(ControlSettings(decay_rate_per_s=5.0))


def test_a_closed_loop_free_oscillation_is_refused(tmp_path):
    with pytest.raises(flatarm.FlatarmError, match="closed-loop or a free oscillation, not both"):
        synthesize(tmp_path / "x", free_deflection=0.1, closed_loop=ClosedLoopSetup(ControlSettings()))
    assert not (tmp_path / "x").exists()  # refused before any file is written
