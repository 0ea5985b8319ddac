"""The import paths of the release before the layers became packages still work, with a DeprecationWarning."""

import importlib
import warnings

import pytest

import flatarm
from flatarm.base.deprecation import MOVED_MODULES


@pytest.mark.parametrize("old, new", sorted(MOVED_MODULES.items()))
def test_old_module_serves_the_new_one_with_a_warning(old, new):
    module = importlib.import_module(new)
    public = next((n for n in sorted(vars(module)) if not n.startswith("_")), None)
    stand_in = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=rf"{old}\.{public} moved to {new}\.{public}"):
        value = getattr(stand_in, public)
    assert value is getattr(module, public)


def test_from_import_of_an_old_path():
    with pytest.warns(DeprecationWarning, match="flatarm.flatness.FlatPlanner moved"):
        from flatarm.flatness import FlatPlanner
    from flatarm.planning.planner import FlatPlanner as new

    assert FlatPlanner is new


def test_a_patch_through_the_old_path_reaches_the_new_module(monkeypatch):
    """What `monkeypatch.setattr("flatarm.robust.X", ...)` did before the move, it still does."""
    import flatarm.planning.robust as robust

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        old = importlib.import_module("flatarm.robust")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        monkeypatch.setattr(old, "END_TOLERANCE", 0.5)
    assert robust.END_TOLERANCE == 0.5


def test_the_old_module_name_does_not_shadow_the_public_function():
    """``flatarm.evaluate`` stays the function even after ``import flatarm.evaluate`` (an old module path)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import flatarm.evaluate  # noqa: F401
    assert callable(flatarm.evaluate)
    assert flatarm.evaluate.__module__ == "flatarm.analysis.evaluate"


@pytest.mark.parametrize("package, name, home", [("flatarm.dynamics", "END_STATE_ATOL", "flatarm.dynamics.closed_form"),
                                                 ("flatarm.planning", "flat_planner", "flatarm.planning.plans"),
                                                 ("flatarm.model", "MASS_CONDITION_RTOL", "flatarm.model.arm")])
def test_a_package_that_was_a_module_serves_its_old_names(package, name, home):
    with pytest.warns(DeprecationWarning, match=f"{package}.{name} moved"):
        value = getattr(importlib.import_module(package), name)
    assert value is getattr(importlib.import_module(home), name)


def test_an_unknown_name_is_still_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'no_such_thing'"):
        flatarm.dynamics.no_such_thing  # noqa: B018
