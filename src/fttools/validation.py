"""Input checks shared by the modules: shapes, finiteness, joint numbers."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .errors import JointNumberError


def as_float_array(value, name: str) -> np.ndarray:
    """Convert to a float64 array and refuse NaN or infinity."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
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
