"""Drawing arms and their paths: the arm at a configuration, task-space and joint-space paths.

Joint-space paths are drawn in degrees on the torus ``(-180°, 180°]`` and broken
where they cross its seams, so a path that wraps draws as it moves.
"""

from __future__ import annotations

import numpy as np

from fttools.model.arm import PlanarArm
from fttools.plotting.axes import axes_or_new
from fttools.util.circle import to_degrees

__all__ = ["plot_arm", "plot_joint_path", "plot_joint_path_3d", "plot_task_path"]


def plot_arm(
    arm: PlanarArm,
    q,
    ax=None,
    *,
    color="C0",
    alpha: float = 1.0,
    linewidth: float = 3.0,
    label: str | None = None,
    joints: bool = True,
    zorder: float = 3,
):
    """Draw the arm at one configuration ``(n,)`` or several ``(k, n)``.

    Links are lines, joints open circles, the base a filled square and the
    end effector a filled dot.

    Returns
    -------
    list of matplotlib.lines.Line2D

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from fttools import PlanarArm
    >>> from fttools.plotting import plot_arm
    >>> lines = plot_arm(PlanarArm(), [0.3, 0.6, -0.4])
    >>> len(lines)
    1
    """
    ax = axes_or_new(ax)
    pts = arm.joint_positions(q).reshape(-1, arm.n + 1, 2)
    lines = []
    for k, p in enumerate(pts):
        (line,) = ax.plot(
            p[:, 0],
            p[:, 1],
            "-",
            color=color,
            alpha=alpha,
            linewidth=linewidth,
            solid_capstyle="round",
            label=label if k == 0 else None,
            zorder=zorder,
        )
        lines.append(line)
        if joints:
            ax.plot(
                p[1:-1, 0],
                p[1:-1, 1],
                "o",
                ms=5,
                mfc="white",
                mec=color,
                alpha=alpha,
                zorder=zorder + 0.1,
            )
            ax.plot(p[-1, 0], p[-1, 1], "o", ms=5, color=color, alpha=alpha, zorder=zorder + 0.1)
    ax.plot(0.0, 0.0, "ks", ms=7, zorder=zorder + 0.2)
    return lines


def plot_task_path(arm: PlanarArm, q, ax=None, **line_kw):
    """Draw the end-effector path of a joint-space path ``(k, n)``.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    ax = axes_or_new(ax)
    x = arm.fkine(q)
    (line,) = ax.plot(x[:, 0], x[:, 1], **line_kw)
    return line


def _break_at_wraps(a: np.ndarray, b: np.ndarray, jump: float = 180.0):
    """Insert NaN breaks where a wrapped coordinate jumps across ±180° (for drawing only)."""
    jumps = (np.abs(np.diff(a)) > jump) | (np.abs(np.diff(b)) > jump)
    if not np.any(jumps):
        return a, b
    idx = np.flatnonzero(jumps) + 1
    return np.insert(a, idx, np.nan), np.insert(b, idx, np.nan)


def plot_joint_path(q, ax=None, *, joints=(1, 2), **line_kw):
    """Draw a joint-space path ``(k, n)`` in the plane of two joints, in degrees.

    Angles are wrapped to ``(-180°, 180°]`` and the line is broken where it
    crosses the seam, so paths on the torus draw correctly.

    Parameters
    ----------
    q : array_like, shape (k, n)
        Configurations in radians.
    joints : tuple of two int
        Joint numbers (from 1) for the horizontal and vertical axes.

    Returns
    -------
    matplotlib.lines.Line2D
    """
    ax = axes_or_new(ax)
    q = np.asarray(q, dtype=np.float64)
    i, j = joints
    if not (1 <= i <= q.shape[-1] and 1 <= j <= q.shape[-1]):
        raise ValueError(f"joints must be numbers in 1..{q.shape[-1]}, got {joints}")
    a, b = _break_at_wraps(to_degrees(q[..., i - 1]), to_degrees(q[..., j - 1]))
    (line,) = ax.plot(a, b, **line_kw)
    return line


def plot_joint_path_3d(q, ax, *, joints=(1, 2, 3), **line_kw):
    """Draw a joint-space path ``(k, n)`` on 3-D axes in degrees, broken at the ±180° seams."""
    q = np.asarray(q, dtype=np.float64)
    if len(joints) != 3 or not all(1 <= j <= q.shape[-1] for j in joints):
        raise ValueError(f"joints must be three numbers in 1..{q.shape[-1]}, got {joints}")
    deg = to_degrees(q[..., [j - 1 for j in joints]])
    jumps = np.any(np.abs(np.diff(deg, axis=0)) > 180.0, axis=-1)
    idx = np.flatnonzero(jumps) + 1
    deg = np.insert(deg, idx, np.nan, axis=0)
    (line,) = ax.plot(deg[:, 0], deg[:, 1], deg[:, 2], **line_kw)
    return line
