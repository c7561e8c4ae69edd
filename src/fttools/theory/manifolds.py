"""Self-motion manifolds: their types, the closed form of the 3R arm, the dispatcher (§III, Fig. 1).

The configurations that put the end effector at ``x`` form its *self-motion
manifolds*: for one degree of redundancy, closed curves in joint space (the
torus), one or several. If joint ``i`` locks at an angle that some
configuration of a manifold takes, ``x`` stays reachable by moving the other
joints along that manifold; the range of joint ``i`` over the manifold is
therefore the guaranteed-reachable range, and the ranges of all joints make
the manifold's *bounding box* (Lewis & Maciejewski [12];
:mod:`fttools.theory.boxes`).

:func:`self_motion_manifolds` finds them in one of two ways, chosen by
``method``, with the same manifolds in the same order (:class:`SelfMotion`, one
:class:`SelfMotionManifold` per connected component):

* ``"trace"``: numeric continuation along the null vector of ``J``
  (:mod:`fttools.theory.tracing`), for any arm with one degree of redundancy;
* ``"closed_form"``: for the planar 3R arm, the inverse kinematics of links 2–3
  for each ``q₁`` (:mod:`fttools.model.ik3r`), whose joint-1 extremum
  configurations (eqs. 8–9) end each arc of feasible ``q₁``; ``"auto"`` takes
  it where the arm has it, the tracer stays its reference.

Angles are radians and continuous along a curve; joints are numbered from 1
wherever a user names one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fttools.errors import SingularConfigurationError
from fttools.model.arm import CLOSED_FORM_3R, ONE_REDUNDANCY, PLANAR_CHAIN, PlanarArm
from fttools.model.checked import target_position
from fttools.model.ik3r import (
    EXTREMUM_DECIMALS,
    extrema_3r,
    feasible_arcs,
    ik_3r_branches,
    inverse_kinematics_3r,
    q1_extremum_angles_many,
)
from fttools.model.spatial import arm_from_dict
from fttools.theory.tracing import (
    project_to_target,
    resample_polyline,
    torus_distance,
    trace_self_motion,
)
from fttools.util.circle import AngleSet, to_degrees, wrap
from fttools.util.containers import SequenceOf
from fttools.util.store import array_from_json
from fttools.util.validation import as_batch, as_choice, as_int, joint_indices

__all__ = [
    "SelfMotion",
    "SelfMotionManifold",
    "check_self_motion_target",
    "self_motion_manifolds",
]

#: Targets closer than this (relative to the reach) to a critical radius are
#: refused: their manifolds pass through, or pinch near, a singular configuration.
#: Near the margin the pinch is ~sqrt(distance) wide, and the tracer's step is
#: reduced below it (see :func:`~fttools.theory.tracing.trace_self_motion`).
CRITICAL_MARGIN = 1e-4
#: Largest chord, in joint space (radians), of the polyline that stands for a
#: closed-form manifold (its ``trace``): half the tracer's default step, so that
#: :meth:`SelfMotion.which` and :meth:`SelfMotionManifold.attains` see the curve at
#: least as finely as on a traced one.
CLOSED_FORM_CHORD = 0.005
#: Points per branch of the first polyline, before its chords are subdivided.
_CLOSED_FORM_START = 129
#: Subdivision passes: a pass splits every chord longer than ``CLOSED_FORM_CHORD`` evenly
#: in the curve's parameter; next to a pinch (a target just off a critical radius) the
#: curve bends within one chord and a second or third pass finishes it.
_CLOSED_FORM_PASSES = 8
_TWO_PI = 2.0 * np.pi


def check_self_motion_target(arm: PlanarArm, x) -> np.ndarray:
    """``x`` as one target ``(m,)`` whose self-motion manifolds are smooth closed curves.

    Raises ``UnsupportedArmError`` (a ``ValueError``) unless ``arm`` has one degree
    of redundancy (:data:`~fttools.model.arm.ONE_REDUNDANCY`), ``ValueError`` unless
    ``x`` is one target, ``UnreachableTargetError`` if ``x`` is out of reach and
    ``SingularConfigurationError`` within :data:`CRITICAL_MARGIN` of a critical
    radius (:meth:`~fttools.model.arm.PlanarArm.critical_radii`; for the pose task
    the wrist's distance from the base). A spatial arm has no closed form of its
    singular targets: the tracer refuses a curve that meets a singularity instead.
    """
    arm.require(ONE_REDUNDANCY, "the self-motion manifolds")
    x = target_position(arm, x, "x")
    if x.ndim != 1:
        raise ValueError(f"x must be one target of shape ({arm.m},), got shape {x.shape}")
    if PLANAR_CHAIN not in arm.capabilities:
        return x
    r = float(np.linalg.norm(arm.positioning_point(x)))
    radii = arm.critical_radii()
    near = np.abs(radii - r) < CRITICAL_MARGIN * arm.reach
    if np.any(near):
        point = "|x|" if arm.m == 2 else "the wrist's distance from the base"
        raise SingularConfigurationError(
            f"the self-motion manifold of x = {x.tolist()} passes through a singular "
            f"configuration: {point} = {r:.9g} is a critical radius of this arm "
            f"({radii[near][0]:.9g}, the positioning links collinear)"
        )
    return x


@dataclass(frozen=True, eq=False)
class SelfMotionManifold:
    """One connected component of the self-motion manifold of a target position.

    Attributes
    ----------
    arm : PlanarArm
    x : numpy.ndarray, shape (2,)
    q : numpy.ndarray, shape (k, n)
        Configurations evenly spaced by arc length in joint space around the
        closed curve (continuous angles; the curve closes from ``q[-1]`` back
        to ``q[0]`` plus ``2π × winding``).
    length : float
        Arc length of the closed curve in joint space (radians).
    winding : numpy.ndarray of int, shape (n,)
        Full turns each joint makes once around the curve; a joint that winds
        is unconstrained on this manifold.
    trace : numpy.ndarray, shape (K, n)
        The dense polyline the manifold was found as (finer than ``q``), kept for
        membership tests: the tracer's steps, or the closed form's
        inverse-kinematics polyline (chords ≤ :data:`CLOSED_FORM_CHORD`, the
        extremum configurations among its vertices). Continuous angles, from the
        same start as ``q``.
    turning_points : tuple of numpy.ndarray
        For each joint (index 0 is joint 1), the configurations where its
        null-vector component changes sign along the curve: the local minima and
        maxima of that joint. The tracer's are refined by bisection (it may miss
        one at its starting point); the closed form's are the solutions of
        eqs. (8)–(9) on this manifold, all of them.
    """

    arm: PlanarArm
    x: np.ndarray
    q: np.ndarray
    length: float
    winding: np.ndarray
    trace: np.ndarray = field(repr=False)
    turning_points: tuple = field(repr=False)

    @property
    def unconstrained(self) -> np.ndarray:
        """True for joints that take every angle on this manifold."""
        return self.winding != 0

    def joint_range(self, joint: int) -> AngleSet:
        """The tracer's range of a joint (numbered from 1) over this manifold."""
        (i,) = joint_indices(joint, self.arm.n)
        if self.unconstrained[i]:
            return AngleSet.full()
        values = np.concatenate([self.trace[:, i], self.turning_points[i][:, i]])
        lo, hi = float(values.min()), float(values.max())
        if hi - lo >= 2 * np.pi - 1e-12:
            return AngleSet.full()
        return AngleSet.arc(lo, hi)

    def attains(self, joint: int, angle: float) -> bool:
        """Whether some configuration of this manifold has joint ``joint`` at ``angle``.

        The midpoint test of §III: the closed curve crosses the hyperplane
        ``qᵢ = angle`` (checked on the traced polyline, between neighbours
        less than π apart in that joint).
        """
        (i,) = joint_indices(joint, self.arm.n)
        d = wrap(self.trace[:, i] - angle)
        d_next = np.roll(d, -1)
        crossing = (np.sign(d) != np.sign(d_next)) & (np.abs(d - d_next) < np.pi)
        return bool(np.any(crossing) or np.any(d == 0.0))

    def to_dict(self) -> dict:
        """JSON-ready; ``q_deg`` for reading, the rest (radians) for :meth:`from_dict`."""
        return {
            "length": self.length,
            "winding": self.winding.tolist(),
            "q_deg": to_degrees(self.q).tolist(),
            "arm": self.arm.to_dict(),
            "x": self.x.tolist(),
            "q": self.q.tolist(),
            "trace": self.trace.tolist(),
            "turning_points": [p.tolist() for p in self.turning_points],
        }

    @classmethod
    def from_dict(cls, data: dict) -> SelfMotionManifold:
        """The manifold of :meth:`to_dict`."""
        arm = arm_from_dict(data["arm"])
        joints = (-1, arm.n)
        return cls(
            arm=arm,
            x=array_from_json(data["x"]),
            q=array_from_json(data["q"], shape=joints),
            length=float(data["length"]),
            winding=array_from_json(data["winding"], int),
            trace=array_from_json(data["trace"], shape=joints),
            turning_points=tuple(array_from_json(p, shape=joints) for p in data["turning_points"]),
        )


