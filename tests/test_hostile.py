"""Hostile but fair input, by class: every case is a correct result or exit status 2 with one clear line.

Classes (the prefix of each test's name; ``tools/reliability_report.py``
counts them into RELIABILITY.md): ``numeric`` (CLI numbers at the edges),
``range`` (valid ranges derived from physics and memory), ``path`` (files
that cannot be written or read), ``file`` (scenario, study and obstacle
files), ``bench`` (measured-run files), ``api`` (the library's array
inputs).  Interruption and concurrency live in ``test_batch.py``
(``test_kill_*``, ``test_second_writer*``).
"""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from flatarm.base.errors import FlatarmError
from flatarm.cli import main
from flatarm.files.drive_profile import DRIVE_SAMPLES

#: Numbers at the edges a hostile user types.
EDGE = [0.0, -1.0, -0.0, math.nan, math.inf, -math.inf, 1e-300, 1e300, 1e-8, 1e8, 5e-324]
edge_numbers = st.sampled_from(EDGE) | st.floats(allow_nan=True, allow_infinity=True, width=64)
#: The paper preset's motion time (s), and the drive rate above which an export is too long for this file (Hz).
PAPER_TF_S = 0.6
CHEAP_RATE_HZ = 1e5
FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def run(capsys, *argv):
    """Exit status, stdout and stderr of ``flatarm ARGV`` in-process."""
    status = main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


def assert_clear_error(status, err, *names):
    """Exit 2 and exactly one line ``flatarm: error: ...`` naming one of ``names``."""
    lines = [line for line in err.strip().splitlines() if not line.startswith("flatarm: warning:")]
    assert status == 2, err
    assert len(lines) == 1 and lines[0].startswith("flatarm: error: "), err
    assert any(n in lines[0] for n in names), lines[0]
    assert "Traceback" not in err


def assert_correct_simulation(out: str):
    """A JSON summary with finite numbers, ending at the target (the exact model's promise)."""
    summary = json.loads(out)
    flat = [v for v in summary.values() if isinstance(v, (int, float))]
    flat += [x for v in summary.values() if isinstance(v, list) for x in v]
    assert all(math.isfinite(x) for x in flat if isinstance(x, float))
    swing = max(summary["max_abs_q3_rad"], 1.0)
    assert max(map(abs, summary["final_joint_error_rad"])) <= 1e-6 * swing


# ---------------------------------------------------------------------------
# numeric: CLI numbers at the edges

SIMULATE_FLAGS = {"--k3": ("stiffness", "k = ", "natural periods"), "--tf": ("tf = ", "natural periods"),
                  "--zeta": ("damping_ratio",), "--c3": ("damping",), "--period": ("period", "natural periods"),
                  "--t-after": ("t_after",)}


@pytest.mark.parametrize("flag", sorted(SIMULATE_FLAGS))
@FAST
@given(value=edge_numbers)
def test_numeric_simulate_flags(capsys, flag, value):
    status, out, err = run(capsys, "simulate", "--json", "--no-area", flag, repr(value))
    if status == 0:
        assert_correct_simulation(out)
    else:
        assert_clear_error(status, err, *SIMULATE_FLAGS[flag])


@pytest.mark.parametrize("flag, name", [("--coulomb-friction", "coulomb_friction"), ("--stiffening", "stiffening")])
@pytest.mark.parametrize("value", [0.0, 2e-4, 0.1, -1.0, math.nan, math.inf, 1e-300, 1e300])
def test_numeric_nonlinear_joint_flags(capsys, flag, name, value):
    status, out, err = run(capsys, "simulate", "--json", "--no-area", flag, repr(value))
    if status == 0:
        summary = json.loads(out)
        assert all(math.isfinite(x) for x in summary["final_joint_error_rad"])
    else:
        assert_clear_error(status, err, name, "too stiff")


@FAST
@given(value=st.sampled_from([0, 1, -5, 2, 3, 10 ** 9, 10 ** 12]))
def test_numeric_samples(capsys, value):
    status, out, err = run(capsys, "simulate", "--json", "--no-area", "--samples", value)
    if status == 0:
        assert_correct_simulation(out)
    else:
        assert_clear_error(status, err, "samples = ")


