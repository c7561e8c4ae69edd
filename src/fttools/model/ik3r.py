"""Closed-form inverse kinematics of the planar 3R arm (paper §III, eqs. 8–9).

With ``q₁`` given, links 2 and 3 of a planar 3R arm are a 2-link arm reaching
``x`` from the end of link 1, solved in closed form (:func:`two_link_ik`) in two
ways, elbow up and down: :func:`inverse_kinematics_3r` for one target,
:func:`ik_3r_branches` for many. The extremum equations (8)–(9) of the
self-motion manifolds have closed-form solutions too, where two links are
collinear with the end effector (:func:`extrema_3r`; joint 1 batched in
:func:`q1_extremum_angles_many`); between consecutive joint-1 extrema lie the
arcs of ``q₁`` from which links 2 and 3 reach ``x`` (:func:`feasible_arcs`).
:func:`critical_radii` gives the distances at which any planar arm's links are
all collinear, where a self-motion manifold meets a singularity.

These are properties of the arm model; the manifolds themselves are built in
:mod:`fttools.theory.manifolds` and sampled in :mod:`fttools.theory.sampling`.
Angles are radians.
"""

from __future__ import annotations

import itertools

import numpy as np

from fttools.model.arm import CLOSED_FORM_3R, PlanarArm
from fttools.util.circle import unique_on_torus, wrap

__all__ = [
    "critical_radii",
    "extrema_3r",
    "feasible_arcs",
    "ik_3r_branches",
    "inverse_kinematics_3r",
    "q1_extremum_angles_many",
    "two_link_ik",
]

#: Joint-1 extrema of a 3R target: links 2 and 3 collinear (``q₃ ∈ {0, π}``),
#: two solutions each (eqs. 8–9).
_MAX_Q1_EXTREMA = 4
#: Joint-1 extremum angles are compared rounded to this many decimals, so that
#: round-off cannot split one end of an arc into two.
EXTREMUM_DECIMALS = 13
#: As in :func:`extrema_3r`: a folded pair of links shorter than this has no
#: extremum; candidates farther than this (relative to the reach) from ``x`` are
#: dropped; candidates closer than this on the torus are one configuration.
_FOLDED_LINK = 1e-12
_EXTREMUM_RESIDUAL = 1e-9
_SAME_CONFIGURATION = 1e-9
#: A batched decision this close (relative) to its threshold is taken again with
#: the single-target arithmetic (the norm of one vector is a BLAS dot, which may
#: fuse multiply-adds), so batching never changes a borderline outcome.
RECHECK_MARGIN = 1e-9
_TWO_PI = 2.0 * np.pi


def critical_radii(arm: PlanarArm) -> np.ndarray:
    """Distances from the base at which a self-motion manifold contains a singularity.

    A planar arm's Jacobian is singular exactly when all links are collinear,
    where the end effector lies at a distance ``|±l₁ ± … ± lₙ|`` from the base.
    Targets at these radii have manifolds that touch or pinch; elsewhere the
    manifolds are smooth closed curves.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.model.ik3r import critical_radii
    >>> critical_radii(PlanarArm())
    array([1., 3.])
    """
    if arm.task != "position":
        raise ValueError("critical radii are defined for the position task")
    signs = np.array(list(itertools.product([1.0, -1.0], repeat=arm.n - 1)))
    sums = np.abs(arm.links[0] + signs @ arm.links[1:])
    return np.unique(np.round(sums, 12))


def two_link_ik(a: float, b: float, target: np.ndarray):
    """Both solutions of a 2-link planar arm (lengths a, b) reaching ``target``, closed form.

    Returns absolute angle of the first link, relative angle of the second,
    each of shape ``(2, ...)``, and a validity mask of the same shape.
    """
    target = np.asarray(target, dtype=np.float64)
    r2 = np.sum(target * target, axis=-1)
    c = (r2 - a * a - b * b) / (2 * a * b)
    valid = np.abs(c) <= 1.0 + 1e-12
    c = np.clip(c, -1.0, 1.0)
    s = np.sqrt(1.0 - c * c)
    sols_1, sols_2 = [], []
    for sign in (1.0, -1.0):
        t2 = np.arctan2(sign * s, c)
        t1 = np.arctan2(target[..., 1], target[..., 0]) - np.arctan2(b * sign * s, a + b * c)
        sols_1.append(t1)
        sols_2.append(t2)
    return np.stack(sols_1), np.stack(sols_2), np.stack([valid, valid])


