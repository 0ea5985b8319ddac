"""The parameter registry: one spelling per quantity everywhere, earlier spellings still accepted and written."""

import json

import pytest

from flatarm.analysis.study import PARAMETERS, Study, fingerprint
from flatarm.cli import build_parser, main
from flatarm.base.errors import FlatarmError
from flatarm.model.parameters import OUTPUT_ALIASES, QUANTITIES, canonical_study_name, with_legacy_keys


def summary(capsys, *argv):
    assert main(["simulate", "--json", "--no-area", *argv]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("new, old", [
    (["--stiffness", "1.5e-3"], ["--k3", "1.5e-3"]),
    (["--natural-period", "0.8"], ["--period", "0.8"]),
    (["--damping-ratio", "0.1"], ["--zeta", "0.1"]),
    (["--damping-coefficient", "1e-5"], ["--c3", "1e-5"]),
    (["--damping-model", "paper"], ["--damping", "paper"]),
])
def test_cli_aliases_give_the_same_motion(capsys, new, old):
    a, b = summary(capsys, *new), summary(capsys, *old)
    assert a == b
    assert a != summary(capsys)  # the option did change something


def test_json_writes_new_and_legacy_keys(capsys):
    s = summary(capsys, "--stiffness", "2e-3")
    assert s["stiffness_nm_per_rad"] == s["k3_nm_per_rad"] == 2e-3
    assert s["damping_nm_s_per_rad"] == s["damping_c3"] > 0
    assert s["max_abs_passive_rad"] == s["max_abs_q3_rad"] > 0
    for old, new in OUTPUT_ALIASES.items():
        if new in s:
            assert s[old] == s[new]


def test_per_passive_joint_quantities_are_lists_for_two_passive_joints(paper):
    from dataclasses import replace

    from flatarm import Arm, evaluate

    arm = Arm.from_inertias(paper.arm.inertias, [2.6e-3, 4e-3], damping_ratio=0.03, lengths=paper.arm.lengths,
                            n_passive=2)
    s = evaluate(replace(paper, arm=arm, q_start=(0.0, 0.0, 0.0), q_end=(paper.q_end[0], 0.0, 0.0)), area=False).summary()
    assert s["stiffness_nm_per_rad"] == s["k3_nm_per_rad"] == [2.6e-3, 4e-3]
    assert len(s["damping_nm_s_per_rad"]) == 2 and s["damping_c3"] == s["damping_nm_s_per_rad"]


def test_study_aliases_are_the_same_study(paper):
    a = Study(scenario=paper, parameters={"k3": (2e-3, 3e-3)}, outputs=("max_abs_q3_rad",))
    b = Study(scenario=paper, parameters={"stiffness": (2e-3, 3e-3)}, outputs=("max_abs_passive_rad",))
    assert a == b and fingerprint(a) == fingerprint(b)
    assert list(a.parameters) == ["stiffness"] and a.outputs == ("max_abs_passive_rad",)
    c = Study(scenario=paper, parameters={"T": (0.8,), "zeta": (0.1,), "c3": (1e-5,)})
    assert list(c.parameters) == ["natural_period", "damping_ratio", "damping"]


def test_study_refuses_a_quantity_named_twice_and_unknown_names(paper):
    with pytest.raises(FlatarmError, match="name one quantity twice"):
        Study(scenario=paper, parameters={"k3": (1e-3,), "stiffness": (2e-3,)})
    with pytest.raises(FlatarmError, match=r"parameter 'stifness' is not one of .*aliases: .*k3 = stiffness"):
        canonical_study_name("stifness")


def test_every_study_quantity_has_its_unit_and_every_cli_quantity_its_option():
    assert PARAMETERS == {q.name: q.unit for q in QUANTITIES.values() if q.study}
    simulate = next(a for a in build_parser()._subparsers._group_actions[0].choices.values() if a.prog.endswith("simulate"))
    flags = {s for action in simulate._actions for s in action.option_strings}
    for q in QUANTITIES.values():
        if q.cli:
            assert set(q.cli_flags) <= flags, q.name


def test_help_names_unit_range_and_alias(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--stiffness STIFFNESS, --k3 STIFFNESS stiffness of the passive joint spring(s) (N m/rad); in [1e-100, 1e+100]" in text


def test_with_legacy_keys_copies_prefixed_keys():
    out = with_legacy_keys({"nominal_stiffness_nm_per_rad": 1.0, "stiffness_std": 0.1})
    assert out["nominal_k3_nm_per_rad"] == 1.0 and out["k3_std"] == 0.1


def test_toml_keys_are_fields_of_the_scenario_schema():
    from flatarm.files.schema import ScenarioFile

    for q in QUANTITIES.values():
        if q.toml_key:
            table, key = q.toml_key.split(".")
            assert key in ScenarioFile.model_fields[table].annotation.model_fields, q.toml_key


def test_summary_keys_are_the_registry_keys(paper):
    from flatarm import evaluate

    s = evaluate(paper, area=False).summary()
    for name in ("stiffness", "natural_period", "tf", "damping", "damping_model", "max_abs_passive"):
        assert QUANTITIES[name].json_key in s