@dataclass(frozen=True, eq=False)
class SelfMotion(SequenceOf):
    """All self-motion manifolds of a target position."""

    arm: PlanarArm
    x: np.ndarray
    manifolds: tuple[SelfMotionManifold, ...]

    _sequence_field = "manifolds"

    def which(self, q) -> np.ndarray:
        """Index of the manifold nearest to each configuration ``(..., n)`` (on the torus)."""
        q = as_batch(q, self.arm.n, "q")
        dists = np.stack(
            [np.min(torus_distance(q[..., None, :], m.trace), axis=-1) for m in self.manifolds],
            axis=-1,
        )
        return np.argmin(dists, axis=-1)

    def to_dict(self) -> dict:
        """JSON-ready: the arm, the target and each manifold (their :meth:`to_dict`)."""
        return {
            "arm": self.arm.to_dict(),
            "x": self.x.tolist(),
            "manifolds": [m.to_dict() for m in self.manifolds],
        }

    @classmethod
    def from_dict(cls, data: dict) -> SelfMotion:
        """The manifolds of :meth:`to_dict`.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm, paper
        >>> from fttools.theory.manifolds import SelfMotion, self_motion_manifolds
        >>> motion = self_motion_manifolds(PlanarArm(), paper.FIG1_XD, n_points=12)
        >>> again = SelfMotion.from_dict(motion.to_dict())
        >>> all(np.array_equal(a.trace, b.trace) for a, b in zip(motion, again))
        True
        """
        return cls(
            arm=arm_from_dict(data["arm"]),
            x=array_from_json(data["x"]),
            manifolds=tuple(SelfMotionManifold.from_dict(m) for m in data["manifolds"]),
        )


