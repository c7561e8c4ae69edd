"""Drawing arms and paths (floor 5: takes results, draws on an Axes).

Every function takes an optional ``ax`` (a new figure's axes when omitted)
and returns what it drew, so figures in the book are assembled from these
pieces and users can restyle them. Joint axes are labelled with the paper's
joint numbers (from 1) and drawn in degrees on ``(-180°, 180°]``.
"""

from __future__ import annotations

import itertools

import matplotlib.pyplot as plt
import numpy as np

from fttools.model.arm import PlanarArm
from fttools.util.circle import to_degrees

__all__ = [
    "limits_around",
    "plot_arm",
    "plot_box",
    "plot_box_3d",
    "plot_joint_path",
    "plot_joint_path_3d",
    "plot_measure_difference",
    "plot_measure_map",
    "plot_phase_portrait",
    "plot_reachability",
    "plot_sequence",
    "plot_sink_segments",
    "plot_task_path",
    "plot_workspace_measures",
    "setup_joint_axes",
    "setup_joint_axes_3d",
    "setup_task_axes",
]


def _axes(ax):
    if ax is None:
        _, ax = plt.subplots()
    return ax


def _require(value, kind: type, name: str, source: str) -> None:
    """``TypeError`` naming the argument unless ``value`` is a ``kind`` (made by ``source``)."""
    if not isinstance(value, kind):
        raise TypeError(
            f"{name} must be a {kind.__name__} (from {source}), got {type(value).__name__}"
        )


def _require_grid_result(result) -> None:
    from fttools.analysis.results import GridResult

    if not isinstance(result, GridResult):
        raise TypeError(
            "result must be the result of a sweep (fttools.analysis.sweep.sweep or "
            f"fttools.analysis.truth.truth_sweep), got {type(result).__name__}"
        )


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
    ax = _axes(ax)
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
    ax = _axes(ax)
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
    ax = _axes(ax)
    q = np.asarray(q, dtype=np.float64)
    i, j = joints
    if not (1 <= i <= q.shape[-1] and 1 <= j <= q.shape[-1]):
        raise ValueError(f"joints must be numbers in 1..{q.shape[-1]}, got {joints}")
    a, b = _break_at_wraps(to_degrees(q[..., i - 1]), to_degrees(q[..., j - 1]))
    (line,) = ax.plot(a, b, **line_kw)
    return line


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


def _arc_pieces_deg(interval) -> list[tuple[float, float]]:
    """An AngleSet as non-wrapping degree intervals within [-180, 180] for drawing."""
    return [(float(np.degrees(lo)), float(np.degrees(hi))) for lo, hi in interval.intervals]


def plot_box(box, ax=None, *, joints=(2, 3), **patch_kw):
    """Draw a manifold's bounding box in the plane of two joints, in degrees.

    Ranges through ±180° are drawn as two (or four) rectangles that meet at
    the seam; an unconstrained joint spans the whole axis.

    Parameters
    ----------
    box : fttools.theory.selfmotion.ManifoldBox
    joints : tuple of two int
        Joint numbers (from 1).

    Returns
    -------
    list of matplotlib.patches.Rectangle
    """
    from matplotlib.patches import Rectangle

    ax = _axes(ax)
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


# ---------------------------------------------------------------- workspace maps (§V, Fig. 4)
_MEASURE_TITLES = {
    **{
        f"{family}{suffix}": rf"$\mathcal{{{family}}}_{{{suffix}}}$"
        for family in "GT"
        for suffix in ("100", "avg", "sens")
    },
    "R100": r"$\mathcal{R}_{100}$",
    "Ravg": r"$\mathcal{R}_{avg}$",
    "Rsens": r"$\mathcal{R}_{sens}$",
    "F100": r"$\mathcal{F}_{100}$",
    "Favg": r"$\mathcal{F}_{avg}$",
    "Fsens": r"$\mathcal{F}_{sens}$",
}


def plot_measure_map(
    result,
    name: str,
    joint="any",
    ax=None,
    *,
    colorbar=True,
    undefined_color="#b9d3ea",
    **imshow_kw,
):
    """Shade the workspace by one measure of a sweep (one panel of Fig. 4).

    Parameters
    ----------
    result : fttools.analysis.sweep.SweepResult
    name : str
        ``"R100"``, ``"Ravg"``, ``"Rsens"``, ``"F100"``, ``"Favg"`` or ``"Fsens"``.
    joint : "any" or int
        The failure case: an arbitrary joint (default) or a joint numbered from 1.
    ax : matplotlib.axes.Axes, optional
    colorbar : bool
        Add a colour bar in percent.
    undefined_color : color
        Samples where the measure is undefined (e.g. F relative to the
        reachable portion where nothing is reachable) are painted in it.
    **imshow_kw
        Passed to ``imshow`` (default: grey scale from 0 to 100 %, white = 100).

    Returns
    -------
    matplotlib.image.AxesImage
    """
    _require_grid_result(result)
    case = "arbitrary joint" if str(joint) == "any" else f"joint {joint}"
    return _draw_map(
        result,
        result.image(name, joint),
        f"{_MEASURE_TITLES.get(name, name)} ({case})",
        ax,
        colorbar,
        undefined_color,
        {"cmap": "gray", "vmin": 0.0, "vmax": 100.0, **imshow_kw},
    )


