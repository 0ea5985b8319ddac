"""The import paths of the release before the layers became packages still work, with a DeprecationWarning."""

import importlib
import sys
import warnings

import pytest

import flatarm
from flatarm.base.deprecation import MOVED_MODULES, SHADOWED, _MovedModule


@pytest.mark.parametrize("old, new", sorted(MOVED_MODULES.items()))
def test_old_module_is_the_new_one_with_a_warning(old, new, monkeypatch):
    module = importlib.import_module(new)
    monkeypatch.delitem(sys.modules, old, raising=False)  # as if first imported here
    if old in SHADOWED:
        monkeypatch.setitem(sys.modules, old, _MovedModule(old, new))
        public = next(n for n in sorted(vars(module)) if not n.startswith("_"))
        with pytest.warns(DeprecationWarning, match=rf"{old}\.{public} moved to {new}\.{public}"):
            assert getattr(importlib.import_module(old), public) is getattr(module, public)
        return
    with pytest.warns(DeprecationWarning, match=rf"{old} moved to {new};"):
        assert importlib.import_module(old) is module
    assert module.__spec__.name == new and module.__name__ == new  # relative imports inside it still resolve


def test_from_import_of_an_old_path(monkeypatch):
    monkeypatch.delitem(sys.modules, "flatarm.flatness", raising=False)
    with pytest.warns(DeprecationWarning, match="flatarm.flatness moved to flatarm.planning.planner"):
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
        import flatarm.evaluate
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


def test_a_patch_through_the_old_path_is_undone():
    """pytest's undo restores what was there: the module's own value, not a deletion (a stand-in's __dict__ is
    empty)."""
    import flatarm.planning.robust as robust

    before = robust.END_TOLERANCE
    with pytest.MonkeyPatch.context() as patch, warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        patch.setattr(importlib.import_module("flatarm.robust"), "END_TOLERANCE", 0.5)
    assert before == robust.END_TOLERANCE