def _finish_manifold(arm, x, poly, winding, n_points, turning_points):
    """The manifold of a closed polyline: evenly spaced points, put back on ``f(q) = x``."""
    q, length = resample_polyline(poly, n_points, closing=poly[0] + 2 * np.pi * winding)
    q, _ = project_to_target(arm, q, x)
    return SelfMotionManifold(
        arm=arm,
        x=x,
        q=q,
        length=length,
        winding=winding,
        trace=poly,
        turning_points=turning_points,
    )


def _branch_vertices(arm: PlanarArm, x: np.ndarray, q1: np.ndarray, branch: int) -> np.ndarray:
    """The configurations ``(k, 3)`` of one inverse-kinematics branch at the angles ``q1``."""
    q2, q3 = ik_3r_branches(arm, x[None, :], q1[None, :], np.cos(q1), np.sin(q1))[branch]
    return np.stack([q1, q2[0], q3[0]], axis=-1)


def _branch_angles(arm, x, q1_of, branch: int, inserts: np.ndarray) -> np.ndarray:
    """Values of ``q₁`` along one branch of a curve, for chords of at most ``CLOSED_FORM_CHORD``.

    ``q1_of`` maps the curve's parameter ``u ∈ [0, 1]`` to ``q₁`` (increasing); the
    chords are subdivided evenly in ``u``, in which the curve is smooth even at the
    ends of an arc (where ``q₁`` turns and the other joints move as ``√(q₁ − a)``).
    ``inserts`` are added as they are: the ``q₁`` of extremum configurations (eqs. 8–9),
    so that they are vertices of the polyline.
    """
    u = np.linspace(0.0, 1.0, _CLOSED_FORM_START)
    for _ in range(_CLOSED_FORM_PASSES):
        q = _branch_vertices(arm, x, q1_of(u), branch)
        chord = np.linalg.norm(wrap(np.diff(q, axis=0)), axis=-1)
        pieces = np.ceil(chord / CLOSED_FORM_CHORD).astype(np.intp)
        if np.all(pieces <= 1):
            break
        pieces = np.maximum(pieces, 1)
        segment = np.repeat(np.arange(len(chord)), pieces)
        part = np.arange(len(segment)) - np.repeat(np.cumsum(pieces) - pieces, pieces)
        du = np.diff(u)[segment]
        u = np.concatenate([u[segment] + du * (part / pieces[segment]), u[-1:]])
    return np.unique(np.concatenate([q1_of(u), inserts]))