def plot_measure_difference(
    result,
    minuend: str,
    subtrahend: str,
    joint="any",
    ax=None,
    *,
    limit: float | None = None,
    colorbar=True,
    undefined_color="#d9d9d9",
    **imshow_kw,
):
    """Shade the workspace by the difference of two measures, in percentage points.

    Parameters
    ----------
    result : fttools.analysis.sweep.SweepResult or fttools.analysis.truth.TruthResult
    minuend, subtrahend : str
        Measure names, e.g. ``"Tavg"`` and ``"Gavg"`` of a truth sweep.
    joint : "any" or int
    ax : matplotlib.axes.Axes, optional
    limit : float, optional
        Colour scale ``[−limit, limit]`` (default: the largest absolute
        difference, at least 1).
    colorbar : bool
    undefined_color : color
        Samples where either measure is undefined.
    **imshow_kw
        Passed to ``imshow`` (default: a diverging map, white = 0).

    Returns
    -------
    matplotlib.image.AxesImage
    """
    _require_grid_result(result)
    values = result.image(minuend, joint) - result.image(subtrahend, joint)
    if limit is None:
        finite = np.abs(values[np.isfinite(values)])
        limit = max(1.0, float(finite.max())) if finite.size else 1.0
    case = "arbitrary joint" if str(joint) == "any" else f"joint {joint}"
    title = (
        f"{_MEASURE_TITLES.get(minuend, minuend)} − "
        f"{_MEASURE_TITLES.get(subtrahend, subtrahend)} ({case})"
    )
    kw = {"cmap": "RdBu", "vmin": -limit, "vmax": limit, **imshow_kw}
    return _draw_map(result, values, title, ax, colorbar, undefined_color, kw, label="pp")


def _draw_map(result, values, title, ax, colorbar, undefined_color, kw, label="%"):
    ax = _axes(ax)
    grid = result.grid
    half = grid.spacing / 2
    extent = (-grid.extent - half, grid.extent + half, -grid.extent - half, grid.extent + half)
    kw = {"origin": "lower", "extent": extent, **kw}
    image = ax.imshow(values, interpolation="nearest", **kw)
    sampled = np.isfinite(grid.image(np.zeros(len(grid))))
    undefined = sampled & np.isnan(values)
    if np.any(undefined):
        from matplotlib.colors import ListedColormap

        ax.imshow(
            np.where(undefined, 1.0, np.nan),
            cmap=ListedColormap([undefined_color]),
            interpolation="nearest",
            origin=kw["origin"],
            extent=kw["extent"],
        )
    theta = np.linspace(0, 2 * np.pi, 361)
    for radius in {float(result.arm.reach), float(result.arm.inner_radius)} - {0.0}:
        ax.plot(radius * np.cos(theta), radius * np.sin(theta), color="0.5", lw=0.6)
    position, symbol = result.fixed_position
    ax.plot(*position, marker="*", color="tab:red", ms=9, ls="none", label=symbol)
    ax.set_title(title)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")
    if colorbar:
        ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label=label)
    return image


