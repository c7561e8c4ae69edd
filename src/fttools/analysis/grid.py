"""The initial positions of §V: an equally spaced square grid over the workspace.

The paper samples the workspace of the 3R unit arm "on an equally spaced
square grid, using 2032 samples". :func:`workspace_grid` builds ``size ×
size`` equally spaced points over the square ``[−reach, reach]²``, kept
where the arm can reach them. For the unit arm ``size = 52`` (spacing 6/51)
gives exactly 2032 samples, the paper's count — our reading of an unstated
grid (:data:`fttools.paper.GRID_SIZE`), and the default.

For the pose task ``(x, y, φ)`` the initial poses are the same square grid of
``(x, y)`` at one stated orientation ``φ`` (the sweep's default: the target's),
kept where the wrist ``(x, y) − lₙ[cos φ, sin φ]`` is reachable and away from the
critical radii of the positioning links.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fttools import paper
from fttools.model.arm import PLANAR_CHAIN, PlanarArm
from fttools.theory.manifolds import CRITICAL_MARGIN
from fttools.util.circle import wrap
from fttools.util.validation import as_int, as_real

__all__ = ["WorkspaceGrid", "check_orientation", "workspace_grid"]

#: The fewest points per side of a grid with a sample: with 2 or 3 every point lies at a
#: corner, on the boundary of [-reach, reach]^2 or at the base, none strictly inside the
#: workspace; 4 puts (±reach/3, ±reach/3) inside it (for most arms: a grid may still miss
#: a thin annulus, and is then refused as having no samples).
MIN_GRID_SIZE = 4


@dataclass(frozen=True, eq=False)
class WorkspaceGrid:
    """Initial positions on a square grid over the workspace.

    Attributes
    ----------
    x : numpy.ndarray, shape (N, m)
        The samples (reachable, away from critical radii): positions, or for the
        pose task poses ``(x, y, φ)`` with the grid's ``orientation``.
    index : numpy.ndarray of int, shape (N, 2)
        Row (along x₁) and column (along x₂) of each sample in the ``size × size`` grid.
    size : int
    spacing : float
    extent : float
        The grid covers ``[−extent, extent]²``.
    excluded : int
        Grid points inside the workspace dropped for lying within the critical
        margin of a singular radius (none for the paper's grid).
    orientation : float or None
        The pose task's ``φ`` of every sample (radians); ``None`` for the position task.
    """

    x: np.ndarray
    index: np.ndarray
    size: int
    spacing: float
    extent: float
    excluded: int
    orientation: float | None = None

    def __len__(self) -> int:
        return len(self.x)

    def subset(self, which) -> WorkspaceGrid:
        """The same grid restricted to some samples (an index array or boolean mask)."""
        which = np.arange(len(self))[np.asarray(which)]
        return replace(self, x=self.x[which], index=self.index[which])

    def image(self, values) -> np.ndarray:
        """Values per sample laid out as a ``size × size`` image, NaN off the samples.

        Row ``r`` of the image is the grid's ``x₂`` coordinate and column ``c``
        its ``x₁`` (``imshow(..., origin="lower")`` ready).
        """
        values = np.asarray(values, dtype=np.float64)
        if values.shape[0] != len(self):
            raise ValueError(f"need one value per sample ({len(self)}), got {values.shape[0]}")
        out = np.full((self.size, self.size, *values.shape[1:]), np.nan)
        out[self.index[:, 1], self.index[:, 0]] = values
        return out

    def to_dict(self) -> dict:
        """Size, spacing, extent and a pose's orientation (the samples are kept apart)."""
        out = {"size": self.size, "spacing": self.spacing, "extent": self.extent}
        if self.orientation is not None:
            # Only a pose grid has one: the keys of position-task results stay as they were.
            out["orientation"] = self.orientation
        return out

    @classmethod
    def from_dict(cls, data: dict, x, index) -> WorkspaceGrid:
        """The grid of :meth:`to_dict` (and ``"excluded"``) with its samples ``x`` and ``index``."""
        return cls(
            x=np.asarray(x, dtype=np.float64),
            index=np.asarray(index),
            size=int(data["size"]),
            spacing=float(data["spacing"]),
            extent=float(data["extent"]),
            excluded=int(data["excluded"]),
            orientation=None if data.get("orientation") is None else float(data["orientation"]),
        )


def check_orientation(orientation) -> float:
    """A pose grid's orientation ``φ`` (radians), finite, wrapped to ``(−π, π]`` (−0 is 0).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.analysis.grid import check_orientation
    >>> round(check_orientation(0.5 + 2 * np.pi), 12)
    0.5
    """
    value = as_real(orientation, "orientation")
    if not np.isfinite(value):
        raise ValueError(f"orientation must be a finite angle, got {value!r}")
    return float(wrap(value)) + 0.0


def workspace_grid(
    arm: PlanarArm, size: int = paper.GRID_SIZE, *, orientation: float | None = None
) -> WorkspaceGrid:
    """Equally spaced initial positions covering the workspace (§V).

    Parameters
    ----------
    arm : PlanarArm
        A planar arm with the position task, or with the pose task.
    size : int, optional
        Points per side of the square ``[−reach, reach]²``, at least
        :data:`MIN_GRID_SIZE` (default 52, which gives the paper's 2032 samples
        for the unit arm).
    orientation : float, optional
        The pose task's ``φ`` of every initial pose (radians), wrapped to ``(−π, π]``
        (an orientation turned once more is the same grid, with the same key);
        required for the pose task, refused for the position task.

    Returns
    -------
    WorkspaceGrid

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools import paper
    >>> from fttools.analysis.grid import workspace_grid
    >>> len(workspace_grid(PlanarArm(paper.LINKS))) == paper.GRID_SAMPLES
    True
    >>> pose = workspace_grid(PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose"), 12, orientation=0.5)
    >>> pose.x.shape[1], float(pose.x[0, 2])
    (3, 0.5)
    """
    # The grid is the planar workspace's square; a spatial arm's slice is a plane through
    # its target, not built yet (issue 29, item 4).
    arm.require(PLANAR_CHAIN, "the workspace grid of §V")
    size = as_int(size, "grid size", minimum=MIN_GRID_SIZE)
    if arm.m == 2:
        if orientation is not None:
            raise ValueError("orientation applies to the pose task only; this arm has the "
                             f"{arm.task} task")  # fmt: skip
    else:
        if orientation is None:
            raise ValueError("the pose task's grid needs the orientation φ of its initial poses")
        orientation = check_orientation(orientation)
    axis = np.linspace(-arm.reach, arm.reach, size)
    rows, cols = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    x = np.stack([axis[rows.ravel()], axis[cols.ravel()]], axis=-1)
    if orientation is not None:
        x = np.concatenate([x, np.full((len(x), 1), orientation)], axis=-1)
    # The positioning point decides reachability and singularity: the position, or
    # for a pose the wrist, which the first n − 1 links place.
    r = np.linalg.norm(arm.positioning_point(x), axis=-1)
    links = arm.positioning_links
    outer, inner = float(links.sum()), float(max(0.0, 2.0 * links.max() - links.sum()))
    margin = CRITICAL_MARGIN * arm.reach
    inside = (r < outer - margin) & (r > inner + margin)
    near = np.any(np.abs(r[:, None] - arm.critical_radii()[None, :]) < margin, axis=-1)
    keep = inside & ~near
    return WorkspaceGrid(
        x=x[keep],
        index=np.stack([rows.ravel(), cols.ravel()], axis=-1)[keep],
        size=size,
        spacing=float(axis[1] - axis[0]),
        extent=float(arm.reach),
        excluded=int(np.count_nonzero(inside & near)),
        orientation=orientation,
    )
