"""Ranges and lists that start with a minus sign, typed as a user types them (``--stiffness-error -0.3:0.3:7``)."""

import argparse
import json

import pytest

from flatarm.base.errors import FlatarmError
from flatarm.cli import build_parser, main
from flatarm.cli.common import NEGATIVE_VALUE
from flatarm.model.parameters import parse_range

#: The exact flat plan leaves no swing on the nominal arm; its closed form's rounding is far below this (rad).
NOMINAL_RESIDUAL_TOL_RAD = 1e-6

#: (command, option, value, the attribute it fills): every START:STOP:N, LOW:HIGH and comma option that may
#: start with a minus sign, as separate words.
NEGATIVE_OPTIONS = [
    (["robustness"], "--stiffness-error", "-0.3:0.3:7", "stiffness_error"),
    (["robustness"], "--damping-error", "-0.3:0.3:7", "damping_error"),
    (["robustness"], "--inertia-error", "-0.3:-0.1:3", "inertia_error"),
    (["map", "--out", "m.nc"], "--tf", "-0.3:1.0:30", "tf_range"),
    (["map", "--out", "m.nc"], "--natural-period", "-0.4:1.2:30", "period_range"),
    (["map", "--out", "m.nc"], "--period", "-.4:1.2:30", "period_range"),
    (["paper"], "--map-tf", "-0.3:1.0:30", "map_tf"),
    (["paper"], "--map-period", "-0.4:1.2:30", "map_period"),
    (["design"], "--tf-range", "-0.3:0.6", "tf_range"),
    (["min-time"], "--stiffness-range", "-1e-3:1e-2", "stiffness_range"),
    (["min-time"], "--k3-range", "-1E-3:-1e-2", "stiffness_range"),
    (["min-time"], "--torque-limit", "-1,2", "torque_limit"),
    (["simulate", "--drive", "servo"], "--servo-gains", "-1,2", "servo_gains"),
] + [([command] + extra, "--robust-band", "-0.3:0.3", "robust_band")
     for command, extra in (("simulate", []), ("export-torques", ["--out", "d.csv"]), ("area", []),
                            ("animate", ["--out", "a.gif"]), ("explore", []), ("robustness", []), ("design", []),
                            ("min-time", []), ("map", ["--out", "m.nc"]))]


@pytest.mark.parametrize("command, option, value, dest", NEGATIVE_OPTIONS,
                         ids=[f"{c[0]} {o}" for c, o, _, _ in NEGATIVE_OPTIONS])
def test_a_value_starting_with_minus_is_read_as_typed(command, option, value, dest):
    args = build_parser().parse_args(command + [option, value])
    assert getattr(args, dest) == value


def test_every_parser_reads_negative_ranges():
    """Every sub-parser (and sub-sub-parser) has the matcher, so a command added later does too."""
    def parsers(parser):
        yield parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for child in action.choices.values():
                    yield from parsers(child)

    found = list(parsers(build_parser()))
    assert len(found) > 10 and all(p._negative_number_matcher is NEGATIVE_VALUE for p in found)


@pytest.mark.parametrize("word", ["-0.3:0.3:7", "-1e-3:1e-2", "-.5:-0.25", "-inf:0", "-1,2", "-3", "-2.5e-3"])
def test_values_match(word):
    assert NEGATIVE_VALUE.match(word)


@pytest.mark.parametrize("word", ["--json", "-h", "-0.3:", "-0.3::7", "-a:1", "-1:x", "--0.3:0.3"])
def test_options_and_garbage_do_not_match(word):
    assert not NEGATIVE_VALUE.match(word)


def test_an_option_still_needs_its_value(capsys):
    assert main(["simulate", "--robust-band", "--no-area"]) == 2
    assert "--robust-band: expected one argument" in capsys.readouterr().err


def run_json(capsys, *argv) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_robustness_with_separate_words_equals_with_equals_sign(capsys):
    typed = run_json(capsys, "robustness", "--stiffness-error", "-0.3:0.3:3", "--damping-error", "-0.5:0.5:3",
                     "--json")
    joined = run_json(capsys, "robustness", "--stiffness-error=-0.3:0.3:3", "--damping-error=-0.5:0.5:3", "--json")
    assert typed["stiffness_error"] == [-0.3, 0.0, 0.3]
    assert typed["damping"]["damping_error"] == [-0.5, 0.0, 0.5]
    assert typed["residual_amplitude_rad"] == joined["residual_amplitude_rad"]
    assert typed["residual_amplitude_rad"][1] < NOMINAL_RESIDUAL_TOL_RAD  # the nominal arm: no swing


@pytest.mark.parametrize("argv, message", [
    (["min-time", "--stiffness-range", "-1e-3:1e-2"], "stiffness range = [-0.001, 0.01]"),
    (["design", "--preset", "paper-cell", "--tf-range", "-0.3:0.6"], "tf range = [-0.3, 0.6] s"),
    (["simulate", "--drive", "servo", "--servo-gains", "-1,2"], "--servo-gains = '-1,2' must be KP,KD"),
    (["simulate", "--robust-band", "-0.95:0.3"], "robustness band = [-0.95, 0.3]"),
    (["simulate", "--robust-band", "-0.3"], "--robust-band = '-0.3' must be LOW:HIGH (relative stiffness errors"),
    (["design", "--preset", "paper-cell", "--tf-range", "-0.3:0.4:0.5"],
     "--tf-range = '-0.3:0.4:0.5' must be LOW:HIGH (s), two numbers such as 0.3:0.6"),
    (["min-time", "--stiffness-range", "-1e-3"], "--stiffness-range = '-1e-3' must be LOW:HIGH (N m/rad), two "
                                                 "numbers such as 1e-3:1e-2"),
])
def test_the_value_reaches_its_check(capsys, argv, message):
    """A negative value is no longer refused by argparse but by the check that knows its range."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err


@pytest.mark.parametrize("text, expected", [("-0.3:0.3", (-0.3, 0.3)), ("1e-3:1e-2", (1e-3, 1e-2))])
def test_parse_interval(text, expected):
    assert parse_range(text, "--x", "s", "1:2", count=False) == expected


@pytest.mark.parametrize("text", ["0.3", "a:b", "1:2:3", ""])
def test_parse_interval_refuses(text):
    with pytest.raises(FlatarmError, match=r"--x = .* must be LOW:HIGH \(s\), two numbers such as 1:2"):
        parse_range(text, "--x", "s", "1:2", count=False)