def inverse_kinematics_3r(arm: PlanarArm, x, q1) -> tuple[np.ndarray, np.ndarray]:
    """All configurations of a planar 3R arm with joint 1 at ``q1`` that reach ``x``.

    With ``q₁`` given, links 2 and 3 form a 2-link arm reaching ``x`` from the
    end of link 1: at most two solutions ("elbow up/down") per ``q₁``. This is
    the independent check of the tracer.

    Parameters
    ----------
    x : array_like, shape (2,)
    q1 : array_like, shape (k,)

    Returns
    -------
    q : numpy.ndarray, shape (2, k, 3)
    valid : numpy.ndarray of bool, shape (2, k)

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.model.ik3r import inverse_kinematics_3r
    >>> arm = PlanarArm()
    >>> q, ok = inverse_kinematics_3r(arm, paper.XD, np.array([0.2]))
    >>> bool(ok.all()), bool(np.allclose(arm.fkine(q[ok]), paper.XD))
    (True, True)
    """
    arm.require(CLOSED_FORM_3R, "inverse_kinematics_3r")
    x = np.asarray(x, dtype=np.float64)
    q1 = np.atleast_1d(np.asarray(q1, dtype=np.float64))
    l1, l2, l3 = arm.links
    elbow = l1 * np.stack([np.cos(q1), np.sin(q1)], axis=-1)
    t1, t2, valid = two_link_ik(l2, l3, x - elbow)
    q1b = np.broadcast_to(q1, t1.shape)
    q = np.stack([q1b, t1 - q1b, t2], axis=-1)
    return q, valid


def extrema_3r(arm: PlanarArm, x: np.ndarray, joint_index: int) -> np.ndarray:
    """Closed-form solutions of eqs. (8)–(9) for joint ``joint_index + 1`` of a planar 3R arm.

    ``n_J(i) = 0`` says that the two Jacobian columns other than ``jᵢ`` are
    parallel, i.e. three points of the arm are collinear with the end effector:
    joint 1 — joints 2, 3 and the end effector (``q₃ ∈ {0, π}``);
    joint 2 — the base, joint 3 and the end effector;
    joint 3 — the base, joint 2 and the end effector.
    """
    l1, l2, l3 = arm.links
    phi_x = np.arctan2(x[1], x[0])
    candidates = []
    if joint_index == 0:
        for q3 in (0.0, np.pi):
            L = l2 + l3 * np.cos(q3)
            if abs(L) < 1e-12:
                continue
            t1, t2, ok = two_link_ik(l1, abs(L), x)
            flip = np.pi if L < 0 else 0.0
            for k in range(2):
                if ok[k]:
                    candidates.append([t1[k], t2[k] - flip, q3])
    elif joint_index == 1:
        for phi3 in (phi_x, phi_x + np.pi):
            wrist = x - l3 * np.array([np.cos(phi3), np.sin(phi3)])
            t1, t2, ok = two_link_ik(l1, l2, wrist)
            for k in range(2):
                if ok[k]:
                    candidates.append([t1[k], t2[k], phi3 - t1[k] - t2[k]])
    else:
        for phi1 in (phi_x, phi_x + np.pi):
            elbow = l1 * np.array([np.cos(phi1), np.sin(phi1)])
            t1, t2, ok = two_link_ik(l2, l3, x - elbow)
            for k in range(2):
                if ok[k]:
                    candidates.append([phi1, t1[k] - phi1, t2[k]])
    if not candidates:
        return np.zeros((0, 3))
    q = wrap(np.array(candidates))
    q = q[np.linalg.norm(arm.fkine(q) - x, axis=-1) <= 1e-9 * arm.reach]
    return unique_on_torus(q)


