"""Stationary manifolds of a failed joint: seeds, tracing, branches (paper §IV-C, Fig. 3).

With joint ``i`` failed at an angle that is now free, the erroneous rest
configurations satisfy two equations in the ``n = 3`` joint angles of the 3R
arm, (14) and (16) for ``W = I``:

``c₁(q) = (x_d − f(q))ᵀ pᵢ(q) = 0`` and ``c₂(q) = n_J(i)(q) = 0``

(``pᵢ`` the vector from joint ``i`` to the end effector, ``n_J`` the raw minors
null vector, smooth in ``q``), so they form curves — *stationary manifolds* —
in joint space. They are traced as the paper describes: start at a seed,
move along the null space of ``M = [∇c₁; ∇c₂]`` (the cross product of the two
gradients) and correct back onto ``c = 0`` by Newton steps with ``M⁺``.

* **Seeds.** The failed arm's singularity ``n_J(i) = 0`` is, for the 3R arm,
  two surfaces (three points of the arm collinear with the end effector, in two
  ways); on them the closed-form rest configurations of
  :func:`~fttools.theory.stationary.rest_configurations` at a grid of failure angles
  give seeds on every curve that crosses the grid. A trace absorbs the seeds
  it passes, the next unabsorbed seed starts a new one.
* **Branches.** Where the rank of ``M`` drops (the gradients become parallel)
  the curve branches; the trace stops there, the branch point is recorded and
  every branch leaving it is found on a small circle around it and traced.
* **Ends.** A curve closes on the torus (angles wrap), ends at a branch
  point, or runs into one of the target's own solutions (``x = x_d``), where
  the configurations stop being erroneous; the trace stops there.

Curves are returned as evenly spaced point sequences with continuous angles.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from fttools.model.arm import CLOSED_FORM_3R, PlanarArm, cross3
from fttools.model.checked import target_position
from fttools.model.field import SINGULAR_RCOND
from fttools.model.inverse import gram_inverse
from fttools.model.spatial import arm_from_dict
from fttools.theory.boxes import extremum_configurations
from fttools.theory.manifolds import CRITICAL_MARGIN
from fttools.theory.stationary import rest_configurations
from fttools.theory.tracing import resample_polyline
from fttools.util.circle import wrap
from fttools.util.containers import SequenceOf
from fttools.util.store import array_from_json
from fttools.util.validation import as_batch, joint_indices

__all__ = [
    "StationaryManifold",
    "StationaryManifolds",
    "condition_gradients",
    "conditions",
    "project_to_stationary",
    "require_off_base",
    "stationary_manifolds",
]


def conditions(arm: PlanarArm, q, xd, joint: int) -> np.ndarray:
    """``[c₁, c₂]`` of eqs. (14) and (16) with the raw null vector, shape ``(..., 2)``."""
    (i,) = joint_indices(joint, arm.n)
    q = as_batch(q, arm.n, "q")
    xd = target_position(arm, xd)
    pts = arm.joint_positions(q)
    x = pts[..., -1, :]
    c1 = np.sum((xd - x) * (x - pts[..., i, :]), axis=-1)
    c2 = arm.null_vector(q, normalize=False)[..., i]
    return np.stack([c1, c2], axis=-1)


def condition_gradients(arm: PlanarArm, q, xd, joint: int) -> np.ndarray:
    """Analytic ``M = ∂[c₁, c₂]/∂q``, shape ``(..., 2, n)``.

    ``∂c₁/∂q_k = −j_kᵀ pᵢ + eᵀ(j_k − ∂Pᵢ/∂q_k)`` with ``∂Pᵢ/∂q_k = ẑ × (Pᵢ − P_k)``
    for ``k < i`` (joint ``i``'s position ``Pᵢ`` moves only with earlier joints);
    ``∂n/∂q_k = (∂r₀/∂q_k) × r₁ + r₀ × (∂r₁/∂q_k)`` for the rows ``r₀, r₁`` of ``J``.
    """
    (i,) = joint_indices(joint, arm.n)
    q = as_batch(q, arm.n, "q")
    xd = target_position(arm, xd)
    pts = arm.joint_positions(q)
    x = pts[..., -1, :]
    e = xd - x
    p_i = x - pts[..., i, :]
    J = arm.jacob(q)
    H = arm.jacob_derivative(q)
    dP = np.zeros((*q.shape[:-1], 2, arm.n))
    for k in range(i):
        lever = pts[..., i, :] - pts[..., k, :]
        dP[..., 0, k] = -lever[..., 1]
        dP[..., 1, k] = lever[..., 0]
    g1 = -np.einsum("...ak,...a->...k", J, p_i) + np.einsum("...a,...ak->...k", e, J - dP)
    r0, r1 = J[..., 0, :], J[..., 1, :]
    a, b = (i + 1) % 3, (i + 2) % 3  # component i of a cross product uses these

    def cross_i(u, v):
        return u[..., a] * v[..., b] - u[..., b] * v[..., a]

    g2 = np.stack(
        [cross_i(H[..., 0, :, k], r1) + cross_i(r0, H[..., 1, :, k]) for k in range(arm.n)],
        axis=-1,
    )
    return np.stack([g1, g2], axis=-2)


def project_to_stationary(arm: PlanarArm, q, xd, joint: int, iters: int = 8, tol: float = 1e-14):
    """Newton's method onto the stationary conditions ``c = 0`` (eqs. 14, 16) of ``joint``.

    Least-squares steps through the gradients of :func:`condition_gradients`
    (the failed joint's angle is free), at most ``iters``, stopping once
    ``max |c| <= tol``. ``q`` of shape ``(..., n)``; returns the projected
    configurations.
    """
    for _ in range(iters):
        c = conditions(arm, q, xd, joint)
        if np.max(np.abs(c), initial=0.0) <= tol:
            break  # Newton has converged: further steps only add round-off
        M = condition_gradients(arm, q, xd, joint)
        q = q - (np.linalg.pinv(M, rcond=1e-12) @ c[..., None])[..., 0]
    return q


def require_off_base(arm: PlanarArm, xd) -> np.ndarray:
    """``x_d`` as an array, or a ``ValueError`` if it is (within ``CRITICAL_MARGIN``) at the base.

    At the base the target constrains no direction of joint 1: the traces of
    (14) and (16) wander without closing, and neither the traced manifolds nor
    the scan of :mod:`fttools.theory.sink_scan` is validated there. For a batch
    ``(..., m)`` of targets, the message names the first at the base.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.theory.stationary_manifolds import require_off_base
    >>> require_off_base(PlanarArm(), [[1.5, 1.5], [0.0, 0.0]])
    Traceback (most recent call last):
    ...
    ValueError: x_d = [0.0, 0.0] is at the base of the arm, where the stationary manifolds are \
degenerate; choose a target away from the base
    """
    xd = target_position(arm, xd)
    if arm.m != 2:
        # A pose fixes the orientation: turning joint 1 turns it, so nothing is left free.
        return xd
    at_base = np.linalg.norm(xd, axis=-1) < CRITICAL_MARGIN * arm.reach
    if np.any(at_base):
        first = xd[np.unravel_index(np.argmax(at_base), at_base.shape)] if xd.ndim > 1 else xd
        raise ValueError(
            f"x_d = {first.tolist()} is at the base of the arm, where the stationary manifolds "
            "are degenerate; choose a target away from the base"
        )
    return xd


def _tangent(arm, q, xd, joint):
    M = condition_gradients(arm, q, xd, joint)
    t = cross3(M[..., 0, :], M[..., 1, :])
    norms = np.linalg.norm(M, axis=-1)
    # sin of the angle between the two gradients: 0 where the rank of M drops.
    rank_measure = np.linalg.norm(t, axis=-1) / np.maximum(np.prod(norms, axis=-1), 1e-300)
    return t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-300), rank_measure


@dataclass(frozen=True, eq=False)
class StationaryManifold:
    """One traced curve of erroneous stationary configurations.

    Attributes
    ----------
    joint : int
        The failed joint, numbered from 1.
    q : numpy.ndarray, shape (k, 3)
        Evenly spaced configurations (continuous angles).
    closed : bool
        True if the curve closes on itself (then ``q[-1]`` is followed by ``q[0]``).
    ends : tuple of str
        For an open curve, what stops it at each end: ``"target"`` (a solution
        at ``x_d``), ``"branch"`` (a branch point) or ``"length"``.
    trace : numpy.ndarray
        The raw traced polyline.
    """

    joint: int
    q: np.ndarray
    closed: bool
    ends: tuple[str, ...]
    trace: np.ndarray = field(repr=False)
    winding: np.ndarray = field(repr=False, default=None)

    @property
    def closing(self):
        """For a closed curve, the continuous-angle point that follows the last one."""
        return self.trace[0] + 2 * np.pi * self.winding if self.closed else None

    @property
    def length(self) -> float:
        return resample_polyline(self.trace, 2, closing=self.closing)[1]

    def to_dict(self) -> dict:
        """JSON-ready, radians; :meth:`from_dict` inverts it."""
        return {
            "joint": self.joint,
            "q": self.q.tolist(),
            "closed": bool(self.closed),
            "ends": list(self.ends),
            "trace": self.trace.tolist(),
            "winding": None if self.winding is None else self.winding.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> StationaryManifold:
        """The curve of :meth:`to_dict`."""
        winding = data["winding"]
        return cls(
            joint=int(data["joint"]),
            q=array_from_json(data["q"], shape=(-1, 3)),
            closed=bool(data["closed"]),
            ends=tuple(data["ends"]),
            trace=array_from_json(data["trace"], shape=(-1, 3)),
            winding=None if winding is None else array_from_json(winding, int),
        )


@dataclass(frozen=True, eq=False)
class StationaryManifolds(SequenceOf):
    """All stationary manifolds of one failed joint for a target ``x_d``."""

    arm: PlanarArm
    xd: np.ndarray
    joint: int
    manifolds: tuple[StationaryManifold, ...]
    seeds: np.ndarray = field(repr=False)
    branch_points: np.ndarray = field(repr=False)
    #: Curves of (14)–(16) lying wholly on singular configurations of ``J``
    #: (where the end effector sits on the failed joint's lever arm and ``J``
    #: loses rank): not rest configurations, since the control law is undefined.
    singular_curves: tuple[StationaryManifold, ...] = field(repr=False, default=())

    _sequence_field = "manifolds"

    def to_dict(self) -> dict:
        """JSON-ready, radians; :meth:`from_dict` inverts it."""
        return {
            "arm": self.arm.to_dict(),
            "xd": self.xd.tolist(),
            "joint": self.joint,
            "manifolds": [m.to_dict() for m in self.manifolds],
            "seeds": self.seeds.tolist(),
            "branch_points": self.branch_points.tolist(),
            "singular_curves": [m.to_dict() for m in self.singular_curves],
        }

    @classmethod
    def from_dict(cls, data: dict) -> StationaryManifolds:
        """The manifolds of :meth:`to_dict`."""
        arm = arm_from_dict(data["arm"])
        return cls(
            arm=arm,
            xd=array_from_json(data["xd"]),
            joint=int(data["joint"]),
            manifolds=tuple(StationaryManifold.from_dict(m) for m in data["manifolds"]),
            seeds=array_from_json(data["seeds"], shape=(-1, arm.n)),
            branch_points=array_from_json(data["branch_points"], shape=(-1, arm.n)),
            singular_curves=tuple(StationaryManifold.from_dict(m) for m in data["singular_curves"]),
        )


def _trace_one_way(arm, xd, joint, start, direction, *, step, max_length, target_tol):
    """Trace from ``start`` along ``direction`` until closure, a target solution or a branch."""
    q = start.copy()
    d_prev = direction
    poly = [q.copy()]
    length, h = 0.0, step
    while True:
        t, rank = _tangent(arm, q, xd, joint)
        if rank < 1e-6:
            return np.array(poly), "branch"
        t = t if t @ d_prev >= 0 else -t
        q_mid = q + 0.5 * h * t
        t_mid, _ = _tangent(arm, q_mid, xd, joint)
        t_mid = t_mid if t_mid @ t >= 0 else -t_mid
        q_new = project_to_stationary(arm, q + h * t_mid, xd, joint, iters=3)
        t_new, _ = _tangent(arm, q_new, xd, joint)
        t_new = t_new if t_new @ t >= 0 else -t_new
        if np.arccos(np.clip(t_new @ t, -1, 1)) > 0.15 and h > 1e-6:
            h *= 0.5
            continue
        length += float(np.linalg.norm(q_new - q))
        q, d_prev, h = q_new, t_new, min(step, 1.5 * h)
        poly.append(q.copy())
        if arm.task_distance(xd, q) < target_tol:
            return np.array(poly), "target"
        if length > 3 * step and np.linalg.norm(wrap(q - start)) < 1.01 * step:
            return np.array(poly), "closed"
        if length > max_length:
            return np.array(poly), "length"


def _split_at_targets(poly, closed, ends, winding, targets, step):
    """Cut a traced curve where it passes through a solution at ``x_d`` (not erroneous there).

    Yields ``(polyline, closed, ends, winding)`` for each piece; the cut points
    are the exact solutions, in the curve's continuous angles.
    """
    cuts = {}
    for t in targets:
        d = np.linalg.norm(wrap(poly - t), axis=-1)
        k = int(np.argmin(d))
        if d[k] < 2 * step:
            cuts[k] = poly[k] + wrap(t - poly[k])
    if not cuts:
        yield poly, closed, ends, winding
        return
    idx = sorted(cuts)
    if closed:
        # Unroll the loop so that it starts and ends at the first cut.
        first = idx[0]
        shifted = poly[: first + 1] + 2 * np.pi * winding
        loop = np.vstack([poly[first:], shifted])
        loop[0] = cuts[first]
        loop[-1] = cuts[first] + 2 * np.pi * winding
        positions = [k - first for k in idx[1:]]
        points = [cuts[k] for k in idx[1:]]
        bounds = [0, *positions, len(loop) - 1]
        for p, pt in zip(positions, points, strict=True):
            loop[p] = pt
        for a, b in itertools.pairwise(bounds):
            if b - a >= 2:
                yield loop[a : b + 1], False, ("target", "target"), np.zeros(3, dtype=int)
        return
    bounds = [0, *idx, len(poly) - 1]
    kinds = [ends[0], *(["target"] * len(idx)), ends[1]]
    out = poly.copy()
    for k in idx:
        out[k] = cuts[k]
    for j, (a, b) in enumerate(itertools.pairwise(bounds)):
        if b - a >= 2:
            yield out[a : b + 1], False, (kinds[j], kinds[j + 1]), np.zeros(3, dtype=int)


def _branch_seeds(arm, xd, joint, q_b, radius=2e-3, samples=720):
    """Points of the stationary set on a small circle around a branch point."""
    M = condition_gradients(arm, q_b, xd, joint)
    n2 = M[1] / np.linalg.norm(M[1])
    basis = np.linalg.svd(np.eye(3) - np.outer(n2, n2))[0][:, :2]
    phi = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    ring = q_b + radius * (np.cos(phi)[:, None] * basis[:, 0] + np.sin(phi)[:, None] * basis[:, 1])
    for _ in range(6):  # onto c2 = 0 along its gradient
        c2 = conditions(arm, ring, xd, joint)[:, 1]
        g2 = condition_gradients(arm, ring, xd, joint)[:, 1]
        ring = ring - (c2 / np.sum(g2 * g2, axis=-1))[:, None] * g2
    c1 = conditions(arm, ring, xd, joint)[:, 0]
    k = np.flatnonzero(np.sign(c1) != np.sign(np.roll(c1, -1)))
    return project_to_stationary(arm, ring[k], xd, joint)


def _singular_surfaces(arm: PlanarArm, i: int, a: np.ndarray, b: np.ndarray):
    """The two surfaces ``n_J(i) = 0`` of the 3R arm, parametrised by two angles (a, b).

    joint 1: ``q₃ ∈ {0, π}`` (joints 2, 3 and the end effector collinear);
    joint 2: ``q₃ = β(q₂) − q₂ (+π)``, ``β = arg(l₁ + l₂e^{iq₂})`` (base, joint 3, end effector);
    joint 3: ``q₂ = −γ(q₃) (+π)``, ``γ = arg(l₂ + l₃e^{iq₃})`` (base, joint 2, end effector).
    Returns configurations of shape ``(2, *a.shape, 3)`` and a validity mask.
    """
    l1, l2, l3 = arm.links
    out, valid = [], []
    for flip in (0.0, np.pi):
        if i == 0:
            q = np.stack([a, b, np.full_like(a, flip)], axis=-1)
            ok = np.ones(a.shape, dtype=bool)
        elif i == 1:
            w = (l1 + l2 * np.cos(b)) + 1j * (l2 * np.sin(b))
            q = np.stack([a, b, np.angle(w) - b + flip], axis=-1)
            ok = np.abs(w) > 1e-9
        else:
            v = (l2 + l3 * np.cos(b)) + 1j * (l3 * np.sin(b))
            q = np.stack([a, -np.angle(v) + flip, b], axis=-1)
            ok = np.abs(v) > 1e-9
        out.append(q)
        valid.append(ok)
    return np.stack(out), np.stack(valid)


def _surface_seeds(arm, xd, joint, grid):
    """Zeros of c₁ on the singular surfaces, from sign changes on a grid of their parameters."""
    (i,) = joint_indices(joint, arm.n)
    axis = np.linspace(-np.pi, np.pi, grid, endpoint=False)
    A, B = np.meshgrid(axis, axis, indexing="ij")
    q, ok = _singular_surfaces(arm, i, A, B)
    c1 = conditions(arm, q, xd, joint)[..., 0]
    seeds = []
    for ax in (1, 2):
        c_next = np.roll(c1, -1, axis=ax)
        q_next = np.roll(q, -1, axis=ax)
        ok_pair = ok & np.roll(ok, -1, axis=ax)
        cross = ok_pair & (np.sign(c1) != np.sign(c_next))
        t = c1[cross] / (c1[cross] - c_next[cross])
        delta = wrap(q_next[cross] - q[cross])
        seeds.append(q[cross] + t[:, None] * delta)
    seeds = np.vstack(seeds)
    if len(seeds) == 0:
        return seeds.reshape(0, 3)
    seeds = project_to_stationary(arm, seeds, xd, joint)
    good = np.max(np.abs(conditions(arm, seeds, xd, joint)), axis=-1) < 1e-10
    return wrap(seeds[good])


def stationary_manifolds(
    arm: PlanarArm,
    xd,
    joint: int,
    *,
    n_angles: int = 72,
    grid: int = 96,
    step: float = 0.01,
    n_points: int = 400,
    max_length: float = 200.0,
) -> StationaryManifolds:
    """Trace every stationary manifold of a failed joint of the planar 3R arm (§IV-C).

    Parameters
    ----------
    arm : PlanarArm
        A planar 3R arm (position task).
    xd : array_like, shape (2,)
        The target.
    joint : int
        The failed joint, numbered from 1; its angle is free along the curves.
    n_angles : int, optional
        Failure angles at which closed-form rest configurations seed the traces.
    grid : int, optional
        Resolution of the scan of the two singular surfaces ``n_J(i) = 0`` for
        zeros of (14), the other source of seeds (it also finds the curves that
        lie at a single failure angle, where the closed form in a slice is degenerate).
    step : float, optional
        Tracer step in joint space (radians).
    n_points : int, optional
        Points per returned curve, evenly spaced by arc length.
    max_length : float, optional
        A trace longer than this stops (reported as an ``"length"`` end).

    Returns
    -------
    StationaryManifolds

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §IV-C and Fig. 3; Lewis & Maciejewski [12].

    Examples
    --------
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.stationary_manifolds import stationary_manifolds
    >>> curves = stationary_manifolds(PlanarArm(), paper.XD, joint=1)
    >>> len(curves) > 0
    True
    """
    # The tracer's plane geometry (a 2-D free joint space, cross products in 3-D) is the
    # 3R arm's; other arms have the numeric sink scan (scan_sink_range_numeric).
    arm.require(CLOSED_FORM_3R, "the stationary manifolds (Fig. 3; for the sink range of any "
                "arm of the class: scan_sink_range_numeric)")  # fmt: skip
    (i,) = joint_indices(joint, arm.n)
    xd = require_off_base(arm, xd)
    seeds = []
    for theta in np.linspace(-np.pi, np.pi, int(n_angles), endpoint=False) + np.pi / n_angles:
        try:
            points = rest_configurations(arm, xd, joint, theta)
        except ValueError as exc:
            if "degenerate" in str(exc):
                continue
            raise
        seeds += [p.q for p in points if not p.at_target]
    seeds = np.vstack([np.array(seeds).reshape(-1, 3), _surface_seeds(arm, xd, joint, grid)])
    # Seeds at the target's own solutions are not erroneous stationary points.
    seeds = seeds[arm.task_distance(xd, seeds) > 1e-4 * arm.reach]
    target_tol = 1e-6 * arm.reach
    # Where a stationary curve meets one of the target's own solutions it has n_J(i) = 0
    # there: those are the joint's extremum configurations on the self-motion manifolds.
    targets = extremum_configurations(arm, xd, joint)
    remaining = np.ones(len(seeds), dtype=bool)
    pending = []  # (start point, preferred direction or None)
    manifolds, branch_points, traced = [], [], []

    def absorb(poly):
        if len(seeds):
            d = np.array([np.min(np.linalg.norm(wrap(poly - s), axis=-1)) for s in seeds])
            remaining[d < 2 * step] = False

    while True:
        if pending:
            start, direction = pending.pop()
            if (
                traced
                and min(np.min(np.linalg.norm(wrap(t - start), axis=-1)) for t in traced) < step
            ):
                continue
        elif np.any(remaining):
            k = int(np.flatnonzero(remaining)[0])
            remaining[k] = False
            start, direction = seeds[k], None
        else:
            break
        t0, rank0 = _tangent(arm, start, xd, joint)
        if rank0 < 1e-6:
            continue
        if direction is not None and t0 @ direction < 0:
            t0 = -t0
        fwd, end_f = _trace_one_way(arm, xd, joint, start, t0, step=step, max_length=max_length,
                                    target_tol=target_tol)  # fmt: skip
        if end_f == "closed":
            poly, closed, ends = fwd, True, ()
        else:
            back, end_b = _trace_one_way(arm, xd, joint, start, -t0, step=step,
                                         max_length=max_length, target_tol=target_tol)  # fmt: skip
            poly, closed, ends = np.vstack([back[::-1], fwd[1:]]), False, (end_b, end_f)
            for end, tip in ((end_b, back[-1]), (end_f, fwd[-1])):
                if end == "branch":
                    branch_points.append(tip)
                    for s in _branch_seeds(arm, xd, joint, tip):
                        pending.append((s, s - tip))
        traced.append(poly)
        absorb(poly)
        winding = np.round(((poly[-1] - poly[0]) + wrap(poly[0] - poly[-1])) / (2 * np.pi))
        winding = winding.astype(int) if closed else np.zeros(3, dtype=int)
        for piece, piece_closed, piece_ends, piece_winding in _split_at_targets(
            poly, closed, ends, winding, targets, step
        ):
            closing = piece[0] + 2 * np.pi * piece_winding if piece_closed else None
            q, _ = resample_polyline(piece, n_points, closing=closing)
            q = project_to_stationary(arm, q, xd, joint)
            manifolds.append(
                StationaryManifold(
                    joint=i + 1,
                    q=q,
                    closed=piece_closed,
                    ends=piece_ends,
                    trace=piece,
                    winding=piece_winding,
                )
            )
    regular = tuple(
        m for m in manifolds if np.any(gram_inverse(arm.jacob(m.q), None)[1] >= SINGULAR_RCOND)
    )
    singular = tuple(m for m in manifolds if all(m is not r for r in regular))
    return StationaryManifolds(
        arm=arm,
        xd=xd,
        joint=i + 1,
        manifolds=regular,
        seeds=seeds,
        branch_points=np.array(branch_points).reshape(-1, 3),
        singular_curves=singular,
    )
