"""Input checks shared by the modules: shapes, finiteness, joint numbers, counts, choices.

Every check raises a ``ValueError`` (or a subclass) that names the argument and
what it accepts, so bad input never turns into a silent wrong answer.
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Iterable

import numpy as np

from fttools.errors import JointNumberError

__all__ = [
    "as_angles",
    "as_batch",
    "as_choice",
    "as_float_array",
    "as_int",
    "as_positive_scalar",
    "as_real",
    "as_unit_fraction",
    "joint_indices",
    "options_object",
    "validate_weight",
]


def as_float_array(value, name: str) -> np.ndarray:
    """Convert to a float64 array and refuse NaN or infinity."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return arr


#: The largest ``|angle|`` accepted as an input angle, in radians: ten thousand turns.
#: An angle is used modulo 2π, and float64 resolves an angle of magnitude ``A`` only
#: to ``A · 2.2e-16``: at 2π·1e4 that is 1.4e-11 rad, below the package's angle
#: tolerances (1e-9 rad and more), while an angle of 1e20 keeps no digit of its
#: remainder modulo 2π.
MAX_ANGLE = 2 * np.pi * 1e4


def as_angles(value, name: str, *, degrees: bool = False) -> np.ndarray:
    """Finite angles whose magnitude is at most :data:`MAX_ANGLE`, as a float64 array.

    ``degrees=True`` reads (and reports) the values in degrees; the bound is the
    same ten thousand turns.

    Examples
    --------
    >>> as_angles([0.5, -3.0], "q").tolist()
    [0.5, -3.0]
    >>> as_angles([1e20, 70.0], "q0", degrees=True)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: q0: 1e+20 degrees is beyond ±3.6e+06 degrees (ten thousand turns), ...
    """
    arr = as_float_array(value, name)
    if degrees:
        bound, unit, turn = float(np.degrees(MAX_ANGLE)), "degrees", "(-180, 180]"
    else:
        bound, unit, turn = MAX_ANGLE, "rad", "(-π, π]"
    big = np.abs(arr) > bound
    if np.any(big):
        worst = float(arr[big].flat[np.argmax(np.abs(arr[big]))])
        raise ValueError(
            f"{name}: {worst:g} {unit} is beyond ±{bound:.2g} {unit} (ten thousand turns), "
            f"where an angle loses its precision modulo a turn; give angles within a turn, "
            f"e.g. in {turn}"
        )
    return arr


def as_batch(value, size: int, name: str) -> np.ndarray:
    """A float64 array of shape ``(..., size)`` with finite entries."""
    arr = as_float_array(value, name)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(
            f"{name} must have shape ({size},) or (..., {size}), got shape {arr.shape}"
        )
    return arr


def as_positive_scalar(value, name: str) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    arr = as_float_array(value, name)
    if arr.ndim != 0 or not arr > 0:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(arr)


def joint_indices(joints, n: int) -> tuple[int, ...]:
    """Zero-based indices of 1-based joint numbers, checked against ``1..n``.

    ``joints`` is a joint number or an iterable of joint numbers; an empty
    iterable means no joint.
    """
    if isinstance(joints, (int, np.integer)) and not isinstance(joints, bool):
        numbers = [int(joints)]
    elif isinstance(joints, Iterable) and not isinstance(joints, (str, bytes)):
        numbers = list(joints)
    else:
        raise JointNumberError(f"joint numbers must be integers in 1..{n}, got {joints!r}")
    if len(numbers) > n:
        # Most likely one joint number per configuration: the message must not echo them all.
        raise JointNumberError(
            f"joint numbers name the locked joints of one arm, at most {n}, got {len(numbers)};"
            f" for a different lock per configuration pass a boolean mask of shape (..., {n})"
        )
    out = []
    for j in numbers:
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)):
            raise JointNumberError(f"joint numbers must be integers in 1..{n}, got {j!r}")
        if not 1 <= j <= n:
            raise JointNumberError(f"joint {j} is out of range 1..{n} (joints are numbered from 1)")
        out.append(int(j) - 1)
    if len(set(out)) != len(out):
        raise JointNumberError(f"joint numbers must be distinct, got {numbers!r}")
    return tuple(sorted(out))


