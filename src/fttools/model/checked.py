"""A desired position checked once, at the boundary, and trusted inside.

A public entry point (a sweep, a target analysis, a sink scan) checks ``x_d``
once — reachable by the arm, off the singular boundaries of the workspace — and
hands the :class:`CheckedTarget` inward; every function that takes ``xd``
accepts it and skips the check (:func:`target_position`), so a sweep checks its
target a bounded number of times however fine its grid (``tests/test_checked.py``
counts). A plain array is checked as before, so that each function stays a safe
entry point of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fttools.model.arm import PlanarArm

__all__ = ["CheckedTarget", "check_target", "target_position"]


@dataclass(frozen=True, eq=False)
class CheckedTarget:
    """``x_d`` of shape ``(m,)`` or ``(..., m)``, checked reachable by ``arm`` (read-only).

    Build it with :func:`check_target`; pass it wherever a function takes ``xd``.
    Constructed directly, it asserts that ``xd`` was checked already (a function
    that has checked its input wraps what it passes on, so that nothing inward
    checks again).
    """

    arm: PlanarArm
    xd: np.ndarray

    def __array__(self, dtype=None, copy=None):
        return self.xd if dtype is None else self.xd.astype(dtype)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.xd.shape

    def __len__(self) -> int:
        return len(self.xd)

    def __getitem__(self, index) -> CheckedTarget:
        """Rows of a checked batch are checked: ``target[rows]`` stays a :class:`CheckedTarget`."""
        return CheckedTarget(self.arm, self.xd[index])

    def rows(self):
        """The targets of a batch ``(N, m)``, each a :class:`CheckedTarget` of shape ``(m,)``."""
        return [CheckedTarget(self.arm, row) for row in self.xd.reshape(-1, self.xd.shape[-1])]

    def __repr__(self) -> str:
        return f"CheckedTarget({self.arm!r}, xd={self.xd.tolist()})"


def check_target(arm: PlanarArm, xd, name: str = "x_d") -> CheckedTarget:
    """Check ``xd`` once (:meth:`PlanarArm.check_reachable`) and wrap it for passing inward.

    A :class:`CheckedTarget` of the same arm is returned as it is.

    Raises
    ------
    UnreachableTargetError
        If ``xd`` (any row of it) is out of reach.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.model.checked import check_target, target_position
    >>> arm = PlanarArm()
    >>> target = check_target(arm, [1.5, 1.5])
    >>> target_position(arm, target)
    array([1.5, 1.5])
    """
    if isinstance(xd, CheckedTarget) and xd.arm == arm:
        return xd
    x = np.array(arm.check_reachable(xd, name), dtype=np.float64)
    x.setflags(write=False)
    return CheckedTarget(arm, x)


def target_position(arm: PlanarArm, xd, name: str = "x_d") -> np.ndarray:
    """``xd`` as an array: a :class:`CheckedTarget` of ``arm`` is trusted, anything else checked.

    Returns the array :meth:`PlanarArm.check_reachable` returns (the same values;
    read-only when it comes from a :class:`CheckedTarget`).
    """
    if isinstance(xd, CheckedTarget) and xd.arm == arm:
        return xd.xd
    return arm.check_reachable(xd, name)
