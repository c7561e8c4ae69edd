"""What §V computes once for the desired position: the boxes ``B_xd`` and the sink ranges.

For a desired position ``x_d`` the procedure of §V needs, once, the union
``B_xd`` of the bounding boxes of its self-motion manifolds (§III) — per joint,
the angles at which a lock leaves ``x_d`` reachable — and, for every joint, the
range of angles at which its stationary manifolds carry erroneous sinks
(§IV-C). :func:`analyse_target` computes both; every initial position of a
sweep is then judged against them. The sink ranges come from the scan of the
lock angle of :mod:`fttools.sink_scan` (closed-form rest configurations, ends
bisected to 1e-9 rad); :func:`fttools.sinks.sink_analysis`, which traces the
stationary manifolds, gives the same ranges (to its tracing accuracy) some 50
times slower and stays for the segments of Fig. 3.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass, field

import numpy as np

from .arm import PlanarArm
from .circle import AngleSet
from .law import ControlLaw, as_control_law
from .selfmotion import ReachabilityBoxes, bounding_boxes
from .sink_scan import scan_sink_range
from .sinks import DEFAULT_ZERO_BAND

__all__ = ["TargetAnalysis", "analyse_target"]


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
            or self.zero_band != zero_band
            or self.law.to_dict()["weight"] != law.to_dict()["weight"]
        ):
            raise ValueError("target was analysed for another arm, x_d, zero band or weight W")

    def overlap(self, joint: int) -> AngleSet:
        """Angles of ``joint`` (from 1) to check by brute force: reachable and in a sink range."""
        return self.reachable[joint - 1] & self.sink_ranges[joint - 1]

    def to_dict(self) -> dict:
        def arcs(s: AngleSet):
            return [list(a) for a in s.to_degrees()]

        return {
            "xd": self.xd.tolist(),
            "links": self.arm.links.tolist(),
            "boxes": self.boxes.to_dict()["manifolds"],
            "reachable_deg": {str(i + 1): arcs(s) for i, s in enumerate(self.reachable)},
            "sink_range_deg": {str(i + 1): arcs(s) for i, s in enumerate(self.sink_ranges)},
            "zero_band": self.zero_band,
        }


def analyse_target(
    arm: PlanarArm,
    xd,
    *,
    law: ControlLaw | None = None,
    zero_band: float = DEFAULT_ZERO_BAND,
    executor: Executor | None = None,
) -> TargetAnalysis:
    """The boxes ``B_xd`` and the sink range of every joint for a desired position (§V, step 1).

    Parameters
    ----------
    arm : PlanarArm
    xd : array_like, shape (2,)
    law : ControlLaw, optional
    zero_band : float, optional
        Zero band of the sink test (§IV-C).
    executor : concurrent.futures.Executor, optional
        Accepted for compatibility and not used: the sink scan takes some 0.05 s
        per joint, less than handing the joints to workers would cost.

    Returns
    -------
    TargetAnalysis

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.target import analyse_target
    >>> target = analyse_target(PlanarArm(paper.LINKS), paper.XD)
    >>> np.round(np.degrees(target.reachable[0].intervals), 2).tolist()
    [[-24.3, 114.3]]
    >>> target.overlap(1).is_empty
    True
    """
    xd = arm.check_reachable(xd, "x_d")
    law = as_control_law(law)
    boxes = bounding_boxes(arm, xd)
    joints = range(1, arm.n + 1)
    sinks = [scan_sink_range(arm, xd, j, law=law, zero_band=zero_band) for j in joints]
    return TargetAnalysis(
        arm=arm,
        xd=np.array(xd, dtype=np.float64),
        boxes=boxes,
        reachable=tuple(boxes.reachable_angles(j) for j in joints),
        sink_ranges=tuple(sinks),
        zero_band=float(zero_band),
        law=law,
    )
