"""Drawing bounding boxes of self-motion manifolds: post-failure reachability (§III, Fig. 1).

A lock of joint ``i`` inside the range of its box leaves the target reachable
(eqs. 8-9); ranges through ±180° are drawn as pieces that meet at the seam.
"""

from __future__ import annotations

import itertools

import matplotlib.pyplot as plt
import numpy as np

from fttools.plotting.arm import plot_joint_path, plot_joint_path_3d
from fttools.plotting.axes import axes_or_new, require_type, setup_joint_axes, setup_joint_axes_3d

__all__ = ["plot_box", "plot_box_3d", "plot_reachability"]


def _arc_pieces_deg(interval) -> list[tuple[float, float]]:
    """An AngleSet as non-wrapping degree intervals within [-180, 180] for drawing."""
    return [(float(np.degrees(lo)), float(np.degrees(hi))) for lo, hi in interval.intervals]


def plot_box(box, ax=None, *, joints=(2, 3), **patch_kw):
    """Draw a manifold's bounding box in the plane of two joints, in degrees.

    Ranges through ±180° are drawn as two (or four) rectangles that meet at
    the seam; an unconstrained joint spans the whole axis.

    Parameters
    ----------
    box : fttools.theory.boxes.ManifoldBox
    joints : tuple of two int
        Joint numbers (from 1).

    Returns
    -------
    list of matplotlib.patches.Rectangle
    """
    from matplotlib.patches import Rectangle

    ax = axes_or_new(ax)
    i, j = joints
    style = {"fill": False, "lw": 1.5, "ls": "--"} | patch_kw
    patches = []
    for a0, a1 in _arc_pieces_deg(box.interval(i)):
        for b0, b1 in _arc_pieces_deg(box.interval(j)):
            patch = Rectangle((a0, b0), a1 - a0, b1 - b0, **style)
            ax.add_patch(patch)
            patches.append(patch)
            style.pop("label", None)
    return patches


def plot_box_3d(box, ax, *, joints=(1, 2, 3), **line_kw):
    """Draw the edges of a manifold's bounding box on 3-D axes (degrees)."""
    i, j, k = joints
    lines = []
    for a0, a1 in _arc_pieces_deg(box.interval(i)):
        for b0, b1 in _arc_pieces_deg(box.interval(j)):
            for c0, c1 in _arc_pieces_deg(box.interval(k)):
                corners = np.array(list(itertools.product((a0, a1), (b0, b1), (c0, c1))))
                for p, q in itertools.combinations(range(8), 2):
                    if np.count_nonzero(corners[p] != corners[q]) == 1:
                        seg = corners[[p, q]]
                        lines += ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], **line_kw)
                        line_kw.pop("label", None)
    return lines


def _closed(manifold) -> np.ndarray:
    """A manifold's points with the first repeated at the end, one turn on (a closed curve)."""
    return np.vstack([manifold.q, manifold.q[:1] + 2 * np.pi * manifold.winding])


def plot_reachability(boxes, *, joints=(2, 3), figsize=(11, 5)):
    """Fig. 1: the self-motion manifolds of a target and their bounding boxes (§III).

    Left, every manifold in joint space (3-D, degrees) with the edges of its box;
    right, the same in the plane of two joints, the boxes as rectangles. A lock
    of joint ``i`` inside the box's range for ``i`` leaves the target reachable.

    Parameters
    ----------
    boxes : fttools.theory.boxes.ReachabilityBoxes
        From :func:`~fttools.theory.boxes.bounding_boxes` (a 3-joint arm).
    joints : tuple of two int
        Joint numbers (from 1) of the right panel.
    figsize : (float, float)

    Returns
    -------
    matplotlib.figure.Figure

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §III, eqs. (8)-(9), Fig. 1.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from fttools import PlanarArm, bounding_boxes, paper
    >>> from fttools.plotting import plot_reachability
    >>> fig = plot_reachability(bounding_boxes(PlanarArm(), paper.FIG1_XD))
    >>> len(fig.axes)
    2
    """
    from fttools.theory.boxes import ReachabilityBoxes

    require_type(boxes, ReachabilityBoxes, "boxes", "fttools.bounding_boxes")
    if boxes.arm.n != 3:
        raise ValueError(f"Fig. 1 shows a 3-joint arm's joint space; this arm has {boxes.arm.n}")
    fig = plt.figure(figsize=figsize)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    for k, box in enumerate(boxes):
        color = f"C{k}"
        curve = _closed(box.manifold)
        plot_joint_path_3d(curve, ax3, color=color, lw=2, label=f"manifold {k + 1}")
        plot_box_3d(box, ax3, color=color, lw=0.8, ls="--")
        plot_joint_path(curve, ax2, joints=joints, color=color, lw=2, label=f"manifold {k + 1}")
        plot_box(box, ax2, joints=joints, edgecolor=color, label=f"box {k + 1}")
    setup_joint_axes_3d(ax3)
    ax3.view_init(elev=22, azim=-58)
    ax3.legend(loc="upper left", fontsize=9)
    setup_joint_axes(ax2, joints=joints)
    ax2.legend(loc="upper left", fontsize=9)
    x = boxes.x
    fig.suptitle(f"self-motion manifolds and bounding boxes of x = [{x[0]:g}, {x[1]:g}]")
    fig.tight_layout()
    return fig
