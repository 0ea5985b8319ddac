"""The camera's clock aligned to the trigger's wherever it starts, and a record that misses the motion refused."""

import shutil

import pytest

from flatarm.base.errors import MeasurementError
from flatarm.bench import load_run
from flatarm.bench.comparison import compare_run
from flatarm.cli import main

#: A camera clock that starts 10 s late (issue 19: an IndexError in compare).
LATE_S = 10.0
#: The offset found on the late record equals the one found on the original but for the rounding of times near
#: 10 s (1e-15 relative) through the parabola's refinement.
OFFSET_TOL_S = 1e-9
#: The comparison of the late record equals the original's but for that rounding.
AREA_RTOL = 1e-9


def _shift_column(path, seconds):
    lines = path.read_text().splitlines()
    out = [line if line.startswith("#") or line.startswith("t") else
           ",".join([repr(float(line.split(",")[0]) + seconds)] + line.split(",")[1:]) for line in lines]
    path.write_text("\n".join(out) + "\n")


@pytest.fixture
def late_run(synthetic_run, tmp_path):
    run = shutil.copytree(synthetic_run, tmp_path / "late")
    _shift_column(run / "markers.csv", LATE_S)
    return run


def _set_timing(run, text):
    toml = run / "run.toml"
    toml.write_text(toml.read_text().replace('align = "xcorr"', text))


def test_a_camera_clock_10_s_late_is_aligned_by_cross_correlation(synthetic_run, late_run):
    ref, late = load_run(synthetic_run), load_run(late_run)
    assert late.camera_offset - LATE_S == pytest.approx(ref.camera_offset, abs=OFFSET_TOL_S)
    a, b = compare_run(ref), compare_run(late)
    for key in ("area_measured_m2", "area_error_pct", "tip_rms_deviation_m", "back_end_max_deviation_m"):
        assert b[key] == pytest.approx(a[key], rel=AREA_RTOL), key


def test_the_late_camera_on_the_trigger_clock_with_its_offset_compares_as_the_original(synthetic_run, late_run):
    """With ``align = "trigger"`` and the true offset (the synthetic camera's 0.0123 s plus 10 s), the frames cover
    the motion again: the same comparison as the original with that offset given."""
    ref = shutil.copytree(synthetic_run, late_run.parent / "ref")
    _set_timing(ref, 'align = "trigger"\ncamera_offset_s = 0.0123')
    _set_timing(late_run, f'align = "trigger"\ncamera_offset_s = {0.0123 + LATE_S!r}')
    a, b = compare_run(load_run(ref)), compare_run(load_run(late_run))
    assert b["area_measured_m2"] == pytest.approx(a["area_measured_m2"], rel=AREA_RTOL)


def test_frames_that_miss_the_motion_are_one_line_naming_the_file_and_the_spans(late_run, capsys):
    _set_timing(late_run, 'align = "trigger"\ncamera_offset_s = 0.0')
    assert main(["experiment", "compare", str(late_run)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{late_run / 'markers.csv'}: the samples span 10.01 to 12.59 s on the trigger's " \
                             "clock (camera time minus [timing] camera_offset_s = 0 s), the motion 0 to 0.6 s: " \
                             "the record does not overlap it" in err[0]


def test_frames_that_see_only_part_of_the_motion_are_refused(synthetic_run, tmp_path):
    run = shutil.copytree(synthetic_run, tmp_path / "part")
    _set_timing(run, 'align = "trigger"\ncamera_offset_s = 0.0123')
    path = run / "markers.csv"
    path.write_text("\n".join(line for line in path.read_text().splitlines()
                              if line.startswith(("#", "t")) or float(line.split(",")[0]) > 0.3123) + "\n")
    with pytest.raises(MeasurementError, match=r"markers.csv: the samples span 0.3\d* to .* covers only part of it"):
        load_run(run)


def test_an_encoder_that_misses_the_motion_is_refused(synthetic_run, tmp_path):
    run = shutil.copytree(synthetic_run, tmp_path / "enc")
    _shift_column(run / "encoder.csv", LATE_S)
    with pytest.raises(MeasurementError, match=r"encoder.csv: the samples span 10 to 12.6 s on the trigger's clock "
                                               r"\(encoder time\), the motion 0 to 0.6 s: the record does not"):
        load_run(run)
