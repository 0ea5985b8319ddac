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
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and not inspect.getdoc(obj):
            missing.append(attr)
    assert not missing, f"{name}: undocumented {missing}"


@pytest.mark.parametrize("func", [flatarm.plan_motion, flatarm.simulate, flatarm.evaluate,
                                  flatarm.geometry.swept_region, flatarm.geometry.converged_swept_area])
def test_entry_points_have_numpydoc_sections(func):
    doc = inspect.getdoc(func)
    assert "Parameters\n----------" in doc and "Returns\n-------" in doc


#: Public entry points whose docstrings carry a numpydoc Examples section (run below as doctests).
WITH_EXAMPLES = ["flatarm.planning.plans.plan_motion", "flatarm.planning.plans.flat_planner",
                 "flatarm.dynamics.simulation.simulate", "flatarm.analysis.evaluate.evaluate",
                 "flatarm.analysis.evaluate.equivalent_swept_area", "flatarm.dynamics.models.make_motion",
                 "flatarm.files.scenario_file.load_preset", "flatarm.model.scenario.Scenario.with_changes",
                 "flatarm.analysis.study.Study", "flatarm.analysis.study.run_study",
                 "flatarm.geometry.swept.swept_region", "flatarm.geometry.convergence.converged_swept_area",
                 "flatarm.analysis.valley.valley_of_minima", "flatarm.model.parameters.with_legacy_keys",
                 "flatarm.files.drive_profile.drive_profile"]


@pytest.mark.parametrize("path", WITH_EXAMPLES)
def test_entry_points_have_examples(path):
    module, _, name = path.rpartition(".")
    try:
        obj = getattr(importlib.import_module(module), name)
    except ModuleNotFoundError:  # a method: module.Class.method
        module, _, cls = module.rpartition(".")
        obj = getattr(getattr(importlib.import_module(module), cls), name)
    doc = inspect.getdoc(obj)
    assert "Examples\n--------\n" in doc and ">>> " in doc.split("Examples\n--------\n", 1)[1]


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    """Every numpydoc Examples section of the package is a doctest, and it passes."""
    import doctest

    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
