"""Import paths of earlier releases, kept for one release with a :class:`DeprecationWarning`.

flatarm's modules moved into one package per layer (``flatarm.flatness`` is now
:mod:`flatarm.planning.planner`, ``flatarm.robustness`` is
:mod:`flatarm.analysis.sensitivity`, ...).  :func:`install` puts a finder on
:data:`sys.meta_path` that answers an old module name with the new module
itself (so ``monkeypatch`` and ``isinstance`` see one object), with a warning.
Three old modules became packages of the same name (``flatarm.model``,
``flatarm.planning``, ``flatarm.dynamics``); :func:`moved_names` gives such a
package a module ``__getattr__`` that serves the old module's other names.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import types
import warnings

#: Old module -> the module that holds its contents now.
MOVED_MODULES = {
    "flatarm.errors": "flatarm.base.errors", "flatarm.io": "flatarm.base.io",
    "flatarm.extrema": "flatarm.base.extrema", "flatarm.polynomials": "flatarm.base.polynomials",
    "flatarm.kinematics": "flatarm.model.kinematics", "flatarm.limits": "flatarm.model.limits",
    "flatarm.parameters": "flatarm.model.parameters", "flatarm.scenario": "flatarm.files.scenario_file",
    "flatarm.schema": "flatarm.files.schema", "flatarm.schema_errors": "flatarm.files.schema_errors",
    "flatarm.flatness": "flatarm.planning.planner", "flatarm.via": "flatarm.planning.via",
    "flatarm.robust": "flatarm.planning.robust", "flatarm.robust_bounds": "flatarm.planning.bounds",
    "flatarm.shaping": "flatarm.planning.shapers", "flatarm.closed_form": "flatarm.dynamics.linear_response",
    "flatarm.motions": "flatarm.dynamics.motions", "flatarm.servo": "flatarm.dynamics.servo",
    "flatarm.gravity": "flatarm.dynamics.gravity", "flatarm.settling": "flatarm.dynamics.settling",
    "flatarm.stick_slip": "flatarm.dynamics.stick_slip", "flatarm.merit": "flatarm.dynamics.merit",
    "flatarm.integration": "flatarm.dynamics.integration", "flatarm.evaluate": "flatarm.analysis.evaluate",
    "flatarm.executors": "flatarm.analysis.executors", "flatarm.batch": "flatarm.analysis.study",
    "flatarm.valley": "flatarm.analysis.valley", "flatarm.design": "flatarm.analysis.design",
    "flatarm.design_scaling": "flatarm.analysis.design_scaling", "flatarm.robustness": "flatarm.analysis.sensitivity",
    "flatarm.mintime": "flatarm.analysis.min_time", "flatarm.mintime.bound": "flatarm.analysis.min_time.bound",
    "flatarm.mintime.programs": "flatarm.analysis.min_time.programs", "flatarm.engines": "flatarm.analysis",
    "flatarm.engines.mujoco_replay": "flatarm.analysis.mujoco_replay", "flatarm.plotting": "flatarm.drawing",
    "flatarm.plotting.paper": "flatarm.drawing.paper", "flatarm.plotting.results": "flatarm.drawing.results",
    "flatarm.plotting.animation": "flatarm.drawing.animation", "flatarm.outputs": "flatarm.drawing.outputs",
    "flatarm.cli.bench": "flatarm.cli.experiment",
}


def _warn(old: str, new: str) -> None:
    warnings.warn(f"{old} moved to {new}; the old path goes in the next release", DeprecationWarning, stacklevel=3)


class _MovedModuleFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Answers an old module name with the new module object itself (one object: patches and isinstance agree)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname not in MOVED_MODULES or fullname in SHADOWED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec):
        _warn(spec.name, MOVED_MODULES[spec.name])
        module = importlib.import_module(MOVED_MODULES[spec.name])
        spec.loader_state = module.__spec__  # the import system sets __spec__ to the old name's: put it back
        return module

    def exec_module(self, module):
        """Nothing to run (the new module is already imported): only the module's own spec is restored."""
        module.__spec__ = module.__spec__.loader_state


class _MovedModule(types.ModuleType):
    """An old module name that is also a public function of flatarm (``flatarm.evaluate``).

    Imported through the finder, the module would be bound as the package's attribute in place of the function;
    this stand-in, registered in :data:`sys.modules` beforehand, is never bound, and forwards every attribute read
    or written to the new module, with a warning.
    """

    def __init__(self, old: str, new: str):
        super().__init__(old, f"Moved to :mod:`{new}`.")
        self.__dict__["_new"] = new

    def _target(self):
        return importlib.import_module(self.__dict__["_new"])

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        _warn(f"{self.__name__}.{name}", f"{self.__dict__['_new']}.{name}")
        return getattr(self._target(), name)

    def __setattr__(self, name: str, value) -> None:
        setattr(self._target(), name, value)

    def __dir__(self):
        return dir(self._target())


#: Old module names that are also attributes of the flatarm package (a public function of the same name).
SHADOWED = frozenset({"flatarm.evaluate"})


def install() -> None:
    """Put the finder of old module names on :data:`sys.meta_path` and the stand-ins in :data:`sys.modules` (once)."""
    if not any(isinstance(finder, _MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _MovedModuleFinder())
    for old in SHADOWED:
        sys.modules.setdefault(old, _MovedModule(old, MOVED_MODULES[old]))


def moved_names(package: str, old_home: str):
    """A module ``__getattr__`` for ``package`` serving, with a warning, the names the old module of that name had.

    Parameters
    ----------
    package : str
        The package that replaced a module of the same name (``"flatarm.dynamics"``).
    old_home : str
        The module that now holds the old module's contents (``"flatarm.dynamics.simulation"``).
    """

    def __getattr__(name: str):
        home = importlib.import_module(old_home)
        if name.startswith("__") or not hasattr(home, name):
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        _warn(f"{package}.{name}", f"{old_home}.{name}")
        return getattr(home, name)

    return __getattr__
