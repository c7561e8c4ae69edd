"""Drawing spatial arms: the arm in 3-D at a few configurations, manifolds in joint-space planes.

A spatial arm's self-motion manifolds are curves in seven joint angles: they are drawn as
their projections onto planes of two joints (degrees, continuous along the curve), and the
arm itself as its chain of joint origins in the base frame.
"""

from __future__ import annotations

import numpy as np

from fttools.util.circle import to_degrees

__all__ = ["plot_manifold_projections", "plot_spatial_arm"]


def plot_spatial_arm(arm, q, ax=None, *, color="C0", alpha: float = 1.0, label=None,
                     linewidth: float = 2.5):  # fmt: skip
    """Draw a spatial arm at one configuration ``(n,)`` or several ``(k, n)`` on 3-D axes.

    The base, every joint's origin and the tool point (:meth:`SpatialArm.joint_positions`)
    joined by lines; the tool a filled dot. Returns the lines drawn.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import numpy as np
    >>> from fttools.model.robots import robot
    >>> from fttools.plotting.spatial import plot_spatial_arm
    >>> len(plot_spatial_arm(robot("panda"), np.zeros((2, 7))))
    2
    """
    import matplotlib.pyplot as plt

    if ax is None:
        ax = plt.figure().add_subplot(projection="3d")
    points = arm.joint_positions(q).reshape(-1, arm.n + 2, 3)
    lines = []
    for k, p in enumerate(points):
        (line,) = ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", color=color, alpha=alpha,
                          linewidth=linewidth, markersize=3,
                          label=label if k == 0 else None)  # fmt: skip
        ax.scatter(*p[-1], color=color, alpha=alpha, s=30)
        lines.append(line)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    return lines


def plot_manifold_projections(motion, pairs=((1, 2), (3, 4), (5, 6)), axes=None):
    """The manifolds of a :class:`~fttools.theory.manifolds.SelfMotion` in planes of two joints.

    ``pairs`` are joint numbers (from 1); one axes each (new ones when ``axes`` is
    omitted). Angles in degrees on ``(-180°, 180°]``, each curve broken where it crosses
    a seam of the torus. Returns the axes.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, len(pairs), figsize=(3.3 * len(pairs), 3.1))
    axes = np.atleast_1d(axes)
    for ax, (a, b) in zip(axes, pairs, strict=True):
        for k, manifold in enumerate(motion, start=1):
            q = to_degrees(manifold.trace[:, [a - 1, b - 1]])
            # A jump of more than half a turn between neighbours is a seam, not a move.
            seam = np.any(np.abs(np.diff(q, axis=0)) > 180.0, axis=-1)
            q = np.insert(q, np.flatnonzero(seam) + 1, np.nan, axis=0)
            ax.plot(q[:, 0], q[:, 1], lw=1.3, color=f"C{(k - 1) % 10}", label=f"manifold {k}")
        ax.set_xlim(-180, 180)
        ax.set_ylim(-180, 180)
        ax.set_xlabel(f"$q_{a}$ (°)")
        ax.set_ylabel(f"$q_{b}$ (°)")
    return axes
