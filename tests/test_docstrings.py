"""Every public function and class of the package has a docstring (numpydoc style for the main entry points)."""

import importlib
import inspect
import pkgutil

import pytest

import flatarm

MODULES = sorted(m.name for m in pkgutil.walk_packages(flatarm.__path__, "flatarm.") if not m.name.endswith("__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_public_objects_documented(name):
    module = importlib.import_module(name)
    assert module.__doc__, f"{name} has no module docstring"
    missing = []
    for attr, obj in vars(module).items():
        if attr.startswith("_") or getattr(obj, "__module__", None) != name:
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj):
            if not inspect.getdoc(obj):
                missing.append(attr)
    assert not missing, f"{name}: undocumented {missing}"


@pytest.mark.parametrize("func", [flatarm.plan_motion, flatarm.simulate, flatarm.evaluate,
                                  flatarm.geometry.swept_region, flatarm.geometry.converged_swept_area])
def test_entry_points_have_numpydoc_sections(func):
    doc = inspect.getdoc(func)
    assert "Parameters\n----------" in doc and "Returns\n-------" in doc


@pytest.mark.parametrize("name", ["flatarm.geometry.swept", "flatarm.geometry.convergence", "flatarm.planning"])
def test_examples_run(name):
    """The numpydoc Examples sections are doctests, and they pass."""
    import doctest

    result = doctest.testmod(importlib.import_module(name))
    assert result.attempted > 0 and result.failed == 0