def _closed_form_cycles(arm: PlanarArm, x: np.ndarray, extrema: list[np.ndarray]):
    """The self-motion curves of ``x`` as cycles of vertices, in the tracer's order (§III).

    With ``q₁`` given, links 2 and 3 reach ``x`` in two ways. Without joint-1
    extrema each branch is a closed curve that winds once in ``q₁``, seeded (as the
    tracer is) at ``q₁ = 0``; otherwise each feasible arc of ``q₁`` carries one
    closed curve, up one branch and back along the other, between the joint-1
    extremum configurations at its ends, and is seeded at the first of them in the
    order of :func:`extrema_3r`. The curves come in the order of their seeds,
    which is the tracer's.

    Returns
    -------
    list of (numpy.ndarray, numpy.ndarray)
        Per curve, its seed ``(3,)`` and its vertices ``(k, 3)`` in cyclic order
        (angles not unwrapped), the seed first.
    """
    q1_extrema = extrema[0]
    # The q1 of the other joints' extrema, made vertices of whichever branch they are on.
    others = np.concatenate([extrema[1][:, 0], extrema[2][:, 0]])
    ends, count = q1_extremum_angles_many(arm, x[None, :])
    cycles = []
    if count[0] == 0:
        seeds, _ = inverse_kinematics_3r(arm, x, np.array([0.0]))
        inserts = np.mod(others, _TWO_PI)
        for branch in range(2):
            q1 = _branch_angles(arm, x, lambda u: _TWO_PI * u, branch, inserts)
            vertices = _branch_vertices(arm, x, q1[q1 < _TWO_PI], branch)
            vertices[0] = seeds[branch, 0]
            cycles.append((seeds[branch, 0], vertices))
        return cycles
    _, _, start, span = feasible_arcs(arm, x[None, :], ends, count)
    angles = np.round(wrap(q1_extrema[:, 0]), EXTREMUM_DECIMALS)
    arcs = []
    for a, s in zip(start, span, strict=True):
        first = int(np.argmin(np.abs(wrap(angles - a))))
        last = int(np.argmin(np.abs(wrap(angles - (a + s)))))
        rel = np.mod(others - a, _TWO_PI)
        inserts = a + rel[(rel > 0) & (rel < s)]

        def q1_of(u, a=a, s=s):
            return a + (0.5 * s) * (1.0 - np.cos(np.pi * u))

        branches = []
        for branch in range(2):
            q1 = _branch_angles(arm, x, q1_of, branch, inserts)
            branches.append(_branch_vertices(arm, x, q1[(q1 > a) & (q1 < a + s)], branch))
        up, down = branches
        # Up one branch from the first end to the last, back along the other: the ends
        # are the exact joint-1 extremum configurations, where the branches meet.
        cycle = np.vstack([q1_extrema[first], up, q1_extrema[last], down[::-1]])
        if last < first:
            cycle = np.roll(cycle, -(len(up) + 1), axis=0)
        arcs.append((min(first, last), q1_extrema[min(first, last)], cycle))
    arcs.sort(key=lambda arc: arc[0])
    return [(seed, cycle) for _, seed, cycle in arcs]


