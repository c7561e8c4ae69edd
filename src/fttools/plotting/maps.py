"""Workspace maps of the measures of a sweep (§V, Fig. 4), and of their differences.

Each sample of the grid is shaded by a measure in percent, the workspace boundary
and the fixed position (``x_d``, or ``x_i`` of a sweep over targets) marked by a
star. Three things never share a colour: the measure's scale (``viridis``, from
dark purple at 0 % to yellow at 100 %, neither end white; a difference map's
diverging scale has dark ends), the square's cells outside the workspace (plain
light grey) and the samples where the measure is undefined (white, hatched). A
legend under each map names the star, the grey and, where the map has undefined
samples, says why they are undefined (:mod:`fttools.analysis.measures`); a map
whose samples all have one value says so in its corner, since its shade alone
cannot. :func:`map_legend` gathers the legends of several maps into one.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from fttools.analysis.measures import measure_label
from fttools.plotting.axes import axes_or_new

__all__ = [
    "map_legend",
    "plot_measure_difference",
    "plot_measure_map",
    "plot_workspace_measures",
]


def _title(result, name: str) -> str:
    """The measure's symbol, its base marked (``^w``: over the whole trajectory)."""
    base = getattr(getattr(result, "settings", None), "convergence_base", "reachable")
    if name[:1] not in "RFGT" or name[1:] not in ("100", "avg", "sens"):
        return name
    return measure_label(name, base, latex=True)


#: What the star marks, by the result's fixed position (``FIXED_NAME``).
_FIXED_MEANINGS = {"x_d": "desired position", "x_i": "initial position"}

# The maps' colours (defaults of the functions' arguments). The measure's scale is
# colour-blind safe and ends in dark purple and yellow, so neither the light grey
# outside the workspace nor the white of an undefined sample is a value; the hatch
# tells an undefined sample from a light colour of a diverging scale.
_MEASURE_CMAP = "viridis"
_DIFFERENCE_CMAP = "RdBu"
_OUTSIDE_COLOR = "0.82"
_UNDEFINED_COLOR = "white"
_UNDEFINED_HATCH = "////"
_HATCH_COLOR = "0.35"
_OUTSIDE_TEXT = "outside the workspace"
#: Legend text size, points: like the tick labels, legible at the book's page width.
_LEGEND_SIZE = 10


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


def _case(joint) -> str:
    return "arbitrary joint" if str(joint) == "any" else f"joint {joint}"


