"""Old spellings kept for one release: renamed functions, keywords and positional arguments.

Every alias warns with :class:`DeprecationWarning`, names the new spelling and the
release that drops the old one (:data:`REMOVED_IN`), and is listed in
``CHANGELOG.md``.
"""

from __future__ import annotations

import functools
import inspect
import warnings

__all__ = ["deprecated_alias", "keyword_only", "renamed_keywords", "warn_renamed"]

#: The release that drops the old spellings.
REMOVED_IN = "0.3"


def warn_renamed(old: str, new: str) -> None:
    """Warn that ``old`` is deprecated in favour of ``new`` (from the caller's caller)."""
    _warn(old, new, stacklevel=4)


def _warn(old: str, new: str, stacklevel: int = 3) -> None:
    warnings.warn(
        f"{old} is deprecated and goes away in fttools {REMOVED_IN}: use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def deprecated_alias(function, old_name: str):
    """``function`` under its old name: the same call, with a warning.

    Examples
    --------
    >>> import warnings
    >>> def analyse_things(x):
    ...     return 2 * x
    >>> things_analysis = deprecated_alias(analyse_things, "things_analysis")
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     things_analysis(2), str(caught[0].message)[:50]
    (4, 'things_analysis is deprecated and goes away in ftt')
    """

    @functools.wraps(function)
    def alias(*args, **kwargs):
        _warn(old_name, function.__name__)
        return function(*args, **kwargs)

    alias.__name__ = alias.__qualname__ = old_name
    alias.__doc__ = f"Deprecated alias of :func:`{function.__module__}.{function.__name__}`."
    return alias


def keyword_only(*names: str):
    """Accept ``names`` (now keyword-only) positionally for one release, with a warning.

    Decorate a function whose signature already has ``names`` after ``*``; a call
    that passes them positionally (in that order, after the positional
    parameters) still works and warns.

    Examples
    --------
    >>> import warnings
    >>> @keyword_only("law")
    ... def velocity(q, *, law=None):
    ...     return q, law
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     velocity(1, "pinv"), len(caught)
    ((1, 'pinv'), 1)
    """

    def decorate(function):
        parameters = inspect.signature(function).parameters.values()
        positional = sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in parameters)

        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            if len(args) > positional:
                extra = args[positional:]
                if len(extra) > len(names):
                    raise TypeError(
                        f"{function.__name__}() takes {positional} positional arguments "
                        f"(and {', '.join(names)} by keyword), got {len(args)}"
                    )
                for name, value in zip(names, extra, strict=False):
                    if name in kwargs:
                        raise TypeError(f"{function.__name__}() got {name!r} twice")
                    kwargs[name] = value
                _warn(
                    f"passing {', '.join(names[: len(extra)])} to {function.__name__} by position",
                    f"{names[0]}=...",
                )
                args = args[:positional]
            return function(*args, **kwargs)

        return wrapper

    return decorate


def renamed_keywords(**renames: str):
    """Accept old keyword names (``old="new"``) for one release, with a warning.

    Examples
    --------
    >>> import warnings
    >>> @renamed_keywords(singular_rcond="rcond")
    ... def simulate(*, rcond=1e-4):
    ...     return rcond
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     simulate(singular_rcond=1e-3), len(caught)
    (0.001, 1)
    """

    def decorate(function):
        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            for old, new in renames.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{function.__name__}() got both {old!r} and {new!r}")
                    _warn(f"the keyword {old!r} of {function.__qualname__}", f"{new}=")
                    kwargs[new] = kwargs.pop(old)
            return function(*args, **kwargs)

        return wrapper

    return decorate