def as_int(value, name: str, minimum: int | None = None) -> int:
    """An integer argument, checked: ``int`` or NumPy integer, never ``bool`` or ``3.0``.

    One rule for every count the package takes (points, steps, configurations,
    grid sizes, workers): a float is refused even when it is integral, so that
    ``configs=2.5`` and ``configs=3.0`` fail alike instead of one being silently
    truncated and the other accepted.

    Examples
    --------
    >>> as_int(3, "points", minimum=2)
    3
    >>> as_int(3.0, "points")
    Traceback (most recent call last):
    ...
    ValueError: points must be an integer, got 3.0
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        bound = "" if minimum is None else f" >= {minimum}"
        raise ValueError(f"{name} must be an integer{bound}, got {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def as_choice(value, name: str, choices) -> str:
    """One of ``choices``, else a ``ValueError`` that lists them.

    Examples
    --------
    >>> as_choice("task", "length", ("task", "joint"))
    'task'
    >>> as_choice("arc", "length", ("task", "joint"))
    Traceback (most recent call last):
    ...
    ValueError: length must be one of 'task', 'joint', got 'arc'
    """
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def as_real(value, name: str) -> float:
    """A real number (NaN allowed, never ``bool``), as a float."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if isinstance(value, np.complexfloating):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    return float(value)


def as_unit_fraction(value, name: str) -> float:
    """A number in ``[0, 1)`` (e.g. a zero band), as a float.

    Examples
    --------
    >>> as_unit_fraction(0.02, "zero_band")
    0.02
    >>> as_unit_fraction(1.0, "zero_band")
    Traceback (most recent call last):
    ...
    ValueError: zero_band must be a number in [0, 1), got 1.0
    """
    try:
        x = as_real(value, name)
    except ValueError:
        x = None
    if x is None or not 0.0 <= x < 1.0:
        raise ValueError(f"{name} must be a number in [0, 1), got {value!r}")
    return x


def validate_weight(weight, n: int) -> np.ndarray:
    """Check a weighting matrix ``W`` and return it as an ``(n, n)`` array.

    Parameters
    ----------
    weight : array_like, shape (n, n) or (n,)
        A symmetric positive definite matrix, or the positive diagonal of one.
    n : int
        Number of joints.

    Returns
    -------
    numpy.ndarray, shape (n, n)

    Raises
    ------
    ValueError
        If ``W`` has the wrong shape, is not symmetric, or is not positive definite.

    Examples
    --------
    >>> from fttools.util.validation import validate_weight
    >>> validate_weight([1.0, 2.0, 4.0], 3)
    array([[1., 0., 0.],
           [0., 2., 0.],
           [0., 0., 4.]])
    """
    W = as_float_array(weight, "W")
    if W.shape == (n,):
        W = np.diag(W)
    if W.shape != (n, n):
        raise ValueError(f"W must have shape ({n}, {n}) or ({n},), got shape {W.shape}")
    if not np.allclose(W, W.T, rtol=1e-12, atol=1e-12 * np.abs(W).max()):
        raise ValueError("W must be symmetric")
    try:
        np.linalg.cholesky(W)
    except np.linalg.LinAlgError:
        raise ValueError("W must be positive definite") from None
    return W