@FAST
@given(value=edge_numbers)
def test_numeric_area_rtol(capsys, value):
    status, out, err = run(capsys, "area", "--json", "--rtol", repr(value))
    if status == 0:
        assert 0.13 < json.loads(out)["swept_area_m2"] < 0.17
    else:
        assert_clear_error(status, err, "rtol = ", "did not converge", "samples per link")


@pytest.mark.parametrize("flag", ["--rate", "--torque-constant", "--gear-ratio"])
@FAST
@given(value=edge_numbers)
def test_numeric_export_torques(capsys, tmp_path, flag, value):
    # a valid rate writes rate * tf rows: one drawn between 1e5 Hz and the cap would write up to 10^7 rows (over a
    # minute of CSV), so those draws are left out; the cap's edges: tests/files/test_drive_profile.py
    assume(flag != "--rate" or not CHEAP_RATE_HZ < value <= DRIVE_SAMPLES[1] / PAPER_TF_S)
    extra = ["--torque-constant", "0.05"] if flag == "--gear-ratio" else []
    status, _out, err = run(capsys, "export-torques", flag, repr(value), *extra, "--out", tmp_path / "d.csv")
    if status == 0:
        from flatarm.base.io import read_csv_table

        data = read_csv_table(tmp_path / "d.csv").data
        assert np.all(np.isfinite(data)) and data[0, 0] == 0.0 and data[-1, 0] >= 0.6 - 1e-12
        assert len(data) >= 10
    else:
        assert_clear_error(status, err, flag.lstrip("-").replace("-", "_") + " = ")


def test_numeric_json_is_strict(capsys):
    """--json printed Infinity or NaN (not JSON): a closed trajectory's undefined reduction is null."""
    from flatarm.base.io import to_json

    assert json.loads(to_json({"a": math.nan, "b": [math.inf, 1.0]})) == {"a": None, "b": [None, 1.0]}


# ---------------------------------------------------------------------------
# range: valid ranges derived from physics and memory

@pytest.mark.parametrize("argv, names", [
    (["--k3", "1e-300"], ("stiffness[0] = 1e-300 must be in [1e-100, 1e+100] N m/rad",)),
    (["--k3", "1e200"], ("stiffness[0] = 1e+200 must be in [1e-100, 1e+100] N m/rad",)),
    (["--k3", "1e-60"], ("natural periods", "stiffness in [")),
    (["--tf", "1e300"], ("natural periods", "tf in [")),
    (["--c3", "0.3"], ("damping = [0.3]", "damping ratio must be in [0, 1)")),
    (["--c3", "inf"], ("damping[0] = inf",)),
    (["--samples", "100000000"], ("samples = 100000000 must be an integer in [2,",)),
    (["--t-after", "1e300"], ("t_after = ", "natural periods past the motion")),
])
def test_range_refused_with_the_range(capsys, argv, names):
    status, _, err = run(capsys, "simulate", "--json", "--no-area", *argv)
    assert_clear_error(status, err, *names)


@pytest.mark.parametrize("argv", [["--c3", "5e-4"], ["--k3", "1e-8"], ["--tf", "200"], ["--zeta", "0.99"]])
def test_range_edge_of_the_valid_range_is_right(capsys, argv):
    """Issue 9: --k3 1e-8 ended 8 rad off with exit 0; inside the range every motion is right."""
    status, out, err = run(capsys, "simulate", "--json", "--no-area", *argv)
    assert status == 0, err
    assert_correct_simulation(out)


def test_range_swept_area_samples_name_rtol(capsys):
    status, _, err = run(capsys, "area", "--json", "--rtol", "1e-12")
    assert_clear_error(status, err, "rtol")


# ---------------------------------------------------------------------------
# path: files that cannot be written or read

