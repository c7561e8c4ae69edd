"""Phase portraits of the failed arm: basins and rest points (§IV-B, Fig. 2), sinks (§IV-C, Fig. 3).

In the slice of the locked joint, the basins of the rest points, the
separatrices between them and the rest points with their stability; over every
angle of the failed joint, the stationary manifolds split into sink and
non-sink segments.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from fttools.plotting.arm import plot_joint_path, plot_joint_path_3d
from fttools.plotting.axes import axes_or_new, require_type, setup_joint_axes, setup_joint_axes_3d
from fttools.util.circle import to_degrees

__all__ = ["plot_phase_portrait", "plot_sink_segments"]


def plot_phase_portrait(bmap, curves=(), ax=None, *, title=None):
    """Fig. 2: basins, separatrices and rest points of the failed arm in its locked slice (§IV-B).

    The basin of each attracting rest point is shaded in its own colour (cells
    from which the arm reaches no rest point are white), the separatrices (the
    saddles' stable manifolds) are drawn in black, and the rest points are
    marked: squares at ``x_d``, crosses away from it, each labelled with its
    stability.

    Parameters
    ----------
    bmap : fttools.theory.basins.BasinMap
        From :func:`~fttools.theory.basins.basin_map`; its rest points are drawn.
    curves : tuple of fttools.theory.basins.Separatrix, optional
        From :func:`~fttools.theory.basins.separatrices`.
    ax : matplotlib.axes.Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib.image.AxesImage

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §IV-B, Fig. 2.
    """
    from matplotlib.colors import to_rgb
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from fttools.theory.basins import BasinMap, Separatrix

    require_type(bmap, BasinMap, "bmap", "fttools.theory.basins.basin_map")
    curves = tuple(curves)
    for c in curves:
        require_type(c, Separatrix, "curves", "fttools.theory.basins.separatrices")
    ax = axes_or_new(ax)
    points = bmap.points
    # Light tints of the colour cycle, one per rest point; white for no rest point.
    tints = np.array([to_rgb(f"C{k % 10}") for k in range(len(points))])
    tints = 0.35 * tints + 0.65 if len(points) else np.zeros((0, 3))
    rgb = np.ones((*bmap.labels.shape, 3))
    for k in range(len(points)):
        rgb[bmap.labels == k] = tints[k]
    image = ax.imshow(
        np.transpose(rgb, (1, 0, 2)),
        origin="lower",
        extent=(-180, 180, -180, 180),
        interpolation="nearest",
        zorder=0,
    )
    a, b = bmap.joints
    for c in curves:
        plot_joint_path(c.q, ax, joints=(a, b), color="k", lw=1.6)
    handles = []
    for k, p in enumerate(points):
        marker, color = ("s", "C3") if p.at_target else ("X", "k")
        where = to_degrees(p.q[[a - 1, b - 1]])
        ax.plot(*where, marker, ms=9, color=color, zorder=5)
        ax.annotate(
            f"{k + 1}: {p.stability}",
            where,
            xytext=(7, 7),
            textcoords="offset points",
            fontsize=9,
            zorder=6,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
        )
        if np.any(bmap.labels == k):
            kind = "at $x_d$" if p.at_target else "erroneous"
            handles.append(Patch(color=tints[k], label=f"basin of rest point {k + 1} ({kind})"))
    if curves:
        handles.append(Line2D([], [], color="k", lw=1.6, label="separatrix"))
    if handles:
        ax.legend(handles=handles, loc="lower left", fontsize=8, framealpha=0.9)
    setup_joint_axes(ax, joints=(a, b))
    if title is None and points:
        locked = points[0].rest.joint
        title = f"joint {locked} locked at {to_degrees(points[0].q[locked - 1]):.4g}°"
    if title:
        ax.set_title(title)
    return image


def plot_sink_segments(analysis, ax=None):
    """Fig. 3: the stationary manifolds of a failed joint, split into sink and non-sink (§IV-C).

    Sink segments are drawn thin and red, non-sink segments thick and blue, on
    3-D axes in degrees.

    Parameters
    ----------
    analysis : fttools.theory.sinks.SinkAnalysis
        From :func:`~fttools.theory.sinks.analyse_sinks`.
    ax : 3-D matplotlib axes, optional
        ``projection="3d"``; a new figure's when omitted.

    Returns
    -------
    list of matplotlib.lines.Line2D

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §IV-C, Fig. 3.
    """
    from fttools.theory.sinks import SinkAnalysis

    require_type(analysis, SinkAnalysis, "analysis", "fttools.theory.sinks.analyse_sinks")
    if ax is None:
        fig = plt.figure(figsize=(6.4, 5.6))
        ax = fig.add_subplot(projection="3d")
    elif getattr(ax, "name", "") != "3d":
        raise ValueError("ax must be 3-D axes (add_subplot(projection='3d'))")
    styles = {"sink": {"color": "C3", "lw": 1.0}, "non-sink": {"color": "C0", "lw": 3.0}}
    lines = [plot_joint_path_3d(seg.q, ax, **styles[seg.kind]) for seg in analysis.segments]
    for kind, style in styles.items():
        ax.plot([], [], label=kind, **style)
    ax.legend(loc="upper left", fontsize=9)
    setup_joint_axes_3d(ax)
    ax.view_init(elev=25, azim=-60)
    ax.set_title(f"stationary manifolds, joint {analysis.joint} failed")
    return lines
