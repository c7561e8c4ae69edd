"""The axes a figure draws on: new or given, set up for joint space or task space.

Joint axes are labelled with the paper's joint numbers (from 1) and span the
torus in degrees, ``(-180°, 180°]``; task axes are equal-aspect with the
workspace boundary. Also the one check every figure of a result makes: that it
was given the result it draws (a ``TypeError`` naming the argument).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from fttools.model.arm import PlanarArm

__all__ = [
    "axes_or_new",
    "limits_around",
    "require_type",
    "setup_joint_axes",
    "setup_joint_axes_3d",
    "setup_task_axes",
]


def axes_or_new(ax):
    """``ax``, or the axes of a new figure when ``ax`` is ``None``."""
    if ax is None:
        _, ax = plt.subplots()
    return ax


def require_type(value, kind: type, name: str, source: str) -> None:
    """``TypeError`` naming the argument unless ``value`` is a ``kind`` (made by ``source``)."""
    if not isinstance(value, kind):
        raise TypeError(
            f"{name} must be a {kind.__name__} (from {source}), got {type(value).__name__}"
        )


def setup_joint_axes(ax, joints=(1, 2), *, limits=None):
    """Label and bound axes that show two joint angles in degrees.

    Parameters
    ----------
    joints : tuple of two int
        Joint numbers (from 1) on the horizontal and vertical axes.
    limits : ((float, float), (float, float)), optional
        Degrees to show; default the whole torus, ``(-180°, 180°]`` on both axes.
    """
    i, j = joints
    if limits is None:
        ax.set_xlim(-180, 180)
        ax.set_ylim(-180, 180)
        ax.set_xticks(np.arange(-180, 181, 90))
        ax.set_yticks(np.arange(-180, 181, 90))
    else:
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
    ax.set_xlabel(f"joint {i}, $q_{i}$ (deg)")
    ax.set_ylabel(f"joint {j}, $q_{j}$ (deg)")
    ax.set_aspect("equal")
    return ax


def setup_task_axes(
    ax, arm: PlanarArm, *, margin: float = 0.15, workspace: bool = True, limits=None
):
    """Equal-aspect task-space axes with the workspace boundary.

    ``limits = ((xmin, xmax), (ymin, ymax))`` zooms in; by default the axes
    show the whole workspace with a relative ``margin``.
    """
    r = arm.reach * (1 + margin)
    if limits is None:
        limits = ((-r, r), (-r, r))
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    ax.set_aspect("equal")
    ax.set_xlabel("$x$")
    ax.set_ylabel("$y$")
    if workspace:
        t = np.linspace(0, 2 * np.pi, 361)
        ax.plot(arm.reach * np.cos(t), arm.reach * np.sin(t), color="0.7", lw=0.8, zorder=0)
        if arm.inner_radius > 0:
            ax.plot(
                arm.inner_radius * np.cos(t),
                arm.inner_radius * np.sin(t),
                color="0.7",
                lw=0.8,
                zorder=0,
            )
    return ax


def limits_around(points, *, margin: float = 0.1, square: bool = True):
    """Axis limits that frame 2-D points ``(k, 2)`` with a relative margin.

    With ``square=True`` both axes get the same span (for equal-aspect plots).

    Examples
    --------
    >>> from fttools.plotting import limits_around
    >>> limits_around([[0.0, 0.0], [2.0, 1.0]], margin=0.0)
    ((0.0, 2.0), (-0.5, 1.5))
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    lo, hi = p.min(axis=0), p.max(axis=0)
    center, half = (lo + hi) / 2, (hi - lo) / 2
    if square:
        half = np.full(2, half.max())
    half = np.maximum(half * (1 + margin), 1e-9)
    return tuple((float(c - h), float(c + h)) for c, h in zip(center, half, strict=True))


def setup_joint_axes_3d(ax, joints=(1, 2, 3)):
    """Label and bound 3-D axes that show three joint angles in degrees, on the whole torus."""
    for axis, joint in zip("xyz", joints, strict=True):
        getattr(ax, f"set_{axis}label")(f"$q_{joint}$ (deg)")
        getattr(ax, f"set_{axis}lim")(-180, 180)
        getattr(ax, f"set_{axis}ticks")([-180, -90, 0, 90, 180])
    return ax
