"""The parameter registry: one spelling per quantity everywhere, earlier spellings still accepted and written."""

import json
from dataclasses import replace

import pytest

from flatarm.analysis.study import PARAMETERS, Study, fingerprint
from flatarm.base.errors import FlatarmError
from flatarm.cli import build_parser, main
from flatarm.model.parameters import OUTPUT_ALIASES, QUANTITIES, STUDY_ALIASES, canonical_study_name, with_legacy_keys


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
    s = evaluate(replace(paper, arm=arm, q_start=(0.0, 0.0, 0.0), q_end=(paper.q_end[0], 0.0, 0.0)),
                 area=False).summary()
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
    assert {q.name: q.unit for q in QUANTITIES.values() if q.study} == PARAMETERS
    simulate = next(a for a in build_parser()._subparsers._group_actions[0].choices.values()
                    if a.prog.endswith("simulate"))
    flags = {s for action in simulate._actions for s in action.option_strings}
    for q in QUANTITIES.values():
        if q.cli:
            assert set(q.cli_flags) <= flags, q.name


def test_help_names_unit_range_and_alias(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["simulate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert ("--stiffness STIFFNESS, --k3 STIFFNESS stiffness of the passive joint spring(s) (N m/rad); "
            "in [1e-100, 1e+100]") in text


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


# --- the registry finished (issue 20): every quantity a user sets, its file key checked, one parser of ranges -------

#: Quantities set both by a CLI option that scenario_from_args applies and by a scenario file key, with a value
#: other than the paper preset's (the option's text, the file's TOML value).
FLAG_AND_FILE = {"stiffness": ("2e-3", "2e-3"), "tf": ("0.7", "0.7"), "damping_ratio": ("0.05", "0.05"),
                 "damping": ("1e-5", "1e-5"), "damping_model": ("paper", '"paper"'),
                 "coulomb_friction": ("2e-4", "2e-4"), "stiffening": ("0.5", "0.5"), "stops": ("1.0", "1.0"),
                 "linear_range": ("0.4", "0.4")}


def test_every_quantity_a_user_sets_is_in_the_registry():
    """Friction, stiffening, stops, linear range, servo gains and the torque limit were hand-written options."""
    for name in ("coulomb_friction", "stiffening", "stops", "linear_range", "servo_gains", "torque_limit"):
        assert name in QUANTITIES, name
    assert QUANTITIES["coulomb_friction"].cli_flags == ("--coulomb-friction",)
    assert QUANTITIES["servo_gains"].count == 2 and QUANTITIES["torque_limit"].count == 0


def test_each_toml_key_names_a_field_of_the_table_it_claims():
    from flatarm.files.schema import ScenarioFile

    tables = {name: field.annotation for name, field in ScenarioFile.model_fields.items()
              if isinstance(field.annotation, type)}
    claimed = [q for q in QUANTITIES.values() if q.toml_key]
    assert len(claimed) >= 11  # the six of before and the five of the finished registry
    for q in claimed:
        table, _, key = q.toml_key.partition(".")
        assert table in tables and key in tables[table].model_fields, q.toml_key


@pytest.mark.parametrize("name", sorted(FLAG_AND_FILE))
def test_an_option_and_its_toml_key_give_the_same_scenario(tmp_path, paper, name):
    """The option (from the registry) and the key (``Quantity.toml_key``) set one quantity the same way."""
    from flatarm.cli.common import scenario_from_args
    from flatarm.files.scenario_file import load_scenario, preset_path

    q = QUANTITIES[name]
    option, toml_value = FLAG_AND_FILE[name]
    simulate = build_parser().parse_args(["simulate", "--preset", "paper", q.cli_flags[0], option])
    table, _, key = q.toml_key.partition(".")
    text = preset_path("paper").read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith(("damping_ratio", key)))
    if name not in ("damping", "damping_ratio"):  # the paper's damping ratio; a coefficient replaces it
        text = text.replace("[spring]", "[spring]\ndamping_ratio = 0.03", 1)
    path = tmp_path / "s.toml"
    path.write_text(text.replace(f"[{table}]", f"[{table}]\n{key} = {toml_value}", 1))
    from_file, from_option = load_scenario(path), scenario_from_args(simulate)
    assert from_option == replace(from_file, name=from_option.name, description=from_option.description)
    assert from_option != paper


