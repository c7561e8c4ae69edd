"""What §V computes once for the desired position: the boxes ``B_xd`` and the sink ranges.

For a desired position ``x_d`` the procedure of §V needs, once, the union
``B_xd`` of the bounding boxes of its self-motion manifolds (§III) — per joint,
the angles at which a lock leaves ``x_d`` reachable — and, for every joint, the
range of angles at which its stationary manifolds carry erroneous sinks
(§IV-C). :func:`analyse_target` computes both; every initial position of a
sweep is then judged against them. The sink ranges come from the scan of the
lock angle of :mod:`fttools.theory.sink_scan` (closed-form rest configurations, ends
bisected to 1e-9 rad); :func:`fttools.theory.sinks.analyse_sinks`, which traces the
stationary manifolds, gives the same ranges (to its tracing accuracy) some 50
times slower and stays for the segments of Fig. 3.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from fttools.model.arm import CLOSED_FORM_3R, PlanarArm
from fttools.model.checked import check_target
from fttools.model.law import ControlLaw, as_control_law
from fttools.model.spatial import arm_from_dict
from fttools.theory.boxes import ReachabilityBoxes, bounding_boxes
from fttools.theory.sink_scan import scan_sink_range
from fttools.theory.sink_scan_numeric import scan_sink_range_numeric
from fttools.theory.sinks import DEFAULT_ZERO_BAND
from fttools.util.circle import AngleSet
from fttools.util.store import array_from_json
from fttools.util.validation import as_choice

__all__ = ["TargetAnalysis", "analyse_target", "analyse_targets", "radial_sink_ranges"]

#: The ways of :func:`analyse_target`.
TARGET_METHODS = ("auto", "closed_form", "numeric")

#: Targets whose distances from the base agree to this many decimals share one
#: sink analysis (:func:`analyse_targets`): the grid's mirror images differ in the
#: last bits of their distance.
RADIUS_DIGITS = 12


@dataclass(frozen=True, eq=False)
class TargetAnalysis:
    """What §V computes once for ``x_d``: the boxes and the sink range of every joint.

    Attributes
    ----------
    arm : PlanarArm
    xd : numpy.ndarray, shape (2,)
    boxes : ReachabilityBoxes
        ``B_xd``.
    reachable : tuple of AngleSet
        Per joint (index 0 is joint 1), the angles at which a lock leaves ``x_d`` reachable.
    sink_ranges : tuple of AngleSet
        Per joint, the angles at which the failed arm has an erroneous sink.
    zero_band : float
    law : ControlLaw
        The control law of the sink analysis (its weight shapes the sinks).
    """

    arm: PlanarArm
    xd: np.ndarray
    boxes: ReachabilityBoxes
    reachable: tuple[AngleSet, ...]
    sink_ranges: tuple[AngleSet, ...]
    zero_band: float
    law: ControlLaw = field(default_factory=ControlLaw)

    def check_matches(self, arm: PlanarArm, xd, *, zero_band: float, law: ControlLaw) -> None:
        """``ValueError`` unless this is the analysis of ``arm`` and ``xd`` (zero band, ``W``).

        The gain and the speed limit do not shape boxes or sinks, so they may differ.
        """
        if (
            not np.allclose(self.xd, xd, rtol=0, atol=1e-12)
            or not np.array_equal(self.arm.links, arm.links)
            or self.arm.task != arm.task
            or self.zero_band != zero_band
            or self.law.to_dict()["weight"] != law.to_dict()["weight"]
        ):
            raise ValueError("target was analysed for another arm, x_d, zero band or weight W")

    def overlap(self, joint: int) -> AngleSet:
        """Angles of ``joint`` (from 1) to check by brute force: reachable and in a sink range."""
        return self.reachable[joint - 1] & self.sink_ranges[joint - 1]

    def summary_dict(self) -> dict:
        """JSON-ready, in degrees: the boxes' bounds, the reachable and the sink ranges.

        The ``"xd_analysis"`` of ``fttools sweep --json``, and what the key of a sweep
        given this analysis digests (:func:`~fttools.analysis.sweep.sweep_parameters`).
        """

        def arcs(s: AngleSet):
            return [list(a) for a in s.to_degrees()]

        return {
            "xd": self.xd.tolist(),
            "links": self.arm.links.tolist(),
            "boxes": self.boxes.summary_dict()["manifolds"],
            "reachable_deg": {str(i + 1): arcs(s) for i, s in enumerate(self.reachable)},
            "sink_range_deg": {str(i + 1): arcs(s) for i, s in enumerate(self.sink_ranges)},
            "zero_band": self.zero_band,
        }

    def to_dict(self) -> dict:
        """:meth:`summary_dict` and, in radians, what :meth:`from_dict` needs."""

        def sets(s: tuple[AngleSet, ...]):
            return {str(i + 1): a.to_dict() for i, a in enumerate(s)}

        return {
            **self.summary_dict(),
            "arm": self.arm.to_dict(),
            "law": self.law.to_dict(),
            "reachable": sets(self.reachable),
            "sink_ranges": sets(self.sink_ranges),
            "reachability": self.boxes.to_dict(),
        }

    #: The keys :meth:`from_dict` needs beyond those of :meth:`summary_dict`.
    EXACT_KEYS = ("arm", "law", "reachable", "sink_ranges", "reachability")

    @classmethod
    def from_dict(cls, data: dict) -> TargetAnalysis:
        """The analysis of :meth:`to_dict`; ``ValueError`` for a :meth:`summary_dict` alone.

        Examples
        --------
        >>> from fttools import PlanarArm, paper
        >>> from fttools.analysis.target import TargetAnalysis, analyse_target
        >>> target = analyse_target(PlanarArm(), paper.XD)
        >>> again = TargetAnalysis.from_dict(target.to_dict())
        >>> again.sink_ranges == target.sink_ranges and again.law == target.law
        True
        """
        missing = [k for k in cls.EXACT_KEYS if k not in data]
        if missing:
            raise ValueError(
                f"the dict lacks {', '.join(missing)}: it is a summary of a target analysis "
                "(summary_dict, degrees), not TargetAnalysis.to_dict()"
            )

        def sets(d: dict):
            return tuple(AngleSet.from_dict(d[str(j)]) for j in range(1, len(d) + 1))

        return cls(
            arm=arm_from_dict(data["arm"]),
            xd=array_from_json(data["xd"]),
            boxes=ReachabilityBoxes.from_dict(data["reachability"]),
            reachable=sets(data["reachable"]),
            sink_ranges=sets(data["sink_ranges"]),
            zero_band=float(data["zero_band"]),
            law=ControlLaw.from_dict(data["law"]),
        )


def analyse_target(
    arm: PlanarArm,
    xd,
    *,
    law: ControlLaw | None = None,
    zero_band: float = DEFAULT_ZERO_BAND,
    executor: Executor | None = None,
    method: str = "auto",
) -> TargetAnalysis:
    """The boxes ``B_xd`` and the sink range of every joint for a desired position (§V, step 1).

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy.
    xd : array_like, shape (m,)
    law : ControlLaw, optional
    zero_band : float, optional
        Zero band of the sink test (§IV-C): where the closed-form scan looks closer
        (the numeric scan finds the same ranges without it).
    executor : concurrent.futures.Executor, optional
        Accepted for compatibility and not used: the sink scan takes some 0.05 s
        per joint, less than handing the joints to workers would cost.
    method : {"auto", "closed_form", "numeric"}, optional
        ``"closed_form"``: the 3R arm's boxes and sink scan; ``"numeric"``: the traced
        boxes (:func:`~fttools.theory.boxes.bounding_boxes` with ``method="numeric"``)
        and the scan by continuation
        (:func:`~fttools.theory.sink_scan_numeric.scan_sink_range_numeric`), for any
        arm with one degree of redundancy; ``"auto"``: the closed form where the arm
        has it.

    Returns
    -------
    TargetAnalysis

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.analysis.target import analyse_target
    >>> target = analyse_target(PlanarArm(paper.LINKS), paper.XD)
    >>> np.round(np.degrees(target.reachable[0].intervals), 2).tolist()
    [[-24.3, 114.3]]
    >>> target.overlap(1).is_empty
    True
    """
    method = as_choice(method, "method", TARGET_METHODS)
    if method == "auto":
        method = "closed_form" if CLOSED_FORM_3R in arm.capabilities else "numeric"
    target = check_target(arm, xd)
    law = as_control_law(law)
    joints = range(1, arm.n + 1)
    if method == "numeric":
        boxes = bounding_boxes(arm, target, method="numeric")
        sinks = [scan_sink_range_numeric(arm, target, j, law=law) for j in joints]
    else:
        boxes = bounding_boxes(arm, target)
        sinks = [scan_sink_range(arm, target, j, law=law, zero_band=zero_band) for j in joints]
    return TargetAnalysis(
        arm=arm,
        xd=np.array(target.xd, dtype=np.float64),
        boxes=boxes,
        reachable=tuple(boxes.reachable_angles(j) for j in joints),
        sink_ranges=tuple(sinks),
        zero_band=float(zero_band),
        law=law,
    )


def _sink_ranges_at(arm: PlanarArm, radius: float, law: ControlLaw, zero_band: float):
    # Module level, so that worker processes can unpickle it.
    xd = np.array([radius, 0.0])
    return tuple(
        scan_sink_range(arm, xd, j, law=law, zero_band=zero_band) for j in range(1, arm.n + 1)
    )


def _numeric_analysis(target, law: ControlLaw, zero_band: float) -> TargetAnalysis:
    # Module level, so that worker processes can unpickle it.
    return analyse_target(target.arm, target, law=law, zero_band=zero_band, method="numeric")


def radial_sink_ranges(
    arm: PlanarArm,
    radii,
    *,
    law: ControlLaw | None = None,
    zero_band: float = DEFAULT_ZERO_BAND,
    executor: Executor | None = None,
) -> dict[float, tuple[AngleSet, ...]]:
    """The sink ranges of every joint for targets ``(r, 0)``, one per distance ``r`` (§IV-C).

    A turn of the base by ``φ`` turns the whole failed motion: with ``x_d``
    turned by ``φ`` and joint 1 locked ``φ`` further, the motion is the same
    turned by ``φ`` (``J`` turns with the base, and ``G`` and the error with
    it, for any weight ``W``). So the sink ranges of ``x_d = r (cos φ, sin φ)``
    are those of ``(r, 0)``, joint 1's turned by ``φ`` (:func:`analyse_targets`).

    Parameters
    ----------
    arm : PlanarArm
    radii : array_like of float
        Distances from the base (rounded to :data:`RADIUS_DIGITS` decimals).
    law : ControlLaw, optional
    zero_band : float, optional
    executor : concurrent.futures.Executor, optional
        Scans the distances there (``executor.map``), else in this process.

    Returns
    -------
    dict
        Rounded distance → the sink range of each joint.
    """
    law = as_control_law(law)
    radii = sorted({round(float(r), RADIUS_DIGITS) for r in np.ravel(radii)})
    args = ([arm] * len(radii), radii, [law] * len(radii), [float(zero_band)] * len(radii))
    mapped = (
        map(_sink_ranges_at, *args) if executor is None else executor.map(_sink_ranges_at, *args)
    )
    return dict(zip(radii, mapped, strict=True))


def analyse_targets(
    arm: PlanarArm,
    xds,
    *,
    law: ControlLaw | None = None,
    zero_band: float = DEFAULT_ZERO_BAND,
    executor: Executor | None = None,
    sink_ranges: dict | None = None,
) -> list[TargetAnalysis]:
    """:func:`analyse_target` for many desired positions, one sink scan per distance from the base.

    For the planar 3R positioner the boxes are computed for every target (in
    closed form); the sink ranges once per distance (:func:`radial_sink_ranges`)
    and turned to each target's direction. They agree with :func:`analyse_target`'s
    to the scan's accuracy (its ends are bisected to 1e-9 rad), not bit for bit.

    Any other arm of the class (the pose task) gets :func:`analyse_target` with the
    numeric method for every target. The turn of the base still holds (it turns
    a pose's orientation with it), but it maps ``(x, y, φ)`` to ``(r, 0, φ − β)``
    with ``β`` the target's direction: the targets of a grid at one orientation
    differ in ``φ − β``, so no two of them would share an analysis.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy.
    xds : array_like, shape (N, m)
    law, zero_band : optional
        As for :func:`analyse_target`.
    executor : concurrent.futures.Executor, optional
        Where to run the sink scans (the numeric analyses, one per target).
    sink_ranges : dict, optional
        The result of :func:`radial_sink_ranges` for these targets, if computed
        already (the planar 3R positioner only).

    Returns
    -------
    list of TargetAnalysis

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.analysis.target import analyse_target, analyse_targets
    >>> arm = PlanarArm(paper.LINKS)
    >>> turned, = analyse_targets(arm, [paper.XD])
    >>> direct = analyse_target(arm, paper.XD)
    >>> all(a == b for a, b in zip(turned.sink_ranges, direct.sink_ranges))
    True
    """
    law = as_control_law(law)
    checked = check_target(arm, np.asarray(xds, dtype=np.float64).reshape(-1, arm.m))
    if CLOSED_FORM_3R not in arm.capabilities:
        if sink_ranges is not None:
            raise ValueError(
                "sink_ranges by distance from the base apply to the planar 3R positioner "
                f"only; this arm has {arm.n} links and the {arm.task} task"
            )
        rows = list(checked.rows())
        args = (rows, [law] * len(rows), [float(zero_band)] * len(rows))
        if executor is None:
            return list(map(_numeric_analysis, *args))
        return list(executor.map(_numeric_analysis, *args))
    xds = checked.xd
    radii = np.hypot(xds[:, 0], xds[:, 1])
    if sink_ranges is None:
        sink_ranges = radial_sink_ranges(
            arm, radii, law=law, zero_band=zero_band, executor=executor
        )
    out = []
    for row, xd, r in zip(checked.rows(), xds, radii, strict=True):
        ranges = sink_ranges[round(float(r), RADIUS_DIGITS)]
        turn = float(np.arctan2(xd[1], xd[0]))
        boxes = bounding_boxes(arm, row)
        out.append(
            TargetAnalysis(
                arm=arm,
                xd=xd.copy(),
                boxes=boxes,
                reachable=tuple(boxes.reachable_angles(j) for j in range(1, arm.n + 1)),
                sink_ranges=(ranges[0].rotated(turn), *ranges[1:]),
                zero_band=float(zero_band),
                law=law,
            )
        )
    return out