def options_object(
    value, keywords: dict, cls: type, name: str, *, caller=None, accepted=(), refused=()
):
    """``value``, an instance of ``cls``, or ``cls(**keywords)`` when it is ``None``.

    The one rule for an options object offered with its fields as flat keywords
    (``settings=`` or ``configs=…``, ``run=`` or ``workers=…``): either, not both.

    Parameters
    ----------
    value : cls or None
    keywords : dict
        The fields of ``cls`` given as keywords.
    cls : type
    name : str
        The name of the argument ``value`` (``"settings"``).
    caller : callable or str, optional
        The public function the keywords were passed to (default: ``cls``): a
        keyword that is none of ``cls``'s fields is a ``TypeError`` that names
        it, as Python names a function for its own unknown keywords, and lists
        its keyword-only parameters among the valid keywords.
    accepted : iterable of str, optional
        Other keywords that ``caller`` takes as flat keywords (another options
        object's fields), listed among the valid ones.
    refused : iterable of str, optional
        Fields of ``cls`` that ``caller`` refuses (it raises for them itself): not
        offered among the valid keywords.

    Raises
    ------
    TypeError
        For a keyword that is none of the fields of ``cls`` (naming ``caller``,
        the keyword, the nearest valid one and all of them), or ``value`` not a ``cls``.
    ValueError
        If both ``value`` and ``keywords`` are given, naming the keywords.

    Examples
    --------
    >>> from fractions import Fraction
    >>> options_object(None, {"numerator": 3}, Fraction, "fraction")
    Fraction(3, 1)
    >>> options_object(Fraction(1, 2), {"numerator": 3}, Fraction, "fraction")
    Traceback (most recent call last):
    ...
    ValueError: pass either fraction or its fields, not both (numerator)
    >>> def halve(fraction=None, *, exact=True, **fields):
    ...     return options_object(fraction, fields, Fraction, "fraction", caller=halve) / 2
    >>> halve(numerater=3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: halve() got an unexpected keyword argument 'numerater' (did you mean ...
    """
    fields = _field_names(cls)
    unknown = [] if fields is None else [k for k in keywords if k not in fields]
    if unknown:
        raise TypeError(_unexpected_keywords(unknown, cls, caller, accepted, refused))
    if value is None:
        return cls(**keywords)
    if keywords:
        raise ValueError(f"pass either {name} or its fields, not both ({', '.join(keywords)})")
    if not isinstance(value, cls):
        raise TypeError(
            f"{name} must be a {cls.__name__} (or pass its fields as keywords), "
            f"got {type(value).__name__} {value!r}"
        )
    return value


_NAMED = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


def _field_names(cls: type, *, offered: bool = False) -> tuple[str, ...] | None:
    """The public keywords ``cls(...)`` takes, or ``None`` if it takes any (``**kwargs``).

    Beside its signature, the names a wrapper of its ``__init__`` adds (the old name
    of a renamed field, still accepted for a release), unless ``offered``: the names
    a message offers.
    """
    try:
        params = list(inspect.signature(cls).parameters.values())
    except (TypeError, ValueError):  # no signature to read: nothing is known to be wrong
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return None
    names = tuple(p.name for p in params if p.kind in _NAMED and not p.name.startswith("_"))
    if offered:
        return names
    wrapper = list(inspect.signature(cls.__init__, follow_wrapped=False).parameters.values())
    return names + tuple(p.name for p in wrapper[1:] if p.kind in _NAMED and p.name not in names)


def _unexpected_keywords(unknown: list, cls: type, caller, accepted, refused=()) -> str:
    """The message of Python's own ``TypeError`` for ``unknown``, with the valid keywords."""
    caller = cls if caller is None else caller
    own = []
    if callable(caller) and not isinstance(caller, type):
        params = inspect.signature(caller).parameters.values()
        own = [p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY]
    valid = list(dict.fromkeys([*own, *(_field_names(cls, offered=True) or ()), *accepted]))
    valid = [name for name in valid if name not in refused]
    title = caller if isinstance(caller, str) else caller.__qualname__
    plural = "s" if len(unknown) > 1 else ""
    close = difflib.get_close_matches(unknown[0], valid, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return (
        f"{title}() got an unexpected keyword argument{plural} {', '.join(map(repr, unknown))}"
        f"{hint}; valid keywords: {', '.join(valid)}"
    )
