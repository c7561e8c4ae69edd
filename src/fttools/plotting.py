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

from .arm import PlanarArm
from .circle import to_degrees

__all__ = [
    "limits_around",
    "plot_arm",
    "plot_box",
    "plot_box_3d",
    "plot_joint_path",
    "plot_joint_path_3d",
    "plot_measure_difference",
    "plot_measure_map",
    "plot_task_path",
    "plot_workspace_measures",
    "setup_joint_axes",
    "setup_task_axes",
]


def _axes(ax):
    if ax is None:
        _, ax = plt.subplots()
    return ax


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
    box : fttools.selfmotion.ManifoldBox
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
    result : fttools.workspace.SweepResult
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
    result : fttools.workspace.SweepResult or fttools.truth.TruthResult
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
    ax.plot(*result.xd, marker="*", color="tab:red", ms=9, ls="none", label=r"$\mathbf{x}_d$")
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

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(names)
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
