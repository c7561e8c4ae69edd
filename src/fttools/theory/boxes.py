"""Bounding boxes of self-motion manifolds by the extremum equations (paper §III, eqs. 8–9).

If joint ``i`` locks at an angle that some configuration of a self-motion
manifold of ``x`` takes, ``x`` stays reachable by moving the other joints along
that manifold; the ranges of all joints over the manifold make its *bounding
box* (Lewis & Maciejewski [12]), and the union of the boxes of all manifolds is
the ``B_xd`` of §V.

:func:`bounding_boxes` follows the paper: at an extremum of joint ``i`` the
manifold is tangent to the hyperplane ``qᵢ = const``, so the ``i``-th component
of the null vector vanishes (eqs. 8–9; :func:`extremum_configurations`). For the
planar 3R arm these equations have closed-form solutions (two links collinear
with the end effector, :func:`fttools.model.ik3r.extrema_3r`); for other arms
the tracer's refined turning points solve them numerically. The extrema
partition each joint's circle, and the segments whose midpoint the manifold
attains make up the box (the midpoint test).

Angles are radians; joints are numbered from 1 wherever a user names one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fttools.model.arm import CLOSED_FORM_3R, PLANAR_CHAIN, PlanarArm
from fttools.model.checked import CheckedTarget
from fttools.model.ik3r import extrema_3r
from fttools.model.spatial import arm_from_dict
from fttools.theory.manifolds import (
    SelfMotion,
    SelfMotionManifold,
    check_self_motion_target,
    self_motion_manifolds,
)
from fttools.util.circle import AngleSet, to_degrees, unique_on_torus, wrap
from fttools.util.containers import SequenceOf
from fttools.util.store import array_from_json
from fttools.util.validation import as_batch, joint_indices

__all__ = [
    "ManifoldBox",
    "ReachabilityBoxes",
    "bounding_boxes",
    "extremum_configurations",
]


def extremum_configurations(
    arm: PlanarArm, x, joint: int, *, motion: SelfMotion | None = None, method: str = "auto"
):
    """Configurations with ``f(q) = x`` and ``n_J(i) = 0`` (eqs. 8–9) for a joint numbered from 1.

    For the planar 3R arm the solutions are in closed form (see the module
    notes) unless ``method`` is ``"numeric"``; otherwise they are
    the tracer's turning points, refined by Newton on the square system
    (:func:`~fttools.theory.tracing.polish_extrema`), on the manifolds ``motion``
    (found by ``method`` when omitted).

    Returns
    -------
    numpy.ndarray, shape (k, n)
        Angles wrapped to ``(-π, π]``.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.boxes import extremum_configurations
    >>> q = extremum_configurations(PlanarArm(), paper.XD, joint=1)
    >>> np.degrees(np.sort(q[:, 0])).round(2).tolist()
    [-24.3, 114.3]
    """
    (i,) = joint_indices(joint, arm.n)
    x = check_self_motion_target(arm, x)
    if CLOSED_FORM_3R in arm.capabilities and method != "numeric":
        return extrema_3r(arm, x, i)
    motion = self_motion_manifolds(arm, x, method=method) if motion is None else motion
    pts = [m.turning_points[i] for m in motion]
    return unique_on_torus(wrap(np.vstack(pts))) if pts else np.zeros((0, arm.n))


@dataclass(frozen=True, eq=False)
class ManifoldBox:
    """The bounding box of one self-motion manifold: the range of every joint on it.

    Attributes
    ----------
    manifold : SelfMotionManifold
    intervals : tuple of AngleSet
        Range of each joint (index 0 is joint 1); a full circle for a joint
        that is unconstrained on this manifold.
    extrema : tuple of numpy.ndarray
        For each joint, the configurations on this manifold where it takes
        its extreme values (solutions of eqs. 8–9), shape ``(k, n)``.
    """

    manifold: SelfMotionManifold
    intervals: tuple[AngleSet, ...]
    extrema: tuple[np.ndarray, ...] = field(repr=False)

    def interval(self, joint: int) -> AngleSet:
        """Range of a joint numbered from 1."""
        (i,) = joint_indices(joint, self.manifold.arm.n)
        return self.intervals[i]

    def contains(self, q, tol: float = 1e-9) -> np.ndarray:
        """True where every joint of ``q`` (..., n) lies within its range.

        Angles within ``tol`` (radians) of a range count as inside; the default
        absorbs round-off in the computed extremes (a range may be a single angle).
        """
        q = as_batch(q, self.manifold.arm.n, "q")
        inside = np.ones(q.shape[:-1], dtype=bool)
        for i, interval in enumerate(self.intervals):
            inside &= interval.contains(q[..., i], tol)
        return inside

    def bounds_deg(self) -> list[list[float]]:
        """``[lo, hi]`` per joint in degrees.

        ``lo > hi`` is a range through 180°; ``[-180, 180]`` an unconstrained joint.
        """
        out = []
        for j, interval in enumerate(self.intervals, start=1):
            arcs = interval.to_degrees()
            if len(arcs) != 1:
                raise ValueError(
                    f"the range of joint {j} on this manifold is not a single arc ({interval!r})"
                )
            out.append([arcs[0][0], arcs[0][1]])
        return out

    def summary_dict(self) -> dict:
        """JSON-ready bounds in degrees: the box of ``fttools box --json``."""
        return {
            "bounds_deg": self.bounds_deg(),
            "unconstrained": [bool(s.is_full) for s in self.intervals],
            "extrema_q_deg": {
                str(i + 1): to_degrees(e).tolist() for i, e in enumerate(self.extrema)
            },
        }

    def to_dict(self, *, manifold: bool = True) -> dict:
        """:meth:`summary_dict` and, in radians, what :meth:`from_dict` needs.

        ``manifold=False`` leaves the manifold out (:class:`ReachabilityBoxes` holds it).
        """
        out = {
            **self.summary_dict(),
            "intervals": [s.to_dict() for s in self.intervals],
            "extrema": [e.tolist() for e in self.extrema],
        }
        if manifold:
            out["manifold"] = self.manifold.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: dict, *, manifold: SelfMotionManifold | None = None) -> ManifoldBox:
        """The box of :meth:`to_dict`; ``manifold`` if its dict leaves the manifold out."""
        if manifold is None:
            manifold = SelfMotionManifold.from_dict(data["manifold"])
        return cls(
            manifold=manifold,
            intervals=tuple(AngleSet.from_dict(s) for s in data["intervals"]),
            extrema=tuple(array_from_json(e, shape=(-1, manifold.arm.n)) for e in data["extrema"]),
        )


@dataclass(frozen=True, eq=False)
class ReachabilityBoxes(SequenceOf):
    """The bounding boxes of all self-motion manifolds of a target (``B_xd`` of §V)."""

    arm: PlanarArm
    x: np.ndarray
    motion: SelfMotion
    boxes: tuple[ManifoldBox, ...]

    _sequence_field = "boxes"

    def reachable_angles(self, joint: int) -> AngleSet:
        """Angles at which a lock of ``joint`` (from 1) leaves ``x`` reachable.

        The union over the manifolds of that joint's range.
        """
        out = AngleSet.empty()
        for box in self.boxes:
            out = out | box.interval(joint)
        return out

    def contains(self, q, tol: float = 1e-9) -> np.ndarray:
        """True where ``q`` lies inside the box of at least one manifold (the union ``B_xd``)."""
        q = as_batch(q, self.arm.n, "q")
        inside = np.zeros(q.shape[:-1], dtype=bool)
        for box in self.boxes:
            inside |= box.contains(q, tol)
        return inside

    def summary_dict(self) -> dict:
        """JSON-ready bounds in degrees (:meth:`ManifoldBox.summary_dict`), per manifold."""
        return {
            "xd": self.x.tolist(),
            **self.arm.summary_dict(),
            "manifolds": [box.summary_dict() for box in self.boxes],
        }

    def to_dict(self) -> dict:
        """:meth:`summary_dict`'s keys, each box completed, and the manifolds (``motion``).

        A box whose manifold is one of ``motion``'s names it by index (``manifold_index``).
        """

        def box_dict(box):
            for k, m in enumerate(self.motion.manifolds):
                if box.manifold is m:
                    return {**box.to_dict(manifold=False), "manifold_index": k}
            return box.to_dict()

        return {
            "xd": self.x.tolist(),
            **self.arm.summary_dict(),
            "manifolds": [box_dict(box) for box in self.boxes],
            "arm": self.arm.to_dict(),
            "motion": self.motion.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> ReachabilityBoxes:
        """The boxes of :meth:`to_dict`.

        Examples
        --------
        >>> from fttools import PlanarArm, paper
        >>> from fttools.theory.boxes import ReachabilityBoxes, bounding_boxes
        >>> boxes = bounding_boxes(PlanarArm(), paper.FIG1_XD)
        >>> again = ReachabilityBoxes.from_dict(boxes.to_dict())
        >>> again.reachable_angles(1) == boxes.reachable_angles(1)
        True
        """
        motion = SelfMotion.from_dict(data["motion"])
        boxes = []
        for box in data["manifolds"]:
            k = box.get("manifold_index")
            boxes.append(ManifoldBox.from_dict(box, manifold=None if k is None else motion[k]))
        return cls(
            arm=arm_from_dict(data["arm"]),
            x=array_from_json(data["xd"]),
            motion=motion,
            boxes=tuple(boxes),
        )

    def plot(self, **kwargs):
        """The paper's Fig. 1: the manifolds of the target and their bounding boxes (§III).

        Delegates to :func:`fttools.plotting.plot_reachability`, with these boxes.

        Parameters
        ----------
        **kwargs
            ``joints`` (of the right panel), ``figsize``: those of
            :func:`~fttools.plotting.plot_reachability`.

        Returns
        -------
        matplotlib.figure.Figure

        Examples
        --------
        >>> from fttools import PlanarArm, paper
        >>> from fttools.theory.boxes import bounding_boxes
        >>> fig = bounding_boxes(PlanarArm(), paper.FIG1_XD).plot()
        >>> [ax.name for ax in fig.axes]
        ['3d', 'rectilinear']
        """
        from fttools.plotting import plot_reachability

        return plot_reachability(self, **kwargs)


def _described(arm) -> str:
    """An arm in a message: a planar arm by its links (and task), another by its repr."""
    if PLANAR_CHAIN in arm.capabilities:
        return f"links {arm.links.tolist()} ({arm.task})"
    return repr(arm)


def bounding_boxes(arm: PlanarArm, x, *, motion: SelfMotion | None = None, **trace_options):
    """Bounding boxes of the self-motion manifolds of ``x`` by the extremum equations (§III).

    For every joint: solve eqs. (8)–(9) for the configurations where it is at
    an extremum (:func:`extremum_configurations`), assign each to the manifold
    it lies on, cut the joint's circle at the extremal angles of that
    manifold and keep the segments whose midpoint the manifold attains. A
    joint with no extremum on a manifold spans the whole circle there.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy (3 links and the position task, 4 and the pose task).
    x : array_like, shape (m,)
    motion : SelfMotion, optional
        The manifolds of ``x``
        (:func:`~fttools.theory.manifolds.self_motion_manifolds`); found here when
        omitted, in closed form for the planar 3R arm. They only decide which
        extrema and which segments belong to which box, so the bounds are those
        of the extremum equations either way. Manifolds of another target or
        arm raise ``ValueError``.
    **trace_options
        Passed to :func:`~fttools.theory.manifolds.self_motion_manifolds` (e.g.
        ``method="numeric"``); its ``method`` also decides how the extrema are
        found (in closed form for the 3R arm unless ``"numeric"``).

    Returns
    -------
    ReachabilityBoxes

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §III eqs. (8)–(9) and §V.

    Examples
    --------
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.boxes import bounding_boxes
    >>> boxes = bounding_boxes(PlanarArm(), paper.XD)
    >>> [[round(v, 2) for v in b] for b in boxes[0].bounds_deg()]
    [[-24.3, 114.3], [-111.8, 111.8], [-111.8, 111.8]]
    """
    x = check_self_motion_target(arm, x)
    checked = CheckedTarget(arm, x)  # passed on: nothing inward checks x again
    if motion is None:
        motion = self_motion_manifolds(arm, checked, **trace_options)
    elif not isinstance(motion, SelfMotion):
        raise TypeError(
            f"motion must be the SelfMotion of self_motion_manifolds, got {type(motion).__name__}"
        )
    elif not (motion.arm == arm and np.allclose(motion.x, x, rtol=0, atol=1e-12)):
        # Boxes built from another target's manifolds would silently be that target's.
        raise ValueError(
            f"motion holds the manifolds of x = {motion.x.tolist()} for {_described(motion.arm)}, "
            f"not of x = {x.tolist()} for {_described(arm)}; pass self_motion_manifolds(arm, x) "
            "or omit it"
        )
    method = trace_options.get("method", "auto")
    per_joint = [
        extremum_configurations(arm, checked, j + 1, motion=motion, method=method)
        for j in range(arm.n)
    ]
    owner = [motion.which(e) if len(e) else np.zeros(0, dtype=int) for e in per_joint]
    boxes = []
    for k, manifold in enumerate(motion):
        intervals, extrema = [], []
        for i in range(arm.n):
            mine = per_joint[i][owner[i] == k]
            extrema.append(mine)
            if manifold.unconstrained[i] or len(mine) == 0:
                intervals.append(AngleSet.full())
                continue
            cuts = np.unique(np.round(wrap(mine[:, i]), 12))
            if len(cuts) == 1:
                # One extremal value only: the joint is constant on the manifold (e.g. q2, q3
                # at the centre of the unit arm's workspace), or it sweeps the circle.
                a = float(cuts[0])
                attained = manifold.attains(i + 1, a + np.pi)
                intervals.append(AngleSet.full() if attained else AngleSet.arc(a, a))
                continue
            kept = AngleSet.empty()
            for a, b in zip(cuts, np.roll(cuts, -1), strict=True):
                if manifold.attains(i + 1, a + 0.5 * np.mod(b - a, 2 * np.pi)):
                    kept = kept | AngleSet.arc(a, b)
            intervals.append(kept)
        boxes.append(
            ManifoldBox(manifold=manifold, intervals=tuple(intervals), extrema=tuple(extrema))
        )
    return ReachabilityBoxes(arm=arm, x=x, motion=motion, boxes=tuple(boxes))
