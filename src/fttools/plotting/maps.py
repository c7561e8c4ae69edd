"""Workspace maps of the measures of a sweep (§V, Fig. 4), and of their differences.

Each sample of the grid is shaded by a measure in percent, the workspace boundary
and the fixed position (``x_d``, or ``x_i`` of a sweep over targets) marked by a
star; samples where the measure is undefined get a colour of their own. A legend
under each map names the star and, where the map has undefined samples, says why
they are undefined (:mod:`fttools.analysis.measures`).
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


#: What the star marks, by the result's fixed position (``FIXED_NAME``).
_FIXED_MEANINGS = {"x_d": "desired position", "x_i": "initial position"}


def _undefined_meaning(result, name: str) -> str:
    """Why measure ``name`` of ``result`` is undefined (NaN) at a sample, for the legend.

    Every measure is undefined at a sample without a valid configuration (every
    nominal trajectory meets a singularity) unless the settings' ``empty_value``
    fills it. Relative to the reachable portion (``convergence_base="reachable"``),
    the convergence measures of any family but R (F; G and T of a truth sweep)
    count only some configurations: ``*100`` those reachable all along, ``*avg``
    and ``*sens`` those with some reachable length.
    """
    if name[:1] != "R" and result.settings.convergence_base == "reachable":
        if name.endswith("100"):
            return "undefined: no configuration reachable all along"
        return "undefined: no configuration with a reachable part"
    return "undefined: no valid configuration (every trajectory singular)"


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
        The map; its axes carry a legend: the star (the fixed position, ``x_d``
        or ``x_i``) and, only where some sample is undefined, what its colour means.
    """
    _require_grid_result(result)
    case = "arbitrary joint" if str(joint) == "any" else f"joint {joint}"
    return _draw_map(
        result,
        result.image(name, joint),
        f"{_MEASURE_TITLES.get(name, name)} ({case})",
        ax,
        colorbar,
        (undefined_color, _undefined_meaning(result, name)),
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
        The map, with the legend of :func:`plot_measure_map`.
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
    undefined = (undefined_color, f"undefined: {minuend} or {subtrahend} undefined")
    return _draw_map(result, values, title, ax, colorbar, undefined, kw, label="pp")


def _draw_map(result, values, title, ax, colorbar, undefined_style, kw, label="%"):
    """Draw ``values`` over the grid of ``result``; ``undefined_style``: (colour, legend text)."""
    ax = axes_or_new(ax)
    grid = result.grid
    half = grid.spacing / 2
    extent = (-grid.extent - half, grid.extent + half, -grid.extent - half, grid.extent + half)
    kw = {"origin": "lower", "extent": extent, **kw}
    image = ax.imshow(values, interpolation="nearest", **kw)
    sampled = np.isfinite(grid.image(np.zeros(len(grid))))
    undefined = sampled & np.isnan(values)
    undefined_color, undefined_text = undefined_style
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
    meaning = _FIXED_MEANINGS.get(result.FIXED_NAME, "fixed position")
    (star,) = ax.plot(*position, marker="*", color="tab:red", ms=9, ls="none",
                      label=f"{symbol} ({meaning})")  # fmt: skip
    ax.set_title(title)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")
    handles = [star]
    if np.any(undefined):
        from matplotlib.patches import Patch

        handles.append(Patch(facecolor=undefined_color, edgecolor="0.5", label=undefined_text))
    # Under the axes, not on the map: a legend inside would hide samples.
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.17),
              fontsize="small", frameon=False, borderaxespad=0.0)  # fmt: skip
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
