"""Run the hostile-input and interruption suites and write RELIABILITY.md (classes, cases, outcome).

Usage::

    python tools/reliability_report.py [--out RELIABILITY.md]

Every number in the table comes from this run: the test items of each
class (a parametrized case is one item; a property test is one item run on
``max_examples`` generated inputs) and how many passed.
"""

from __future__ import annotations

import argparse
import collections
import datetime
import platform
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Class -> (what it covers, the tests' name prefixes separated by |, the files separated by spaces).
CLASSES = {
    "numeric": ("CLI numbers at the edges (0, negative, NaN, +-inf, 1e-300, 1e300, random floats)", "test_numeric_",
                "tests/test_hostile.py"),
    "range": ("valid ranges derived from physics and memory, and motions at their edge", "test_range_",
              "tests/test_hostile.py"),
    "path": ("outputs that cannot be written, inputs that do not exist, folders not to overwrite", "test_path_",
             "tests/test_hostile.py"),
    "file": ("scenario, study and obstacle files with bad values, types and keys", "test_file_",
             "tests/test_hostile.py"),
    "bench": ("measured-run files: units, outliers, swapped columns, wrong time axes, fits that cannot be trusted",
              "test_bench_", "tests/test_hostile.py"),
    "api": ("the library's array inputs (property tests)", "test_api_", "tests/test_hostile.py"),
    "interruption": ("kill -9 of serial, process and Dask studies, resume equal to an uninterrupted run, no "
                     "orphans; a second writer refused", "test_kill_|test_second_writer",
                     "tests/analysis/test_study.py"),
    "exports": ("what leaves flatarm for a real arm (export-torques, timeseries.csv, min-time's drive.csv), replayed "
                "on an independent model of the vertical arm: on target, or shown to fail without gravity",
                "test_export_", "tests/drawing/test_outputs.py tests/cli/test_cli.py"),
    "drives": ("drive and plane combinations: limits on the torques the drive really applies, servo gains where "
               "they are not modelled refused on every path", "test_drive_", "tests/dynamics/test_gravity.py"),
    "models": ("model and trajectory files: URDF, SDF and MJCF that flatarm cannot honour (a spatial chain, a "
               "branch, a prismatic joint, a passive joint without a spring, mimic, transmission, non-finite "
               "numbers, missing inertias, unbalanced links), bad motor lines, bad rates, refused damping models, "
               "unwritable paths, failed writes that keep the old file",
               "test_what_flatarm_cannot_honour|test_a_passive_joint_without|test_shapes_flatarm_cannot|"
               "test_a_torque_the_format_cannot|test_bad_motor_lines|test_bad_values_are_one_line|"
               "test_an_unwritable_path|test_bad_rates|test_too_many_samples|test_the_paper_damping_model_is_refused|"
               "test_a_failed_write|"
               "test_bad_input_one_line",
               "tests/files/test_urdf.py tests/files/test_sdf.py tests/files/test_mjcf_reader.py "
               "tests/files/test_chain.py tests/files/test_trajectory.py tests/files/test_c_header.py "
               "tests/cli/test_exports.py tests/analysis/test_mujoco_replay.py tests/files/test_schema.py"),
    "durations": ("motions of any length (stick-slip friction for 30 s) and work bounded before it starts "
                  "(stiff servo gains, error grids, map sizes, gravity)", "test_duration_",
                  "tests/dynamics/test_stick_slip.py tests/dynamics/test_gravity.py tests/analysis/test_sensitivity.py "
                  "tests/dynamics/test_servo.py tests/analysis/test_valley.py"),
}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "RELIABILITY.md")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "junit.xml"
        files = sorted({f for c in CLASSES.values() for f in c[2].split()})
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={xml}", *files]
        subprocess.run(cmd, cwd=ROOT, check=False)
        cases = ET.parse(xml).getroot().iter("testcase")
        counts = collections.defaultdict(lambda: [0, 0])
        for case in cases:
            name = case.get("name")
            for cls, (_, prefix, files) in CLASSES.items():
                stems = {Path(f).stem for f in files.split()}
                if (case.get("classname", "").split(".")[-1] in stems
                        and any(name.startswith(p) for p in prefix.split("|"))):
                    counts[cls][0] += 1
                    counts[cls][1] += not any(child.tag in ("failure", "error", "skipped") for child in case)
    rows = ["| class | what | cases | passed | outcome |", "| --- | --- | --- | --- | --- |"]
    for cls, (what, _, _) in CLASSES.items():
        total, passed = counts[cls]
        rows.append(f"| {cls} | {what} | {total} | {passed} | {'green' if total and passed == total else 'RED'} |")
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    text = "\n".join([
        "# Reliability", "",
        "Hostile but fair input, by class. Every case asserts its exact outcome: a correct result (checked against",
        "the plan, a closed form or an independent computation), or exit status 2 with one line naming the",
        "argument, the value and the valid range. Property tests run 25 to 60 generated inputs per case.", "",
        *rows, "",
        f"Made by `python tools/reliability_report.py` on {stamp}, Python {platform.python_version()}, "
        f"{platform.machine()}. The same tests run in CI as part of the README's test command, `bash tools/test`.", ""])
    from flatarm.base.io import write_text

    write_text(args.out, text)
    print(f"wrote {args.out}")
    return 0 if all(counts[c][0] and counts[c][0] == counts[c][1] for c in CLASSES) else 1


if __name__ == "__main__":
    sys.exit(main())