def _closed_form_manifolds(
    arm: PlanarArm, x: np.ndarray, n_points: int, **tracer_options
) -> SelfMotion:
    """:func:`self_motion_manifolds` of a planar 3R arm in closed form (§III, eqs. 8–9).

    Each curve of :func:`_closed_form_cycles` starts at its seed and runs along
    the null vector there, as the tracer's does; it is unwrapped into continuous
    angles (which gives its winding), the extremum configurations of every joint
    are put on it exactly (they are vertices already, up to round-off) and become
    its turning points, and ``n_points`` configurations evenly spaced by arc length
    are projected onto ``f(q) = x``. The tracer's options do not concern it.
    """
    extrema = [extrema_3r(arm, x, i) for i in range(arm.n)]
    curves = []
    for seed, cycle in _closed_form_cycles(arm, x, extrema):
        # The tracer's direction: the raw null vector at the seed.
        forward = np.dot(arm.null_vector(seed, normalize=False), wrap(cycle[1] - cycle[0]))
        if forward < 0:
            cycle = np.vstack([cycle[:1], cycle[:0:-1]])
        curves.append(np.unwrap(cycle, axis=0))
    turning: list[list[list[np.ndarray]]] = [[[] for _ in range(arm.n)] for _ in curves]
    # Joint 1 last: its extrema are the exact ends of the arcs and must stay so.
    for i in (1, 2, 0):
        for e in extrema[i]:
            distance = [torus_distance(poly, e) for poly in curves]
            k = int(np.argmin([np.min(d) for d in distance]))
            j = int(np.argmin(distance[k]))
            on_curve = e + _TWO_PI * np.round((curves[k][j] - e) / _TWO_PI)
            curves[k][j] = on_curve
            turning[k][i].append(on_curve)
    manifolds = []
    for poly, points in zip(curves, turning, strict=True):
        # As the tracer counts turns: from the last vertex back to the first.
        winding = np.round((poly[-1] - poly[0] + wrap(poly[0] - poly[-1])) / _TWO_PI).astype(int)
        points = tuple(np.array(p).reshape(-1, arm.n) for p in points)
        manifolds.append(_finish_manifold(arm, x, poly, winding, n_points, points))
    return SelfMotion(arm=arm, x=x, manifolds=tuple(manifolds))


def _traced_manifolds(
    arm: PlanarArm, x: np.ndarray, n_points: int, *, covering: bool = False, **tracer_options
):
    """:func:`self_motion_manifolds` by the tracer (:mod:`fttools.theory.tracing`)."""
    curves = trace_self_motion(arm, x, covering=covering, **tracer_options)
    manifolds = [
        _finish_manifold(arm, x, c.poly, c.winding, n_points, c.turning_points) for c in curves
    ]
    return SelfMotion(arm=arm, x=x, manifolds=tuple(manifolds))


#: How each ``method`` of :func:`self_motion_manifolds` finds the manifolds of a checked
#: target, called as ``find(arm, x, n_points, **tracer_options)``; ``"auto"`` is the
#: closed form where the arm has one, else the tracer.
def _numeric_manifolds(arm: PlanarArm, x: np.ndarray, n_points: int, **tracer_options):
    """:func:`self_motion_manifolds` by the tracer from the covering seeds: kinematics only."""
    return _traced_manifolds(arm, x, n_points, covering=True, **tracer_options)


_FINDERS = {
    "closed_form": _closed_form_manifolds,
    "trace": _traced_manifolds,
    "numeric": _numeric_manifolds,
}

#: The ways of :func:`self_motion_manifolds`.
MANIFOLD_METHODS = ("auto", "closed_form", "trace", "numeric")