def q1_extremum_angles_many(arm: PlanarArm, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct angles of joint 1 at its extrema, for many targets of a planar 3R arm.

    :func:`extrema_3r` for joint 1, batched: at ``n_J(1) = 0`` links 2 and 3
    are collinear and act as one link of length ``|l₂ ± l₃|``.

    Parameters
    ----------
    x : numpy.ndarray, shape (N, 2)

    Returns
    -------
    ends : numpy.ndarray, shape (N, 4)
        Per target, the distinct values of ``wrap(q₁)`` at the extrema, rounded to
        ``EXTREMUM_DECIMALS`` decimals, sorted and padded with ``inf``.
    count : numpy.ndarray of int, shape (N,)
        How many of them each target has.
    """
    l1, l2, l3 = arm.links
    n = len(x)
    candidates, valid = [], []
    for q3 in (0.0, np.pi):
        folded = l2 + l3 * np.cos(q3)
        if abs(folded) < _FOLDED_LINK:
            continue
        t1, t2, ok = two_link_ik(l1, abs(folded), x)
        flip = np.pi if folded < 0 else 0.0
        for k in range(2):
            candidates.append(np.stack([t1[k], t2[k] - flip, np.full(n, q3)], axis=-1))
            valid.append(ok[k])
    ends = np.full((n, _MAX_Q1_EXTREMA), np.inf)
    if not candidates:
        return ends, np.zeros(n, dtype=np.intp)
    q = wrap(np.stack(candidates, axis=1))
    keep = np.stack(valid, axis=1)
    keep &= np.linalg.norm(arm.fkine(q) - x[:, None, :], axis=-1) <= _EXTREMUM_RESIDUAL * arm.reach
    # unique_on_torus: a candidate stays unless it repeats an earlier one that stayed.
    for i in range(1, q.shape[1]):
        distance = np.linalg.norm(wrap(q[:, i : i + 1] - q[:, :i]), axis=-1)
        keep[:, i] &= np.all((distance > _SAME_CONFIGURATION) | ~keep[:, :i], axis=-1)
    angles = np.where(keep, np.round(wrap(q[..., 0]), EXTREMUM_DECIMALS), np.inf)
    angles = np.sort(angles, axis=-1)
    # np.unique: equal rounded angles are one end (the mask is taken before the writes).
    angles[:, 1:][angles[:, 1:] == angles[:, :-1]] = np.inf
    ends[:, : angles.shape[1]] = np.sort(angles, axis=-1)
    return ends, np.count_nonzero(np.isfinite(ends), axis=-1)


def ik_3r_branches(arm: PlanarArm, x: np.ndarray, q1, cos_q1, sin_q1):
    """Joints 2 and 3 of both branches of :func:`inverse_kinematics_3r`, for many targets.

    The arithmetic of :func:`two_link_ik`, term by term (the same bits), on one
    array per coordinate and joint: no stacking, no reductions over short axes.

    Parameters
    ----------
    x : numpy.ndarray, shape (B, 2)
    q1, cos_q1, sin_q1 : numpy.ndarray, shape (B, k) or (k,)
        Joint 1 and its cosine and sine (given, so that a shared ``q₁`` costs one of each).

    Returns
    -------
    list of two tuples ``(q2, q3)`` of arrays of shape (B, k)
        Elbow up and elbow down (the branches 0 and 1 of :func:`inverse_kinematics_3r`).
    """
    l1, a, b = arm.links
    tx = x[:, :1] - l1 * cos_q1
    ty = x[:, 1:] - l1 * sin_q1
    c = (tx * tx + ty * ty - a * a - b * b) / (2 * a * b)
    c = np.clip(c, -1.0, 1.0)
    s = np.sqrt(1.0 - c * c)
    direction = np.arctan2(ty, tx)
    along = a + b * c
    branches = []
    for sign in (1.0, -1.0):
        t1 = direction - np.arctan2(b * sign * s, along)
        branches.append((t1 - q1, np.arctan2(sign * s, c)))
    return branches


def feasible_arcs(arm: PlanarArm, x: np.ndarray, ends: np.ndarray, count: np.ndarray):
    """The arcs of feasible ``q₁`` between consecutive joint-1 extremum angles.

    Returns
    -------
    target, slot : numpy.ndarray of int, shape (A,)
        The target of each arc and its number among the target's arcs (from its
        smallest end angle on).
    start, span : numpy.ndarray, shape (A,)
        The arc ``[start, start + span]`` of ``q₁``.

    Arcs whose midpoint links 2 and 3 cannot reach ``x`` from are left out (an
    infeasible arc between two feasible ones).
    """
    l1, l2, l3 = arm.links
    target, slot = np.nonzero(np.arange(_MAX_Q1_EXTREMA) < count[:, None])
    m = count[target]
    start = ends[target, slot]
    stop = ends[target, (slot + 1) % m]
    # A single extremum angle: the arc runs all the way round, back to it.
    span = np.where(m > 1, np.mod(stop - start, _TWO_PI), _TWO_PI)
    mid = start + 0.5 * span
    rest = x[target] - l1 * np.stack([np.cos(mid), np.sin(mid)], axis=-1)
    r = np.linalg.norm(rest, axis=-1)
    low, high = abs(l2 - l3), l2 + l3
    feasible = (low <= r) & (r <= high)
    borderline = np.minimum(np.abs(r - low), np.abs(r - high)) <= RECHECK_MARGIN * high
    for k in np.flatnonzero(borderline):
        feasible[k] = low <= np.linalg.norm(rest[k]) <= high
    return target[feasible], slot[feasible], start[feasible], span[feasible]