@pytest.mark.parametrize("argv", [
    ["export-torques", "--out", "/proc/flatarm/x.csv"],
    ["export-torques", "--out", "{tmp}"],
    ["simulate", "--out", "/proc/flatarm"],
    ["map", "--tf", "0.5:0.6:2", "--period", "0.7:0.8:2", "--out", "/proc/flatarm/m.nc"],
    ["simulate", "--config", "{tmp}/missing.toml"],
    ["simulate", "--obstacles", "{tmp}/missing.toml", "--no-area"],
    ["study", "plot", "{tmp}/missing.nc"],
    ["experiment", "compare", "{tmp}"],
])
def test_path_unwritable_or_missing(capsys, tmp_path, argv):
    status, _, err = run(capsys, *[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert_clear_error(status, err, "/proc/flatarm", str(tmp_path))


def test_path_synth_refuses_to_overwrite(capsys, tmp_path):
    (tmp_path / "run.toml").write_text("")
    status, _, err = run(capsys, "experiment", "synth", "--out", tmp_path)
    assert_clear_error(status, err, "--overwrite")


# ---------------------------------------------------------------------------
# file: scenario, study and obstacle files

SCENARIO = """name = "t"
[arm]
inertias_kg_m2 = [9.8e-3, 5.3e-4, 3.5e-5]
lengths_m = [0.13, 0.13, 0.08]
[spring]
stiffness_nm_per_rad = {k}
damping_ratio = 0.03
[motion]
tf_s = {tf}
start_rad = [0.0, -1.0, 0.0]
end_rad = [3.0, 0.7, 0.0]
"""

toml_values = st.sampled_from(["0", "-1", "nan", "inf", "1e-300", "1e300", '"x"', "true", "[]", "[1, 2]", "{}"])


@FAST
@given(k=toml_values, tf=toml_values)
def test_file_scenario_values(capsys, tmp_path, k, tf):
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO.format(k=k, tf=tf))
    status, out, err = run(capsys, "simulate", "--config", path, "--json", "--no-area")
    if status == 0:
        assert_correct_simulation(out)
    else:
        assert_clear_error(status, err, str(path))


@pytest.mark.parametrize("text", [
    "[study]\nscenario = 'paper'\n[parameters]\n",
    "[study]\nrtol = 0\n[parameters]\ntf = [0.5]\n",
    "[study]\nchunk_size = true\n[parameters]\ntf = [0.5]\n",
    "[study]\noutputs = ['nope']\n[parameters]\ntf = [0.5]\n",
    "[parameters]\ntf = {start = 0.5, stop = 0.6, num = 0}\n",
    "[parameters]\ntf = ['a']\n",
    "[parameters]\nk3 = [1e-3]\nT = [0.5]\n",
    "[parameters]\nlength_9 = [0.1]\n",
    "[parameters]\nq_end = [[1.0]]\n",
    "not toml [",
])
def test_file_study_refused(capsys, tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    status, _, err = run(capsys, "study", "run", path, "--out", tmp_path / "s.nc", "--workers", "1", "--quiet")
    assert_clear_error(status, err, str(path), "rtol", "chunk_size", "output", "parameter")


@pytest.mark.parametrize("polygon", ["[[0, 0], [1, 0]]", "[[0, 0], [1, 1], [1, 0], [0, 1]]",
                                     "[[0, 0], [1, nan], [0, 1]]",
                                     "'box'"])
def test_file_obstacles_refused(capsys, tmp_path, polygon):
    path = tmp_path / "o.toml"
    path.write_text(f"[[obstacles]]\npolygon_m = {polygon}\n")
    status, _, err = run(capsys, "simulate", "--obstacles", path, "--no-area")
    assert_clear_error(status, err, str(path), "obstacle")


def test_file_study_points_failed_do_not_stop_it(capsys, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[study]\noutputs = ['torque_cost']\n[parameters]\ntf = [0.6, 1e300]\n")
    status, out, _err = run(capsys, "study", "run", path, "--out", tmp_path / "s.nc", "--workers", "1")
    assert status == 0 and "1 failed" in out


# ---------------------------------------------------------------------------
# bench: measured-run files

def _copy_run(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


def _edit_csv(path, edit):
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")


def test_bench_units_are_honoured(synthetic_run, tmp_path):
    """Issue 9: 'angle [deg]' was read as radians, 't [ms]' as seconds."""
    from flatarm.bench import load_run

    ref = load_run(synthetic_run, interpolate_gaps=True)
    run = _copy_run(synthetic_run, tmp_path / "r")

    def to_ms(lines):
        out = []
        for line in lines:
            if line.startswith("#") or line.startswith("t"):
                out.append(line.replace("t [s]", "t [ms]"))
            else:
                cells = line.split(",")
                out.append(",".join([repr(float(cells[0]) * 1e3)] + cells[1:]))
        return out

    _edit_csv(run / "encoder.csv", to_ms)
    _edit_csv(run / "markers.csv", to_ms)
    got = load_run(run, interpolate_gaps=True)
    np.testing.assert_allclose(got.t_enc, ref.t_enc, rtol=1e-12)
    assert got.camera_offset == pytest.approx(ref.camera_offset, abs=1e-9)


@pytest.mark.parametrize("header, match", [("t [min],counts", "unknown unit 'min'"),
                                           ("t [rad],counts", "is in [rad], which is not a time unit")])
def test_bench_bad_units(synthetic_run, tmp_path, header, match):
    from flatarm.base.errors import MeasurementError
    from flatarm.bench import load_run

    run = _copy_run(synthetic_run, tmp_path / "r")
    _edit_csv(run / "encoder.csv", lambda lines: [header if line.startswith("t [s]") else line for line in lines])
    with pytest.raises(MeasurementError, match=match.replace("[", r"\[").replace("]", r"\]")):
        load_run(run, interpolate_gaps=True)


def _replace_value(lines, row, col, value):
    data = [i for i, line in enumerate(lines) if line and not line.startswith("#")][1:]
    cells = lines[data[row]].split(",")
    cells[col] = value
    lines[data[row]] = ",".join(cells)
    return lines


def test_bench_marker_outlier_is_dropped(synthetic_run, tmp_path):
    """Issue 9: a 99999 px marker outlier passed unnoticed."""
    from flatarm.bench import load_run

    run = _copy_run(synthetic_run, tmp_path / "r")
    _edit_csv(run / "markers.csv", lambda lines: _replace_value(lines, 40, 1, "99999"))
    got = load_run(run, interpolate_gaps=True)
    assert got.outlier_frames == 1


def test_bench_swapped_columns_refused(synthetic_run, tmp_path):
    from flatarm.base.errors import MeasurementError
    from flatarm.bench import load_run

    run = _copy_run(synthetic_run, tmp_path / "r")
    _edit_csv(run / "markers.csv", lambda lines: [line.replace("m1_u [px],m1_v [px]", "m1_v [px],m1_u [px]")
                                                  for line in lines])
    with pytest.raises(MeasurementError, match="do not move as one rigid link"):
        load_run(run, interpolate_gaps=True)


def test_bench_time_axis_too_long_refused(synthetic_run, tmp_path):
    from flatarm.base.errors import MeasurementError
    from flatarm.bench import load_run

    run = _copy_run(synthetic_run, tmp_path / "r")

    def stretch(lines):
        out = []
        for line in lines:
            if line and not line.startswith(("#", "t")):
                cells = line.split(",")
                line = ",".join([repr(float(cells[0]) * 1000)] + cells[1:])
            out.append(line)
        return out

    _edit_csv(run / "encoder.csv", stretch)
    with pytest.raises(MeasurementError, match="check the time column's unit"):
        load_run(run, interpolate_gaps=True)
    run = _copy_run(synthetic_run, tmp_path / "camera")
    _edit_csv(run / "markers.csv", stretch)
    with pytest.raises(MeasurementError, match=r"the camera records .* check the time columns' units"):
        load_run(run, interpolate_gaps=True)


def test_bench_encoder_spike_is_rejected(synthetic_run, tmp_path):
    """Issue 9: one encoder spike put k3 3.5x off."""
    from flatarm.bench import load_run
    from flatarm.bench.identification import identify_run

    truth = json.loads((synthetic_run / "truth.json").read_text())
    run = _copy_run(synthetic_run, tmp_path / "r")
    _edit_csv(run / "encoder.csv", lambda lines: _replace_value(lines, 300, 1, "4000"))
    got = load_run(run, interpolate_gaps=True)
    assert got.encoder_outliers == 1
    res = identify_run(got)
    assert abs(res["k3_nm_per_rad"] / truth["k3_nm_per_rad"] - 1) < 0.01


@pytest.mark.parametrize("edit, match", [
    (lambda t: t.replace("y_down = true", 'y_down = "false"'), "y_down = 'false' must be true or false"),
    (lambda t: t.replace("mm_per_px = 0.3", "mm_per_px = -1"), "mm_per_px = -1 must be > 0"),
])
def test_bench_calibration_types(synthetic_run, tmp_path, edit, match):
    from flatarm.base.errors import MeasurementError
    from flatarm.bench import load_run

    run = _copy_run(synthetic_run, tmp_path / "r")
    (run / "calibration.toml").write_text(edit((run / "calibration.toml").read_text()))
    with pytest.raises(MeasurementError, match=match):
        load_run(run, interpolate_gaps=True)


def test_bench_run_tf_must_match(synthetic_run, tmp_path):
    from flatarm.base.errors import MeasurementError
    from flatarm.bench import load_run

    run = _copy_run(synthetic_run, tmp_path / "r")
    (run / "run.toml").write_text((run / "run.toml").read_text().replace("tf_s = 0.6", "tf_s = 0.7"))
    with pytest.raises(MeasurementError, match=r"tf_s = 0\.7 s differs from the scenario's"):
        load_run(run, interpolate_gaps=True)


def test_bench_wrong_scenario_is_not_confident(synthetic_run, tmp_path):
    """Issue 9: fits that stopped at their bounds (k3 = 1000x nominal) were reported with exit 0."""
    from flatarm.bench import load_run
    from flatarm.bench.identification import IdentificationError, identify_run

    run = _copy_run(synthetic_run, tmp_path / "r")
    (run / "arm.toml").write_text((run / "arm.toml").read_text().replace("stiffness_nm_per_rad = 2.6e-3",
                                                                         "stiffness_nm_per_rad = 2.6e-6"))
    try:
        res = identify_run(load_run(run, interpolate_gaps=True))
    except (IdentificationError, FlatarmError) as exc:
        assert any(s in str(exc) for s in ("bound", "determine", "natural periods", "the plan that was run"))
    else:
        assert res["warnings"] or abs(res["k3_nm_per_rad"] / 2.678e-3 - 1) < 0.01


def test_bench_no_motion_is_degenerate():
    """Issue 9: unusable data gave the nominal values with every standard deviation 0.0."""
    from types import SimpleNamespace

    from flatarm.bench.identification import IdentificationError, _check_fit

    res = SimpleNamespace(x=np.array([1.0, 1.0]), jac=np.array([[1.0, 0.0], [2.0, 0.0]]))
    with pytest.raises(IdentificationError, match="do not determine c3"):
        _check_fit(res, ("k3", "c3"), np.array([0.0, 0.0]), np.array([10.0, 10.0]))


def test_bench_fit_inertia_uncertainty_covers_the_truth(tmp_path):
    """Issue 9: --fit-inertia understated k3's standard deviation about 3.5x (z = -3.3 to -3.5)."""
    from flatarm.bench import load_run
    from flatarm.bench.identification import identify_run
    from flatarm.bench.synthetic import synthesize

    folder = synthesize(tmp_path / "r", seed=1, inertia_error=0.1)
    truth = json.loads((folder / "truth.json").read_text())
    res = identify_run(load_run(folder, interpolate_gaps=True), fit_inertia=True)
    assert abs(res["k3_nm_per_rad"] - truth["k3_nm_per_rad"]) < 3 * res["k3_std"]
    assert abs(res["inertia_kg_m2"] - truth["inertia_kg_m2"]) < 3 * res["inertia_std"]


def test_bench_trajectory_columns(capsys, tmp_path):
    """Issue 9: a 3-joint trajectory on a 2-link arm dropped a column; q1 = 1e300 was accepted; deg was rad."""
    path = tmp_path / "t.csv"
    path.write_text("t [s],q1 [rad],q2 [rad],q3 [rad]\n0,0,0,0\n0.3,0.5,0,0\n0.6,1,0,0\n")
    status, _, err = run(capsys, "area", "--preset", "prototype", "--trajectory", path, "--json")
    assert_clear_error(status, err, "q3 but the arm has 2 joints")
    path.write_text("t [s],q1 [rad],q2 [rad]\n0,0,0\n0.3,1e300,0\n0.6,1,0\n")
    status, _, err = run(capsys, "area", "--preset", "prototype", "--trajectory", path, "--json")
    assert_clear_error(status, err, f"{path}:3: q1 = 1e+300 rad must be finite")
    rows = "\n".join(f"{t},{90 * t / 0.6},0" for t in np.linspace(0, 0.6, 61))
    path.write_text("t [s],q1 [deg],q2 [rad]\n" + rows + "\n")
    status, out, _ = run(capsys, "area", "--preset", "prototype", "--trajectory", path, "--json")
    deg = json.loads(out)["swept_area_samples_m2"]
    rows = "\n".join(f"{t},{math.pi / 2 * t / 0.6},0" for t in np.linspace(0, 0.6, 61))
    path.write_text("t [s],q1 [rad],q2 [rad]\n" + rows + "\n")
    status, out, _ = run(capsys, "area", "--preset", "prototype", "--trajectory", path, "--json")
    assert deg == pytest.approx(json.loads(out)["swept_area_samples_m2"], rel=1e-12)


def test_bench_closed_trajectory(capsys, tmp_path):
    """Issue 9: a trajectory that ends where it starts crashed with ZeroDivisionError."""
    t = np.linspace(0, 1, 41)
    path = tmp_path / "t.csv"
    path.write_text("t [s],q1 [rad],q2 [rad],q3 [rad]\n" + "\n".join(f"{a},{math.sin(math.pi * a)},-1,0" for a in t))
    status, out, err = run(capsys, "area", "--trajectory", path, "--refine", "--json")
    assert status == 0, err
    got = json.loads(out)
    assert got["equivalent_area_m2"] == 0.0 and got["area_reduction_pct"] is None
    assert got["swept_area_m2"] > got["swept_area_samples_m2"] > 0.04


# ---------------------------------------------------------------------------
# api: the library's array inputs

@settings(max_examples=60, deadline=None)
@given(value=edge_numbers, index=st.tuples(st.integers(0, 4), st.integers(0, 1), st.integers(0, 1),
                                           st.integers(0, 1)))
def test_api_swept_area_bad_numbers(value, index):
    from flatarm.geometry import swept_area

    seg = np.zeros((5, 2, 2, 2))
    seg[:, :, 1, 0] = 0.1
    seg[:, 1, :, 1] = np.linspace(0, 0.1, 5)[:, None]
    seg[index] = value
    try:
        area = swept_area(seg)
    except FlatarmError as exc:
        assert "finite" in str(exc) or "span" in str(exc)
    else:
        assert math.isfinite(area) and area >= 0


@settings(max_examples=40, deadline=None)
@given(shape=st.lists(st.integers(0, 4), min_size=0, max_size=5))
def test_api_swept_area_bad_shapes(shape):
    from flatarm.geometry import swept_area

    arr = np.zeros(shape)
    try:
        swept_area(arr)
    except FlatarmError as exc:
        assert "shape" in str(exc) or "samples" in str(exc)


@settings(max_examples=40, deadline=None)
@given(q=st.lists(edge_numbers, min_size=3, max_size=3), tf=edge_numbers)
def test_api_plan_motion(paper, q, tf):
    from flatarm import plan_motion, simulate

    try:
        plan = plan_motion(paper.arm, paper.q_start, q, tf)
    except FlatarmError:
        return
    res = simulate(plan, samples=20)
    assert np.abs(res.final_joint_error).max() <= 1e-6 * max(1.0, np.abs(res.q).max())


# ---------------------------------------------------------------------------
# file (issue 19): misspelt keys, smoothness orders that are not integers, gravity where it does nothing or too much

def _preset_text(name: str) -> str:
    from flatarm.files.scenario_file import preset_path

    return preset_path(name).read_text()


def _preset_keys(name: str) -> list[str]:
    """Every key the preset's tables set, in file order."""
    import tomllib

    return [key for table in tomllib.loads(_preset_text(name)).values() if isinstance(table, dict) for key in table]


@pytest.mark.parametrize("key", _preset_keys("paper"))
def test_file_misspelt_key_names_the_key_meant(capsys, tmp_path, key):
    """One letter dropped from any key of a scenario: named, with the key meant (a required one was 'missing')."""
    typo = key[:2] + key[3:]
    path = tmp_path / "s.toml"
    path.write_text(_preset_text("paper").replace(f"\n{key} =", f"\n{typo} =", 1))
    status, _, err = run(capsys, "simulate", "--config", path, "--no-area")
    assert_clear_error(status, err, f"unknown key {typo!r} (did you mean {key!r}?)")


@pytest.mark.parametrize("smoothness", ["[5.5, 2]", "[5, 2.0]", "[true, 2]", "[13, 2]", "[5, 13]", "[0, 2]", "[5, -1]",
                                        "5", "[5]", "['5', 2]", "[5, 2, 1]"])
def test_file_smoothness_must_be_integers_in_range(capsys, tmp_path, smoothness):
    """[5.5, 2] was planned as [5, 2] through the API; every form that is not two integers in range is refused."""
    path = tmp_path / "s.toml"
    path.write_text(_preset_text("paper").replace("smoothness = [5, 2]", f"smoothness = {smoothness}"))
    status, _, err = run(capsys, "simulate", "--config", path, "--no-area")
    assert_clear_error(status, err, "smoothness")
    assert str(path) in err


#: The cases of the next test inside (0, 10 g] of a vertical plane; the others must be refused.  (Table 1's printed,
#: unbalanced arm has no rest angle at 10 g; test_gravity.py runs a balanced arm at 10 g.)
GRAVITY_ACCEPTED = {("vertical", "9.81"), ("vertical", "1e-300"), ("vertical", None)}


@pytest.mark.parametrize("plane, gravity", [("horizontal", "9.81"), (None, "9.81"), ("horizontal", "0"),
                                            ("vertical", "0"), ("vertical", "-1"), ("vertical", "nan"),
                                            ("vertical", "inf"), ("vertical", "1e300"), ("vertical", "100"),
                                            ("vertical", "1e6"), ("vertical", '"x"'), ("vertical", "true"),
                                            ("vertical", "9.81"), ("vertical", "1e-300"), ("vertical", None)])
def test_file_environment_gravity(capsys, tmp_path, plane, gravity):
    """Gravity is refused where it does nothing (a horizontal plane) and beyond 10 g (1e6 ran for minutes)."""
    table = "[environment]\n" + (f"plane = '{plane}'\n" if plane else "")
    table += f"gravity_m_s2 = {gravity}\n" if gravity else ""
    path = tmp_path / "s.toml"
    path.write_text(_preset_text("paper-table1") + "\n" + table)
    status, out, err = run(capsys, "simulate", "--config", path, "--no-area", "--json")
    if (plane, gravity) in GRAVITY_ACCEPTED:
        assert status == 0, err
        summary = json.loads(out)
        assert summary["gravity_m_s2"] == (9.80665 if gravity is None else float(gravity))
        assert math.isfinite(summary["vertical_final_joint_error_rad"])
    else:
        assert_clear_error(status, err, "gravity_m_s2")
        assert f"{path} [environment]" in err
