"""``flatarm design --free`` and ``min-time``: the registry's names (``stiffness``), ``k3`` still read."""

import pytest

from flatarm.cli import build_parser
from flatarm.cli.design import FREE, _free


def _args(*argv):
    return build_parser().parse_args(["design", "--preset", "paper-cell", *argv])


def test_free_defaults_to_stiffness_and_tf_and_reads_k3_as_stiffness():
    assert _args().free == "stiffness,tf" and FREE[:2] == ("stiffness", "tf")
    assert _free(_args()) == _free(_args("--free", "k3,tf")) == {"stiffness", "tf"}
    assert _free(_args("--free", "k3,tf,via", "--via-count", "1")) == {"stiffness", "tf", "via"}


def test_help_says_stiffness(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["design", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "what the search may change: stiffness (the spring, always; k3 is its earlier name;" in text
    assert "(default stiffness,tf)" in text and "k3 (the spring" not in text


@pytest.mark.parametrize("flag", ["--stiffness-range", "--k3-range"])
def test_the_range_options_are_the_quantitys_flags(flag):
    args = build_parser().parse_args(["min-time", flag, "1e-3:2e-3"])
    assert args.stiffness_range == "1e-3:2e-3"