def plot_measure_map(
    result,
    name: str,
    joint="any",
    ax=None,
    *,
    colorbar=True,
    legend=True,
    undefined_color=_UNDEFINED_COLOR,
    outside_color=_OUTSIDE_COLOR,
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
    legend : bool
        Add the legend under the map (:func:`map_legend` gathers the entries of
        several maps drawn with ``legend=False`` into one).
    undefined_color : color
        Samples where the measure is undefined (e.g. F relative to the
        reachable portion where nothing is reachable) are painted in it, hatched.
    outside_color : color
        The cells of the grid's square outside the workspace.
    **imshow_kw
        Passed to ``imshow`` (default: ``viridis`` from 0 to 100 %).

    Returns
    -------
    matplotlib.image.AxesImage
        The map; its axes carry a legend: the star (the fixed position, ``x_d``
        or ``x_i``), the colour outside the workspace and, only where some sample
        is undefined, what its hatching means.
    """
    _require_grid_result(result)
    return _draw_map(
        result,
        result.image(name, joint),
        f"{_title(result, name)} ({_case(joint)})",
        ax,
        colorbar=colorbar,
        legend=legend,
        colors=(undefined_color, outside_color),
        undefined_text=_undefined_meaning(result, name),
        kw={"cmap": _MEASURE_CMAP, "vmin": 0.0, "vmax": 100.0, **imshow_kw},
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
    legend=True,
    undefined_color=_UNDEFINED_COLOR,
    outside_color=_OUTSIDE_COLOR,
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
    legend : bool
    undefined_color : color
        Samples where either measure is undefined, hatched.
    outside_color : color
    **imshow_kw
        Passed to ``imshow`` (default: a diverging map, red below zero, blue above,
        dark at both ends).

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
    title = f"{_title(result, minuend)} − {_title(result, subtrahend)} ({_case(joint)})"
    return _draw_map(
        result,
        values,
        title,
        ax,
        colorbar=colorbar,
        legend=legend,
        colors=(undefined_color, outside_color),
        undefined_text=f"undefined: {minuend} or {subtrahend} undefined",
        kw={"cmap": _DIFFERENCE_CMAP, "vmin": -limit, "vmax": limit, **imshow_kw},
        unit="pp",
    )


def _cells_path(mask, extent):
    """One compound path of the grid cells where ``mask`` (rows from the bottom) is set."""
    from matplotlib.path import Path

    rows, cols = mask.shape
    x0, x1, y0, y1 = extent
    dx, dy = (x1 - x0) / cols, (y1 - y0) / rows
    squares = [
        Path([(a, b), (a + dx, b), (a + dx, b + dy), (a, b + dy), (a, b)], closed=True)
        for a, b in ((x0 + j * dx, y0 + i * dy) for i, j in zip(*np.nonzero(mask), strict=True))
    ]
    return Path.make_compound_path(*squares)


def _constant_text(values, defined, unit: str) -> str | None:
    """``"100 % at every sample"`` when every defined value is the same, else ``None``.

    ``defined`` says whether every sample of the grid has a value ("wherever
    defined" otherwise).
    """
    finite = values[np.isfinite(values)]
    if finite.size == 0 or np.ptp(finite) > 0:
        return None
    where = "at every sample" if defined else "wherever defined"
    return f"{float(finite[0]) + 0.0:.4g} {unit} {where}"  # + 0.0: never "-0"


def _draw_map(result, values, title, ax, *, colorbar, legend, colors, undefined_text, kw,
              unit="%"):  # fmt: skip
    """Draw ``values`` over the grid of ``result``; ``colors``: (undefined, outside)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import PathPatch, Rectangle

    ax = axes_or_new(ax)
    undefined_color, outside_color = colors
    grid = result.grid
    half = grid.spacing / 2
    extent = (-grid.extent - half, grid.extent + half, -grid.extent - half, grid.extent + half)
    kw = {"origin": "lower", "extent": extent, **kw}
    image = ax.imshow(values, interpolation="nearest", zorder=1, **kw)
    position, symbol = result.fixed_position
    meaning = _FIXED_MEANINGS.get(result.FIXED_NAME, "fixed position")
    # A pose is drawn at its position (the maps are over the plane of x, y).
    x, y = np.asarray(position)[:2]
    ax.plot(x, y, marker="*", color="tab:red", mec="white", mew=0.8, ms=11, ls="none",
            zorder=5, label=f"{symbol} ({meaning})")  # fmt: skip
    # The square behind the map: what shows through where the grid has no sample.
    (x0, x1, y0, y1) = kw["extent"]
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor=outside_color,
                           edgecolor="none", zorder=0, label=_OUTSIDE_TEXT))  # fmt: skip
    sampled = np.isfinite(grid.image(np.zeros(len(grid))))
    undefined = sampled & np.isnan(values)
    if kw["origin"] == "upper":
        undefined = undefined[::-1]
    if np.any(undefined):
        # The colour as an image of its own, like the values' (one map, two kinds of
        # sample), and the hatching over it, the legend's entry.
        ax.imshow(
            np.where(undefined, 1.0, np.nan),
            cmap=ListedColormap([undefined_color]),
            interpolation="nearest",
            origin="lower",
            extent=kw["extent"],
            zorder=1.5,
        )
        ax.add_patch(PathPatch(_cells_path(undefined, kw["extent"]), facecolor=undefined_color,
                               edgecolor="none", lw=0, hatch=_UNDEFINED_HATCH,
                               hatchcolor=_HATCH_COLOR, zorder=2,
                               label=undefined_text))  # fmt: skip
    theta = np.linspace(0, 2 * np.pi, 361)
    for radius in {float(result.arm.reach), float(result.arm.inner_radius)} - {0.0}:
        ax.plot(radius * np.cos(theta), radius * np.sin(theta), color="0.4", lw=0.6, zorder=3)
    constant = _constant_text(values, not np.any(undefined), unit)
    if constant is not None:
        ax.text(0.03, 0.97, constant, transform=ax.transAxes, ha="left", va="top",
                fontsize=_LEGEND_SIZE, zorder=6,
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.6"})  # fmt: skip
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_title(title)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")
    if legend:
        # Under the axes, not on the map: a legend inside would hide samples.
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.17), fontsize=_LEGEND_SIZE,
                  frameon=False, borderaxespad=0.0)  # fmt: skip
    if colorbar:
        ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label=unit)
    return image