def test_joint_torques_from_is_the_file_readers_table(tmp_path, paper):
    """One table from the quantities to the named joint torques: the file's [spring] keys give the same tuple."""
    from flatarm.files.scenario_file import load_scenario, scenario_to_toml
    from flatarm.model.parameters import JOINT_TORQUE_QUANTITIES, joint_torques_from

    values = {"coulomb_friction": 2e-4, "stiffening": 0.5, "stops": 1.0}
    path = tmp_path / "s.toml"
    keys = "".join(f"{QUANTITIES[n].toml_key.partition('.')[2]} = {v}\n" for n, v in values.items())
    path.write_text(scenario_to_toml(paper).replace("[spring]\n", "[spring]\n" + keys, 1))
    assert load_scenario(path).joint_torques == joint_torques_from(values)
    assert joint_torques_from(values) == (("coulomb_friction", (("torque_nm", 2e-4),)),
                                          ("stiffening_spring", (("beta_per_rad2", 0.5),)),
                                          ("hard_stops", (("stops_rad", 1.0),)))
    # a value given replaces the scenario's; unset ones keep it; the order is the registry's whatever is given first
    given = joint_torques_from({"stops": 2.0, "coulomb_friction": 1e-4})
    assert joint_torques_from({"coulomb_friction": 3e-4, "stiffening": None}, given) == (
        ("coulomb_friction", (("torque_nm", 3e-4),)), ("hard_stops", (("stops_rad", 2.0),)))
    assert joint_torques_from({}) == () and JOINT_TORQUE_QUANTITIES == ("coulomb_friction", "stiffening", "stops")


@pytest.mark.parametrize("text, kwargs, expected", [
    ("-0.3:0.3", dict(count=False), (-0.3, 0.3)),
    ("1e-3:1e-2", dict(count=False), (1e-3, 1e-2)),
    ("0:1:5", {}, (0.0, 0.25, 0.5, 0.75, 1.0)),
    ("-0.3:-0.1:3", {}, (-0.3, -0.2, -0.1)),
    ("2:2:1", {}, (2.0,)),
])
def test_parse_range_reads_both_forms(text, kwargs, expected):
    from flatarm.model.parameters import parse_range

    assert parse_range(text, "--x", **kwargs) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("text, kwargs, message", [
    ("0.3", dict(unit="s", example="0.3:0.6", count=False),
     "--tf-range = '0.3' must be LOW:HIGH (s), two numbers such as 0.3:0.6"),
    ("1:2:3", dict(count=False), "--tf-range = '1:2:3' must be LOW:HIGH, two numbers such as 0.3:0.6"),
    ("1:2", {}, "--tf-range = '1:2' must be START:STOP:N, two numbers and a count such as 0.3:1.0:30"),
    ("1:2:2.5", dict(unit="s"), "--tf-range = '1:2:2.5' must be START:STOP:N (s), two numbers and a count such as"),
    ("1:2:0", {}, "--tf-range = '1:2:0': N = 0 must be in [1, 10000000] (the most points of a study)"),
    ("1:2:11", dict(max_points=10, why="a budget"), "--tf-range = '1:2:11': N = 11 must be in [1, 10] (a budget)"),
    ("1:2:1", dict(max_points=0, why="none left"), "--tf-range = '1:2:1': N = 1 leaves no room for one (none left)"),
    ("0:inf:3", {}, "--tf-range = '0:inf:3': the bounds must be finite"),
])
def test_parse_range_refuses_in_one_format_naming_flag_value_and_form(text, kwargs, message):
    from flatarm.model.parameters import parse_range

    with pytest.raises(FlatarmError) as info:
        parse_range(text, "tf-range", **kwargs)  # the dashes are added
    assert str(info.value) == message or str(info.value).startswith(message)


