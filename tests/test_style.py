"""The project's ruff configuration (pyproject.toml [tool.ruff]) is clean, complexity gate included."""

import pathlib
import shutil
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]


def _ruff() -> list[str]:
    exe = shutil.which("ruff", path=str(pathlib.Path(sys.executable).parent)) or shutil.which("ruff")
    if exe is None:
        pytest.fail("ruff is not installed: pip install -e '.[test]'")
    return [exe]


def test_ruff_is_clean():
    result = subprocess.run([*_ruff(), "check", "--no-cache", "src", "tests", "benchmarks", "tools", "docs/conf.py"],
                            cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]


def test_the_complexity_gate_can_fail(tmp_path):
    """The gate is live: a function of McCabe complexity 11 is refused under the project's configuration."""
    branches = "\n".join(f"    if x == {i}:\n        return {i}" for i in range(10))
    (tmp_path / "branchy.py").write_text(f'"""A module."""\n\n\ndef f(x):\n    """Eleven ways out."""\n{branches}\n'
                                         "    return -1\n")
    result = subprocess.run([*_ruff(), "check", "--no-cache", "--config", str(REPO / "pyproject.toml"),
                             str(tmp_path / "branchy.py")], capture_output=True, text=True)
    assert result.returncode == 1 and "C901" in result.stdout, result.stdout
