"""The module paths of fttools 0.1, kept for one release as deprecated aliases.

Before issue 25 every module sat flat in the package (``fttools.motion``,
``fttools.workspace``, …). Importing one of those paths still works: it warns
with :class:`DeprecationWarning` once and gives a module that reads each name
from where it lives now (``CHANGELOG.md`` lists the moves). The aliases go away
in fttools 0.3.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types
import warnings

__all__ = ["install"]

#: The release that drops the old paths.
REMOVED_IN = "0.3"

#: Old module path → the modules its public names live in now (searched in order).
MOVED_MODULES = {
    "fttools.arm": ("fttools.model.arm",),
    "fttools.basins": ("fttools.theory.basins",),
    "fttools.certificate": ("fttools.model.certificate",),
    "fttools.chunked": ("fttools.analysis.chunked",),
    "fttools.circle": ("fttools.util.circle",),
    "fttools.compiled": ("fttools.engine.healthy_kernel", "fttools.engine.failed_kernel"),
    "fttools.containers": ("fttools.util.containers",),
    "fttools.dop853": ("fttools.engine.dop853",),
    "fttools.field": ("fttools.model.field",),
    "fttools.grid": ("fttools.analysis.grid",),
    "fttools.initial": ("fttools.analysis.initial",),
    "fttools.inverse": ("fttools.model.inverse", "fttools.util.validation"),
    "fttools.law": ("fttools.model.law",),
    "fttools.measures": ("fttools.analysis.measures",),
    "fttools.motion": (
        "fttools.theory.motion",
        "fttools.theory.velocities",
        "fttools.theory.healthy",
        "fttools.theory.outcomes",
        "fttools.theory.options",
        "fttools.theory.convergence",
        "fttools.theory.reachable",
        "fttools.model.law",
        "fttools.model.field",
    ),
    "fttools.ode": ("fttools.engine.ode",),
    "fttools.procedure": (
        "fttools.analysis.procedure",
        "fttools.analysis.settings",
        "fttools.analysis.measures",
    ),
    "fttools.report": ("fttools.util.report",),
    "fttools.results": ("fttools.analysis.results",),
    "fttools.selfmotion": (
        "fttools.theory.manifolds",
        "fttools.theory.boxes",
        "fttools.theory.sampling",
        "fttools.theory.tracing",
        "fttools.model.ik3r",
    ),
    "fttools.sequence": ("fttools.analysis.sequence", "fttools.analysis.sequence_result"),
    "fttools.sink_scan": ("fttools.theory.sink_scan",),
    "fttools.sinks": ("fttools.theory.sinks",),
    "fttools.stability": ("fttools.theory.stability",),
    "fttools.stationary": ("fttools.theory.stationary",),
    "fttools.stationary_manifolds": ("fttools.theory.stationary_manifolds",),
    "fttools.store": ("fttools.util.store",),
    "fttools.target": ("fttools.analysis.target",),
    "fttools.timing": ("fttools.theory.timing",),
    "fttools.truth": ("fttools.analysis.truth",),
    "fttools.validation": ("fttools.util.validation",),
    "fttools.workspace": (
        "fttools.analysis.sweep",
        "fttools.analysis.settings",
        "fttools.analysis.memory",
        "fttools.analysis.driver",
        "fttools.analysis.grid",
        "fttools.analysis.target",
        "fttools.util.store",
    ),
}


class _MovedModule(types.ModuleType):
    """An old module path: each attribute read from the first new module that has it."""

    def __init__(self, name: str, targets: tuple[str, ...]):
        super().__init__(name, f"Deprecated alias of {', '.join(targets)}.")
        self.__targets = targets

    def __getattr__(self, attribute: str):
        if attribute.startswith("__"):
            raise AttributeError(attribute)
        for target in self.__targets:
            module = importlib.import_module(target)
            if hasattr(module, attribute):
                return getattr(module, attribute)
        raise AttributeError(
            f"module {self.__name__!r} (now {', '.join(self.__targets)}) has no attribute "
            f"{attribute!r}"
        )

    def __dir__(self):
        names = set()
        for target in self.__targets:
            names.update(dir(importlib.import_module(target)))
        return sorted(names)


class _MovedModuleFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED_MODULES:
            return importlib.machinery.ModuleSpec(fullname, self)
        return None

    def create_module(self, spec):
        targets = MOVED_MODULES[spec.name]
        warnings.warn(
            f"{spec.name} is deprecated and goes away in fttools {REMOVED_IN}: import from "
            f"{' or '.join(targets)} (or the public API, fttools)",
            DeprecationWarning,
            stacklevel=2,
        )
        return _MovedModule(spec.name, targets)

    def exec_module(self, module):
        pass


def install() -> None:
    """Make the old module paths importable (once; called by ``import fttools``)."""
    if not any(isinstance(f, _MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedModuleFinder())
