"""Whether a failed arm can still reach ``x_d`` with its locked angles (paper §III).

A locked joint leaves the planar arm an annulus of reachable positions
(:meth:`fttools.model.arm.PlanarArm.failed_workspace`); a target outside it is
never reached, whatever the motion does. :func:`fttools.theory.motion.simulate_motion`
decides such rows without simulating them where asked (``unreachable="stop"``).
"""

from __future__ import annotations

import numpy as np

from fttools.model.arm import PLANAR_CHAIN, PlanarArm
from fttools.model.field import locked_mask
from fttools.theory.velocities import broadcast_inputs

__all__ = ["reachable_rows", "target_reachable"]

#: ``x_d`` within this fraction of the reach outside the failed arm's annulus still
#: counts as reachable (it would be reached only at a singular configuration).
UNREACHABLE_MARGIN = 1e-9


def target_reachable(arm: PlanarArm, q, xd, failed) -> np.ndarray:
    """Whether each failed arm can still reach ``x_d`` with its locked angles (§III).

    The closed-form annulus of :meth:`PlanarArm.failed_workspace` per row, with
    :data:`UNREACHABLE_MARGIN`; a healthy row, the pose task or a spatial arm is True.

    Parameters
    ----------
    arm : PlanarArm
    q : array_like, shape (..., n)
    xd : array_like, shape (..., m)
    failed : int, sequence of int, or bool array
        Locked joints, as for :func:`simulate_motion`.

    Returns
    -------
    numpy.ndarray of bool, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.theory.reachable import target_reachable
    >>> arm = PlanarArm([1.0, 0.7, 0.4])
    >>> q = np.radians([[30, 10, 40], [30, 90, 40]])
    >>> target_reachable(arm, q, [0.735, 0.735], failed=2).tolist()
    [False, True]
    """
    q, xd, batch = broadcast_inputs(arm, q, xd)
    locked = locked_mask(failed, arm.n, batch)
    N = int(np.prod(batch, dtype=np.int64))
    return reachable_rows(
        arm, q.reshape(N, arm.n), xd.reshape(N, arm.m), locked.reshape(N, arm.n)
    ).reshape(batch)


def reachable_rows(arm: PlanarArm, q, xd, locked) -> np.ndarray:
    """:func:`target_reachable` for flat rows already checked: ``q`` (N, n), ``xd`` (N, m),
    ``locked`` (N, n) of bool; one annulus per pattern of locked joints."""
    out = np.ones(len(q), dtype=bool)
    # The annulus is a planar positioner's; a pose, or a spatial arm, has no closed form
    # (its motions are simulated, and end where they end).
    if arm.task != "position" or PLANAR_CHAIN not in arm.capabilities or not locked.any():
        return out
    patterns, inverse = np.unique(locked, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    margin = UNREACHABLE_MARGIN * arm.reach
    for k, pattern in enumerate(patterns):
        if not pattern.any():
            continue
        rows = np.flatnonzero(inverse == k)
        center, inner, outer = arm.failed_workspace(q[rows], (np.flatnonzero(pattern) + 1).tolist())
        r = np.linalg.norm(xd[rows] - center, axis=-1)
        out[rows] = (r >= inner - margin) & (r <= outer + margin)
    return out