def map_legend(fig, axes=None, *, ncols=None, **legend_kw):
    """One legend under a figure's maps, in place of the maps' own.

    Every labelled artist of the maps (the star, the grey outside the workspace,
    the hatching of undefined samples, and whatever else was drawn with a label)
    is listed once, in the order first met; the legends of the axes are removed.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Best with ``layout="constrained"``: the legend then goes below the panels
        and the layout makes room for it.
    axes : sequence of matplotlib.axes.Axes, optional
        The maps (default: every axes of ``fig``).
    ncols : int, optional
        Columns of the legend (default: one per entry, at most two).
    **legend_kw
        Passed to ``Figure.legend``.

    Returns
    -------
    matplotlib.legend.Legend
    """
    entries = {}
    for ax in fig.axes if axes is None else axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    kw = {
        "loc": "outside lower center",
        "ncols": ncols or min(2, max(1, len(entries))),
        "fontsize": _LEGEND_SIZE,
        "frameon": False,
        **legend_kw,
    }
    return fig.legend(list(entries.values()), list(entries), **kw)


def plot_workspace_measures(
    result, names=("R100", "F100", "Ravg", "Rsens"), joint="any", *, ncols=2, figsize=None
):
    """Panels of workspace maps, by default Fig. 4: R100, F100, Ravg, Rsens for an arbitrary joint.

    The panels share one colour bar (percent) and one legend, under them.

    Parameters
    ----------
    result : fttools.analysis.sweep.SweepResult or fttools.analysis.truth.TruthResult
    names : sequence of str or of (str, joint) pairs
        Measures, one panel each; a pair names the failure case of its panel.
    joint : "any" or int
        The failure case of the panels named without one: an arbitrary joint
        (default) or a joint numbered from 1.
    ncols : int
    figsize : (float, float), optional
        Default: at most 7.2 inches wide, so that the book's column (672 px) shows
        its 10-point text, drawn at 100 dpi, at no less than 9 points.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _require_grid_result(result)
    if isinstance(names, str):
        raise TypeError(f"names must be a sequence of measure names, got the string {names!r}")
    panels = [(item, joint) if isinstance(item, str) else tuple(item) for item in names]
    for name, case in panels:
        result.measure(name, case)  # a bad name or joint: ValueError before any drawing
    nrows = -(-len(panels) // ncols)
    full = len(panels) == nrows * ncols  # then only the outer panels need axis labels
    if figsize is None:
        width = min(7.2, 3.2 * ncols + 1.2)
        side = (width - 1.2) / ncols - (0.35 if full else 0.8)
        figsize = (width, nrows * (side + (0.4 if full else 0.75)) + 0.9)
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, squeeze=False, layout="constrained",
                             sharex=full, sharey=full)  # fmt: skip
    images = [
        plot_measure_map(result, name, case, ax, colorbar=False, legend=False)
        for ax, (name, case) in zip(axes.flat, panels, strict=False)
    ]
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    shown = list(axes.flat[: len(panels)])
    if full:
        for ax in shown:
            ax.label_outer()
    if images:
        fig.colorbar(images[0], ax=shown, label="%", shrink=min(1.0, 0.5 + 0.15 * nrows))
    map_legend(fig, shown)
    return fig
