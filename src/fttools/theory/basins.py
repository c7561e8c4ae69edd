"""Basins of the failed arm's rest points and their boundaries (paper §IV-B, Fig. 2).

A saddle's stable manifold — the configurations from which the failed arm
is drawn to the saddle — separates the basins of the attracting rest points:
trajectories starting off it never cross it. :func:`separatrices` traces the
stable manifolds by integrating the failed arm's motion backwards in time from
the saddle along its stable eigenvectors; :func:`basin_map` finds the basins by
brute force, simulating the failed arm from every point of a grid in the
slice of the locked joint. The two must agree to the grid's resolution. Both
work on the torus: angles wrap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fttools.engine import ode
from fttools.model.arm import PlanarArm
from fttools.model.checked import target_position
from fttools.model.field import VelocityField
from fttools.model.law import ControlLaw
from fttools.theory.motion import simulate_motion
from fttools.theory.stability import StationaryPoint, stationary_points
from fttools.util.circle import wrap
from fttools.util.store import array_from_json
from fttools.util.validation import as_int, joint_indices

__all__ = ["BasinMap", "Separatrix", "basin_map", "boundary_distance", "separatrices"]


@dataclass(frozen=True, eq=False)
class Separatrix:
    """One branch of a saddle's stable manifold.

    Attributes
    ----------
    saddle : int
        Index of the saddle in the list of stationary points.
    q : numpy.ndarray, shape (k, n)
        Configurations from next to the saddle outwards (continuous angles).
    """

    saddle: int
    q: np.ndarray


def _healthy(arm, joint):
    (i,) = joint_indices(joint, arm.n)
    return i, [k for k in range(arm.n) if k != i]


def separatrices(
    arm: PlanarArm,
    xd,
    joint: int,
    angle: float,
    *,
    points: tuple[StationaryPoint, ...] | None = None,
    offset: float = 1e-6,
    turns: float = 1.5,
    max_steps: int = 4000,
    rtol: float = 1e-9,
) -> tuple[Separatrix, ...]:
    """Trace the stable manifolds of the saddles by integrating backwards in time.

    From each saddle the motion ``q̇ = −P G (x_d − f(q))`` (the gain only sets
    the pace, so the unit-gain field is used) starts at ``±offset`` along the
    stable eigenvector of ``J̄ᵢ`` and runs until it comes to rest (at a source),
    comes within ``σ_min/σ_max < 1e-4`` of a singularity, has wound ``turns``
    times around the torus in some joint (in backward time a stable manifold may
    spiral onto a repelling closed orbit that winds around the torus; further
    turns only retrace it), or takes ``max_steps`` steps.

    Returns
    -------
    tuple of Separatrix
        Two branches per saddle.
    """
    i, healthy = _healthy(arm, joint)
    xd = target_position(arm, xd)
    points = stationary_points(arm, xd, joint, angle) if points is None else points
    starts, owners = [], []
    for k, p in enumerate(points):
        if p.stability != "saddle":
            continue
        ev, vecs = np.linalg.eig(p.linearization.J_bar_i)
        v = np.real(vecs[:, int(np.argmin(ev.real))])
        full = np.zeros(arm.n)
        full[healthy] = v / np.linalg.norm(v)
        for sign in (1.0, -1.0):
            starts.append(p.q + sign * offset * full)
            owners.append(k)
    if not starts:
        return ()
    y0 = np.array(starts)
    mask = np.zeros(arm.n, dtype=bool)
    mask[i] = True

    field = VelocityField(arm)

    def backward(q, rows):
        return -field.gain_free(q, xd, mask)[0]

    def check(q, f, rows):
        ratio, _ = field.singular(q)
        moved = np.linalg.norm(q - y0[rows], axis=-1) > 1e3 * offset
        code = np.where(moved & (np.linalg.norm(f, axis=-1) < 1e-8), 1, ode.CONTINUE)
        wound = np.max(np.abs(q - y0[rows]), axis=-1) > 2 * np.pi * turns
        code = np.where(wound, 4, code)
        return np.where(ratio < field.rcond, 2, code), q

    sol = ode.integrate(
        backward, y0, check, rtol=rtol, atol=1e-12, max_steps=max_steps, max_steps_status=3,
        record=True,
    )  # fmt: skip
    return tuple(Separatrix(saddle=owners[r], q=sol.paths[r][1]) for r in range(len(y0)))


@dataclass(frozen=True, eq=False)
class BasinMap:
    """Which rest point the failed arm reaches from each point of a grid in the slice.

    Attributes
    ----------
    joints : tuple of int
        The two healthy joints (numbered from 1): axis 0 and axis 1 of ``labels``.
    axes : tuple of numpy.ndarray
        Grid angles (radians) of the two healthy joints, cell centres in ``(-π, π)``.
    labels : numpy.ndarray of int, shape (N, N)
        Index into ``points`` of the rest point reached, −1 if none of them
        (not at rest within the step budget, or singular).
    points : tuple of StationaryPoint
    """

    joints: tuple[int, int]
    axes: tuple[np.ndarray, np.ndarray]
    labels: np.ndarray
    points: tuple[StationaryPoint, ...]

    def to_dict(self) -> dict:
        """JSON-ready, radians: the joints, the grid's axes, the labels and the rest points."""
        return {
            "joints": list(self.joints),
            "axes": [a.tolist() for a in self.axes],
            "labels": self.labels.tolist(),
            "points": [p.to_dict() for p in self.points],
        }

    @classmethod
    def from_dict(cls, data: dict) -> BasinMap:
        """The map of :meth:`to_dict`."""
        return cls(
            joints=tuple(int(j) for j in data["joints"]),
            axes=tuple(array_from_json(a) for a in data["axes"]),
            labels=array_from_json(data["labels"], np.int64),
            points=tuple(StationaryPoint.from_dict(p) for p in data["points"]),
        )

    def fraction(self, k: int) -> float:
        """Fraction of the grid in the basin of point ``k``."""
        return float(np.mean(self.labels == k))

    def plot(self, curves=(), ax=None, **kwargs):
        """The paper's Fig. 2: these basins, the separatrices and the rest points (§IV-B).

        Delegates to :func:`fttools.plotting.plot_phase_portrait`, with this map.

        Parameters
        ----------
        curves : tuple of Separatrix, optional
            From :func:`separatrices`, drawn in black.
        ax : matplotlib.axes.Axes, optional
            A new figure's axes when omitted.
        **kwargs
            ``title``: that of :func:`~fttools.plotting.plot_phase_portrait`.

        Returns
        -------
        matplotlib.image.AxesImage

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm, paper
        >>> from fttools.theory.basins import basin_map
        >>> bmap = basin_map(PlanarArm(), paper.XD, 2, np.radians(45.0), grid=8)
        >>> bmap.plot().get_array().shape
        (8, 8, 3)
        """
        from fttools.plotting import plot_phase_portrait

        return plot_phase_portrait(self, curves, ax, **kwargs)