def plot_workspace_measures(
    result, names=("R100", "F100", "Ravg", "Rsens"), joint="any", *, ncols=2, figsize=None
):
    """Panels of workspace maps, by default Fig. 4: R100, F100, Ravg, Rsens for an arbitrary joint.

    Parameters
    ----------
    result : fttools.analysis.sweep.SweepResult or fttools.analysis.truth.TruthResult
    names : sequence of str
        Measures, one panel each.
    joint : "any" or int
        The failure case: an arbitrary joint (default) or a joint numbered from 1.
    ncols : int
    figsize : (float, float), optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    _require_grid_result(result)
    if isinstance(names, str):
        raise TypeError(f"names must be a sequence of measure names, got the string {names!r}")
    names = list(names)
    for name in names:
        result.measure(name, joint)  # a bad name or joint: ValueError before any drawing
    nrows = -(-len(names) // ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=figsize or (4.6 * ncols, 4.0 * nrows), squeeze=False
    )
    for ax, name in zip(axes.flat, names, strict=False):
        plot_measure_map(result, name, joint, ax)
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


# ------------------------------------------------------------- Figs. 1-3 from one result each
def setup_joint_axes_3d(ax, joints=(1, 2, 3)):
    """Label and bound 3-D axes that show three joint angles in degrees, on the whole torus."""
    for axis, joint in zip("xyz", joints, strict=True):
        getattr(ax, f"set_{axis}label")(f"$q_{joint}$ (deg)")
        getattr(ax, f"set_{axis}lim")(-180, 180)
        getattr(ax, f"set_{axis}ticks")([-180, -90, 0, 90, 180])
    return ax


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
    boxes : fttools.theory.selfmotion.ReachabilityBoxes
        From :func:`~fttools.theory.selfmotion.bounding_boxes` (a 3-joint arm).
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
    from fttools.theory.selfmotion import ReachabilityBoxes

    _require(boxes, ReachabilityBoxes, "boxes", "fttools.bounding_boxes")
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

    _require(bmap, BasinMap, "bmap", "fttools.theory.basins.basin_map")
    curves = tuple(curves)
    for c in curves:
        _require(c, Separatrix, "curves", "fttools.theory.basins.separatrices")
    ax = _axes(ax)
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
        From :func:`~fttools.theory.sinks.sink_analysis`.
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

    _require(analysis, SinkAnalysis, "analysis", "fttools.theory.sinks.sink_analysis")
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


def plot_sequence(result, *, figsize=(8.5, 3.6)):
    """A task of moves: its path in the workspace, and where along it failures break it.

    Left, the positions ``x_0 … x_k`` and the moves between them inside the
    arm's workspace; right, for each point of the task (by its share of the
    task's length), the percentage of the initial configurations at which a
    lock there breaks the task's convergence guarantee, for an arbitrary joint
    and for each joint.

    Parameters
    ----------
    result : fttools.analysis.sequence.SequenceResult
    figsize : (float, float)

    Returns
    -------
    matplotlib.figure.Figure
    """
    from fttools.analysis.sequence import SequenceResult

    _require(result, SequenceResult, "result", "sequence_analysis")
    fig, (left, right) = plt.subplots(1, 2, figsize=figsize, width_ratios=(1, 1.6))
    theta = np.linspace(0, 2 * np.pi, 361)
    for radius in {float(result.arm.reach), float(result.arm.inner_radius)} - {0.0}:
        left.plot(radius * np.cos(theta), radius * np.sin(theta), color="0.6", lw=0.8)
    path = result.path
    for j in range(result.n_moves):
        left.annotate(
            "", xy=path[j + 1], xytext=path[j],
            arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 1.4},
        )  # fmt: skip
    labelled = set()
    for x in path:
        key = tuple(np.round(x, 9))
        names = [
            f"$\\mathbf{{x}}_{{{k}}}$" for k, y in enumerate(path) if tuple(np.round(y, 9)) == key
        ]
        left.plot(*x, "o", color="tab:red", ms=5)
        if key not in labelled:
            left.annotate(" = ".join(names), x, textcoords="offset points", xytext=(5, 5))
            labelled.add(key)
    reach = result.arm.reach
    left.set_xlim(-1.05 * reach, 1.05 * reach)
    left.set_ylim(-1.05 * reach, 1.05 * reach)
    left.set_aspect("equal")
    left.set_xlabel("$x_1$")
    left.set_ylabel("$x_2$")
    left.set_title("the task")

    lengths = np.linalg.norm(np.diff(path, axis=0), axis=-1)
    edges = np.concatenate([[0.0], np.cumsum(lengths)]) / lengths.sum()
    points = result.breaks.shape[1]
    for c, case in enumerate(result.cases):
        label = "arbitrary joint" if case == "any" else f"joint {case}"
        style = {"color": "k", "lw": 1.8} if case == "any" else {"color": f"C{c - 1}", "lw": 1.2}
        for j in range(result.n_moves):
            s = np.linspace(edges[j], edges[j + 1], points)
            right.plot(s, 100.0 * result.breaks[j, :, c], label=label if j == 0 else None, **style)
    for j, edge in enumerate(edges):
        right.axvline(edge, color="0.8", lw=0.8, zorder=0)
        right.annotate(f"$\\mathbf{{x}}_{{{j}}}$", (edge, 1.0), xycoords=("data", "axes fraction"),
                       textcoords="offset points", xytext=(2, -12))  # fmt: skip
    right.set_xlim(0.0, 1.0)
    right.set_ylim(-2.0, 102.0)
    right.set_xlabel("share of the task's length (task space)")
    right.set_ylabel("initial configurations broken by a lock there (%)")
    right.set_title("where a failure breaks the task")
    right.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return fig
