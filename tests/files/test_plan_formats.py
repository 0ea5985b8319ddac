"""One registry of the plan's export formats; ``write_plan`` writes each as its own writer does."""

from dataclasses import replace

import pytest

import flatarm
from flatarm.base.errors import FlatarmError
from flatarm.files.plan_formats import PLAN_FORMATS, PLAN_WRITERS, SAMPLED_FORMATS, write_plan
from flatarm.files.trajectory import JointFrame, Provenance


@pytest.mark.parametrize("fmt", [f for f in PLAN_FORMATS if f != "mcap"])  # MCAP's header carries a write time
def test_write_plan_is_the_formats_writer_with_the_scenarios_options(paper, tmp_path, fmt):
    plan = flatarm.plan(paper)
    got = write_plan(tmp_path / "a" / "plan", fmt, paper, plan, version="9.9")
    options = dict(provenance=Provenance(paper.name, paper.arm.name, "9.9"))
    if fmt in SAMPLED_FORMATS:
        options["frame"] = JointFrame.of(paper.model, paper.arm.n_links)
    if fmt != "poly5":
        options.update(gravity_m_s2=paper.gravity_m_s2, links=paper.arm.links)
    want = PLAN_WRITERS[fmt](tmp_path / "b" / "plan", plan, **options)
    assert got.read_bytes() == want.read_bytes() and b"9.9" in got.read_bytes()


def test_the_rate_reaches_a_sampled_format(paper, tmp_path):
    coarse = write_plan(tmp_path / "a.csv", "csv", paper, flatarm.plan(paper), version="1", rate=10.0)
    fine = write_plan(tmp_path / "b.csv", "csv", paper, flatarm.plan(paper), version="1", rate=100.0)
    rows = [sum(1 for line in p.read_text().splitlines() if line and not line.startswith("#")) for p in (coarse, fine)]
    assert rows == [1 + 7, 1 + 61]  # header and tf * rate + 1 samples


def test_an_unknown_format_and_ignored_joint_torques(paper, tmp_path):
    with pytest.raises(FlatarmError, match=r"format = 'xml' must be one of \('csv', 'ros2-yaml', 'mcap', 'c', 'poly5"):
        write_plan(tmp_path / "a", "xml", paper, flatarm.plan(paper), version="1")
    friction = replace(paper, joint_torques=(("coulomb_friction", (("torque_nm", 1e-4),)),))
    with pytest.warns(UserWarning, match=r"joint torques \(coulomb_friction\) are not in the plan"):
        write_plan(tmp_path / "a.c", "c", friction, flatarm.plan(paper), version="1")