def self_motion_manifolds(
    arm: PlanarArm,
    x,
    *,
    n_points: int = 360,
    step: float = 0.01,
    n_random_seeds: int = 32,
    rng: np.random.Generator | None = None,
    max_length: float = 500.0,
    method: str = "auto",
) -> SelfMotion:
    """Every connected self-motion manifold of the target ``x`` (§III, Fig. 1).

    Three ways; ``"trace"`` and ``"closed_form"`` give the same manifolds in the
    same order, ``"numeric"`` the same manifolds (order and starting points
    may differ):

    * ``"numeric"`` (any arm with one degree of redundancy, from its kinematics
      only): the tracer from the covering seeds
      (:func:`~fttools.theory.tracing.covering_seeds`: solutions in slices of
      ``q₁`` and the extremum configurations of joint 1, by Newton from a grid;
      for a spatial arm :func:`~fttools.theory.tracing.sampled_seeds`, random starts),
      turning points refined by Newton on eqs. (8)–(9).
    * ``"trace"`` (any arm with one degree of redundancy): seeds — for the planar
      3R arm the closed-form extremum configurations of joint 1 and the
      inverse-kinematics solutions at ``q₁ = 0``, which meet every component; for
      any arm also random configurations projected onto ``f(q) = x`` — are
      traced one component at a time along the null vector; seeds that lie on a
      traced component are skipped.
    * ``"closed_form"`` (the planar 3R arm): with ``q₁`` given, links 2 and 3
      reach ``x`` in two ways. Without joint-1 extrema the two branches are
      closed curves winding once in ``q₁``; otherwise each feasible arc of ``q₁``
      carries one closed curve, whose ends are the joint-1 extremum
      configurations of eqs. (8)–(9). Each curve starts at the seed the tracer
      would start it from and runs the tracer's way (along the null vector
      there), so order, starting point, direction and windings are the tracer's.
      Its ``trace`` is the inverse-kinematics polyline, with chords of at most
      :data:`CLOSED_FORM_CHORD` and the extremum configurations of every joint
      (eqs. 8–9) among its vertices; those are its ``turning_points``, all of
      them (the tracer's may miss the one it started from).

    ``"auto"`` (the default) takes the closed form where it applies, some
    hundred times faster than the tracer; the tracer stays as its reference.
    For other arms (the 4R pose arm) ``"auto"`` and ``"trace"`` are ``"numeric"``.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy, ``n = m + 1``: 3 joints and the
        position task, or 4 joints and the pose task.
    x : array_like, shape (m,)
        The target: a position ``(x, y)``, or a pose ``(x, y, φ)`` (``φ`` in radians).
    n_points : int, optional
        Configurations returned per manifold, evenly spaced by arc length.
    step : float, optional
        Tracer step in joint space (radians); halved where the curve turns sharply.
    n_random_seeds : int, optional
        Extra random seeds (the only seeds for arms other than the 3R arm).
    rng : numpy.random.Generator, optional
        Source of the random seeds (default: a fixed seed, so results repeat).
    max_length : float, optional
        A curve longer than this is an error (it did not close).
    method : {"auto", "closed_form", "trace", "numeric"}, optional
        How to find the manifolds (see above); ``step``, ``n_random_seeds``,
        ``rng`` and ``max_length`` concern the tracer only.

    Returns
    -------
    SelfMotion

    Raises
    ------
    UnreachableTargetError
        If ``x`` is out of reach.
    SingularConfigurationError
        If a manifold of ``x`` passes through a singular configuration (``|x|``
        is a critical radius, see :func:`~fttools.model.ik3r.critical_radii`).
    UnsupportedArmError
        If the arm has not one degree of redundancy, or ``method="closed_form"`` for
        an arm other than the planar 3R positioner.
    ValueError
        If ``method`` is none of the above.

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §III and Fig. 1; Lewis & Maciejewski [12].

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.manifolds import self_motion_manifolds
    >>> arm = PlanarArm()
    >>> len(self_motion_manifolds(arm, paper.XD)), len(self_motion_manifolds(arm, paper.FIG1_XD))
    (1, 2)
    >>> traced = self_motion_manifolds(arm, paper.FIG1_XD, method="trace")
    >>> [m.winding.tolist() for m in traced]
    [[1, 0, 0], [-1, 0, 0]]
    >>> [m.winding.tolist() for m in self_motion_manifolds(arm, paper.FIG1_XD)]
    [[1, 0, 0], [-1, 0, 0]]
    >>> pose = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")  # x, y and the orientation φ
    >>> len(self_motion_manifolds(pose, [1.2, 0.9, 0.5]))
    2
    """
    method = as_choice(method, "method", MANIFOLD_METHODS)
    x = check_self_motion_target(arm, x)
    n_points = as_int(n_points, "n_points", minimum=3)
    if not step > 0:
        raise ValueError(f"step must be positive, got {step!r}")
    if method == "auto":
        method = "closed_form" if CLOSED_FORM_3R in arm.capabilities else "trace"
    elif method == "closed_form":
        arm.require(CLOSED_FORM_3R, "the self-motion manifolds in closed form")
    find = _FINDERS[method]
    return find(
        arm, x, n_points, step=step, n_random_seeds=n_random_seeds, rng=rng, max_length=max_length
    )
