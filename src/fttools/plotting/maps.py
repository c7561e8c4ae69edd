"""Workspace maps of the measures of a sweep (§V, Fig. 4), and of their differences.

Each sample of the grid is shaded by a measure in percent, the workspace boundary
and the fixed position (``x_d``, or ``x_i`` of a sweep over targets) marked;
samples where the measure is undefined get a colour of their own.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from fttools.plotting.axes import axes_or_new

__all__ = ["plot_measure_difference", "plot_measure_map", "plot_workspace_measures"]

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


def _require_grid_result(result) -> None:
    from fttools.analysis.results import GridResult

    if not isinstance(result, GridResult):
        raise TypeError(
            "result must be the result of a sweep (fttools.analysis.sweep.sweep or "
            f"fttools.analysis.truth.truth_sweep), got {type(result).__name__}"
        )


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
    ax = axes_or_new(ax)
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