def basin_map(
    arm: PlanarArm,
    xd,
    joint: int,
    angle: float,
    *,
    grid: int = 90,
    law: ControlLaw | None = None,
    points: tuple[StationaryPoint, ...] | None = None,
) -> BasinMap:
    """Brute-force basins: simulate the failed arm from every cell of a ``grid × grid`` slice.

    The cells tile the torus of the two healthy joints; each start is run to
    rest with :func:`~fttools.theory.motion.simulate_motion` (all at once) and labelled
    with the rest point it ends at (within 1e-3 rad).

    Parameters
    ----------
    arm : PlanarArm
        A planar 3R arm with the position task.
    xd : array_like, shape (2,)
    joint : int
        The locked joint, numbered from 1.
    angle : float
        Its angle (radians).
    grid : int, optional
        Cells per healthy joint (at least 2; default 90, 4° cells).
    law : ControlLaw, optional
    points : tuple of StationaryPoint, optional
        The rest points (:func:`~fttools.theory.stability.stationary_points`), if known.

    Returns
    -------
    BasinMap

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §IV-B, Fig. 2.
    """
    i, healthy = _healthy(arm, joint)
    grid = as_int(grid, "grid", minimum=2)
    xd = target_position(arm, xd)
    points = stationary_points(arm, xd, joint, angle, law=law) if points is None else points
    axis = -np.pi + (np.arange(grid) + 0.5) * (2 * np.pi / grid)
    A, B = np.meshgrid(axis, axis, indexing="ij")
    q0 = np.zeros((grid, grid, arm.n))
    q0[..., i] = angle
    q0[..., healthy[0]] = A
    q0[..., healthy[1]] = B
    # Where each motion ends is all a basin asks: not followed on to time its arrival.
    result = simulate_motion(arm, q0, xd, failed=joint, law=law, follow=False)
    labels = np.full((grid, grid), -1, dtype=int)
    if points:
        P = np.array([p.q for p in points])
        d = np.linalg.norm(wrap(result.q_final[..., None, :] - P), axis=-1)
        nearest = np.argmin(d, axis=-1)
        close = np.take_along_axis(d, nearest[..., None], axis=-1)[..., 0] < 1e-3
        labels = np.where(close & result.at_rest, nearest, -1)
    return BasinMap(
        joints=(healthy[0] + 1, healthy[1] + 1), axes=(axis, axis), labels=labels, points=points
    )


def boundary_distance(bmap: BasinMap, curves: tuple[Separatrix, ...]) -> np.ndarray:
    """Distance from each basin boundary of the map to the nearest separatrix (on the torus).

    A boundary is the midpoint between two neighbouring cells (the grid wraps)
    with different labels, both labelled. Returns one distance per boundary.
    """
    a0, a1 = bmap.axes
    h = a0[1] - a0[0]
    j0, j1 = bmap.joints[0] - 1, bmap.joints[1] - 1
    pts = []
    for c in curves:
        q = c.q[:, [j0, j1]]
        # Densify so that point distances resolve well below a cell.
        seg = np.linalg.norm(np.diff(q, axis=0), axis=-1)
        reps = np.maximum(1, np.ceil(seg / (h / 8)).astype(int))
        for k in range(len(q) - 1):
            t = np.linspace(0, 1, reps[k], endpoint=False)[:, None]
            pts.append(q[k] + t * (q[k + 1] - q[k]))
        pts.append(q[-1:])
    if not pts:
        return np.zeros(0)
    curve = np.vstack(pts)
    L = bmap.labels
    mids = []
    for axis_, shift in ((0, (1, 0)), (1, (0, 1))):
        nb = np.roll(L, -1, axis=axis_)
        diff = (L != nb) & (L >= 0) & (nb >= 0)
        ii, jj = np.nonzero(diff)
        m = np.stack([a0[ii] + 0.5 * h * shift[0], a1[jj] + 0.5 * h * shift[1]], axis=-1)
        mids.append(m)
    mids = np.vstack(mids)
    if len(mids) == 0:
        return np.zeros(0)
    out = np.empty(len(mids))
    for start in range(0, len(mids), 512):
        block = mids[start : start + 512]
        d = np.linalg.norm(wrap(block[:, None, :] - curve[None, :, :]), axis=-1)
        out[start : start + 512] = d.min(axis=1)
    return out
