"""Lazy public facades: a package's names imported from their modules on first use.

A facade (``fttools``, ``fttools.theory``, …) lists which module each of its
public names lives in; nothing is imported until a name is asked for, so that
``import fttools`` stays light (no numba, no matplotlib, no python-control)
and a layer's facade never drags in the layers above it. The pattern is
SPEC 1's (``lazy_loader.attach``) with a table instead of stub files.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Iterable, Mapping

__all__ = ["attach"]


def attach(
    package: str,
    submodules: Iterable[str] = (),
    names: Mapping[str, str] | None = None,
    deprecated: Mapping[str, tuple[str, str]] | None = None,
):
    """``(__getattr__, __dir__, __all__)`` for a package whose attributes load on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    submodules : iterable of str
        Modules (or subpackages) of the package, by name relative to it,
        available as attributes: ``fttools.theory`` imports ``fttools/theory``
        when it is first read.
    names : mapping of str to str
        Public name → the module it is defined in (absolute, ``"fttools.model.arm"``).
    deprecated : mapping of str to (str, str)
        Old name → (its new public path ``"fttools.analyse_sequence"``, the
        release it goes away in): reading it warns with :class:`DeprecationWarning`
        and returns the new object.

    Examples
    --------
    >>> __getattr__, __dir__, __all__ = attach(
    ...     "fttools.util", ["circle"], {"AngleSet": "fttools.util.circle"}
    ... )
    >>> __getattr__("AngleSet").__name__
    'AngleSet'
    >>> __all__
    ['AngleSet', 'circle']
    """
    submodules = frozenset(submodules)
    names = dict(names or {})
    deprecated = dict(deprecated or {})

    def __getattr__(name: str):
        if name in names:
            return getattr(importlib.import_module(names[name]), name)
        if name in submodules:
            return importlib.import_module(f"{package}.{name}")
        if name in deprecated:
            new, release = deprecated[name]
            warnings.warn(
                f"{package}.{name} is deprecated and goes away in fttools {release}: use {new}",
                DeprecationWarning,
                stacklevel=2,
            )
            try:  # a module (an old module path) ...
                return importlib.import_module(new)
            except ModuleNotFoundError:  # ... or a name in one
                module, _, attribute = new.rpartition(".")
                return getattr(importlib.import_module(module), attribute)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(names) | submodules)

    return __getattr__, __dir__, sorted(set(names) | submodules)