def test_parse_range_refuses_a_huge_count_before_making_a_value():
    """N = 10**12 linspace values would need 8 TB: refused from the text alone, at once."""
    import time

    from flatarm.model.parameters import parse_range

    start = time.perf_counter()
    with pytest.raises(FlatarmError, match="N = 1000000000000 must be in"):
        parse_range("0:1:1000000000000", "--x")
    assert time.perf_counter() - start < 0.1


@pytest.mark.parametrize("name, text, expected", [("servo_gains", "10,1", (10.0, 1.0)),
                                                  ("servo_gains", "0,0", (0.0, 0.0)),
                                                  ("torque_limit", "0.3", (0.3,)),
                                                  ("torque_limit", "0.3,0.1,0.2", (0.3, 0.1, 0.2))])
def test_several_number_quantities_parse(name, text, expected):
    assert QUANTITIES[name].parse(text) == expected


@pytest.mark.parametrize("name, text", [("servo_gains", "1"), ("servo_gains", "1,2,3"), ("servo_gains", "-1,2"),
                                        ("servo_gains", "nan,1"), ("servo_gains", "1,inf"), ("torque_limit", "soft"),
                                        ("torque_limit", ""), ("torque_limit", "0.3,")])
def test_several_number_quantities_refuse_with_their_flag_and_form(name, text):
    q = QUANTITIES[name]
    with pytest.raises(FlatarmError) as info:
        q.parse(text)
    assert str(info.value) == f"{q.cli_flags[0]} = {text!r} must be {q.valid}"


def test_damping_means_one_thing_the_coefficient(capsys):
    """``--damping`` was the damping model on the command line and the coefficient in the API; now the coefficient,
    with ``--damping exact|paper`` still read as the model (and said so)."""
    from flatarm import evaluate, load_preset

    coefficient = summary(capsys, "--damping", "1e-5")
    assert coefficient == summary(capsys, "--damping-coefficient", "1e-5")
    assert coefficient["damping_nm_s_per_rad"] == 1e-5
    assert coefficient == evaluate(load_preset("paper").with_changes(damping=1e-5), area=False).summary()
    assert main(["simulate", "--json", "--no-area", "--damping", "paper"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out) == summary(capsys, "--damping-model", "paper")
    assert out.err == ("flatarm: warning: --damping paper: --damping means --damping-coefficient now; the damping "
                       "model is --damping-model paper (--damping paper is read so for one more release)\n")
    assert STUDY_ALIASES.get("damping", "damping") == "damping"  # a study's damping is the coefficient too


def test_the_old_damping_flag_of_paper_still_sets_the_model_with_a_warning(monkeypatch, capsys):
    """``flatarm paper`` has no damping coefficient: its ``--damping paper`` is the model, as it was."""
    import flatarm.paper as paper_package

    seen = {}
    monkeypatch.setattr(paper_package, "reproduce_paper", lambda out, **kw: seen.update(kw) or out)
    assert main(["paper", "--damping", "paper", "--quiet", "--out", "x"]) == 0
    assert seen["damping_model"] == "paper"
    assert "--damping paper: --damping means --damping-coefficient now" in capsys.readouterr().err
    assert main(["paper", "--damping", "1e-5", "--quiet", "--out", "x"]) == 2


@pytest.mark.parametrize("command, names", [
    (["simulate"], ("coulomb_friction", "stiffening", "stops", "linear_range", "servo_gains")),
    (["robustness"], ("servo_gains",)),
    (["min-time"], ("torque_limit",)),
])
def test_the_new_quantities_options_come_from_the_registry(capsys, command, names):
    with pytest.raises(SystemExit):
        build_parser().parse_args([*command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in names:
        q = QUANTITIES[name]
        assert f"{q.cli_flags[0]} {q.metavar or name.upper()} {q.help()}" in text, name
