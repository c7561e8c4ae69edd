"""Batched samples of the self-motion manifolds of an arm with one degree of redundancy (§III, §V).

The workspace sweep of §V starts its trajectories from configurations evenly
spaced by arc length on every self-motion manifold of each initial position,
thousands of targets at a time. :func:`self_motion_samples` gives them for one
target and :func:`self_motion_samples_many` for many. For the planar 3R arm in
closed form: with ``q₁`` given, links 2 and 3 reach ``x`` in two ways
(:mod:`fttools.model.ik3r`), the branches meeting at the joint-1 extremum
configurations of eqs. (8)–(9). A dense polyline per curve is resampled by arc
length and put back on ``f(q) = x`` by Gauss–Newton steps
(:func:`fttools.theory.tracing.project_to_target`). The 4R arm with the pose task
(:data:`~fttools.model.arm.WRIST_3R`) reduces to it: its first three links place
the wrist, ``q₄ = φ − q₁ − q₂ − q₃``. Any other arm of the class, and
``method="numeric"``, takes the tracer's curves
(:func:`fttools.theory.manifolds.self_motion_manifolds`, one target at a time),
which also check the closed forms. The manifolds themselves, with their windings
and turning points, are :func:`fttools.theory.manifolds.self_motion_manifolds`.

Angles are radians and continuous along a curve.
"""

from __future__ import annotations

import numpy as np

from fttools.model.arm import CLOSED_FORM_3R, ONE_REDUNDANCY, WRIST_3R, PlanarArm
from fttools.model.ik3r import (
    RECHECK_MARGIN,
    feasible_arcs,
    ik_3r_branches,
    q1_extremum_angles_many,
)
from fttools.theory.manifolds import (
    CRITICAL_MARGIN,
    check_self_motion_target,
    self_motion_manifolds,
)
from fttools.theory.tracing import project_to_target
from fttools.util.validation import as_batch, as_choice, as_int, as_real

__all__ = ["self_motion_samples", "self_motion_samples_many"]

#: Points of the dense polyline on each branch of a manifold (values of ``q₁``)
#: that :func:`self_motion_samples` resamples by arc length.
SAMPLING_RESOLUTION = 721
#: Curves sampled together by the batched sampler: enough to amortise numpy's
#: per-call cost, few enough that a block's temporaries (~0.7 MB each) stay in cache.
_CURVES_PER_BLOCK = 64
_TWO_PI = 2.0 * np.pi
#: How :func:`self_motion_samples` finds the curves: ``"closed_form"`` (the 3R arm's
#: inverse kinematics, or the 4R pose arm's reduced to it), ``"numeric"`` (the tracer,
#: any arm with one degree of redundancy), ``"auto"`` (the closed form where there is one).
SAMPLE_METHODS = ("auto", "closed_form", "numeric")


def self_motion_samples(
    arm: PlanarArm,
    x,
    n_per_manifold: int = 16,
    *,
    resolution: int = SAMPLING_RESOLUTION,
    phase: float = 0.0,
    method: str = "auto",
) -> list[np.ndarray]:
    """Configurations evenly spaced by arc length on every self-motion manifold of ``x``.

    The closed-form counterpart of
    :func:`~fttools.theory.manifolds.self_motion_manifolds` for the planar
    3R arm, fast enough to discretise thousands of targets (the workspace
    sweep of §V). With ``q₁`` given, links 2 and 3 reach ``x`` in two ways
    (elbow up and down). Where every ``q₁`` is feasible the two branches are
    separate closed curves that wind once in ``q₁``; otherwise each arc of
    feasible ``q₁`` carries one closed curve, the two branches meeting at the
    arc's ends — the joint-1 extremum configurations of eqs. (8)–(9), used as
    exact end points. A dense polyline (``q₁`` clustered towards the ends, where
    the other joints move fastest) is resampled by arc length and each sample
    put back on ``f(q) = x`` by Gauss–Newton steps. The batched code of
    :func:`self_motion_samples_many` with one target, so the two cannot drift
    apart; only the projection runs per manifold here.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy (3 links and the position task, 4
        and the pose task).
    x : array_like, shape (m,)
    n_per_manifold : int, optional
        Configurations per manifold (default 16).
    resolution : int, optional
        Points of the dense polyline per branch (the closed form).
    phase : float, optional
        Shift of every sample along its curve, in sample spacings, in ``[0, 1)``
        (default 0: the first sample at the curve's start — for a manifold over an
        arc of ``q₁`` that is a joint-1 extremum configuration, links 2 and 3
        aligned, ``q₃ = 0`` or ``π``: a singular surface of a joint-3 lock).
        ``0.5`` puts every sample halfway between those of the default.
    method : {"auto", "closed_form", "numeric"}, optional
        The closed form (the 3R arm's, or the pose arm's reduced to it; ``"auto"``
        where there is one) or the tracer's curves (:data:`SAMPLE_METHODS`). The
        two sample the same curves; their samples start at different points.

    Returns
    -------
    list of numpy.ndarray, each of shape (n_per_manifold, n)
        One array per manifold (continuous angles).

    Raises
    ------
    UnreachableTargetError, SingularConfigurationError
        As :func:`~fttools.theory.manifolds.self_motion_manifolds`.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.sampling import self_motion_samples
    >>> arm = PlanarArm()
    >>> [s.shape for s in self_motion_samples(arm, paper.FIG1_XD, 8)]
    [(8, 3), (8, 3)]
    >>> samples = self_motion_samples(arm, paper.XD, 8)
    >>> bool(np.allclose(arm.fkine(samples[0]), paper.XD, atol=1e-12))
    True
    """
    method = _sampling_method(arm, method, "self_motion_samples")
    x = check_self_motion_target(arm, x)
    n_per_manifold = as_int(n_per_manifold, "n_per_manifold", minimum=1)
    resolution = as_int(resolution, "resolution", minimum=2)
    phase = check_phase(phase)
    if method == "numeric":
        q, _ = _numeric_samples(arm, x[None, :], n_per_manifold, phase)
        return np.split(q, len(q) // n_per_manifold)
    near, _ = _samples_near_many(arm, x[None, :], n_per_manifold, resolution, phase)
    manifolds = np.split(near, len(near) // n_per_manifold)
    return [project_to_target(arm, pts, x)[0] for pts in manifolds]


def _sampling_method(arm: PlanarArm, method, what: str) -> str:
    """``method`` checked against ``arm``, ``"auto"`` resolved to the closed form if any."""
    arm.require(ONE_REDUNDANCY, what)
    method = as_choice(method, "method", SAMPLE_METHODS)
    closed = CLOSED_FORM_3R in arm.capabilities or WRIST_3R in arm.capabilities
    if method == "closed_form" and not closed:
        arm.require(CLOSED_FORM_3R, f"{what} in closed form")
    if method == "auto":
        method = "closed_form" if closed else "numeric"
    return method


def _numeric_samples(arm: PlanarArm, x: np.ndarray, n_points: int, phase: float):
    """The samples of every target's traced manifolds (checked targets ``(N, m)``), projected.

    One target at a time: :func:`~fttools.theory.manifolds.self_motion_manifolds`
    with ``method="numeric"``, each closed polyline resampled by arc length with the
    phase. The reference for arms without a closed form, and a check of it.
    """
    samples, owner = [], []
    for k, target in enumerate(x):
        for manifold in self_motion_manifolds(arm, target, method="numeric"):
            trace = manifold.trace
            closing = trace[0] + _TWO_PI * manifold.winding
            points = [np.append(trace[:, j], closing[j])[None, :] for j in range(arm.n)]
            samples.append(_resample_closed_rows(points, n_points, phase)[0])
            owner.append(np.full(n_points, k))
    q = np.concatenate(samples)
    owner = np.concatenate(owner)
    q, _ = project_to_target(arm, q, x[owner])
    return q, owner


def check_phase(phase, name: str = "phase") -> float:
    """The sampling phase of :func:`self_motion_samples`, checked: a number in ``[0, 1)``.

    ``name`` begins the message (``"sample_phase"`` for :class:`SweepSettings`).
    """
    try:
        value = as_real(phase, name)
    except ValueError:
        value = None
    if value is None or not 0.0 <= value < 1.0:
        raise ValueError(
            f"{name} must be a number in [0, 1), a fraction of the sample spacing, got {phase!r}"
        )
    return value + 0.0  # -0.0 is the default 0.0: equal settings hash alike


def _check_targets(arm: PlanarArm, x: np.ndarray) -> np.ndarray:
    """:func:`~fttools.theory.manifolds.check_self_motion_target` for targets ``(N, m)``.

    It raises for the first bad target, in order: only the targets near a threshold
    take the single-target check, which raises the very error a loop over the
    targets would have raised first. The thresholds are those of the positioning
    point (the pose task's wrist, :meth:`~fttools.model.arm.PlanarArm.positioning_point`).
    """
    r = np.linalg.norm(arm.positioning_point(x), axis=-1)
    links = arm.positioning_links
    outer, inner = float(links.sum()), float(max(0.0, 2.0 * links.max() - links.sum()))
    slack = RECHECK_MARGIN * arm.reach
    suspect = (r > outer - slack) | ((inner > 0) & (r < inner + slack))
    critical = np.abs(arm.critical_radii() - r[:, None]) < CRITICAL_MARGIN * arm.reach + slack
    suspect |= np.any(critical, axis=-1)
    for k in np.flatnonzero(suspect):
        check_self_motion_target(arm, x[k])
    return x


def _unwrap_rows(p: np.ndarray) -> np.ndarray:
    """``np.unwrap(p, axis=1)`` of a 2-D array, the same bits, correcting only the rows that jump.

    Most rows have no step of ``π`` or more, and ``np.mod`` over every step is
    the costly part of ``np.unwrap``; at the jumps the arithmetic is numpy's own.
    """
    step = np.diff(p, axis=1)
    jump = np.abs(step) >= np.pi
    out = np.empty(p.shape)
    out[:, 0] = p[:, 0]
    # np.unwrap adds the running correction to every later point, zero or not: + 0.0 too.
    np.add(p[:, 1:], 0.0, out=out[:, 1:])
    rows = np.flatnonzero(np.any(jump, axis=1))
    if len(rows):
        at = jump[rows]
        big = step[rows][at]
        wrapped = np.mod(big - (-np.pi), _TWO_PI) + (-np.pi)
        # An ambiguous step of exactly π keeps its sign, as in np.unwrap.
        wrapped[(wrapped == -np.pi) & (big > 0)] = np.pi
        correction = np.zeros(at.shape)
        correction[at] = wrapped - big
        out[rows, 1:] = p[rows, 1:] + np.cumsum(correction, axis=1)
    return out


def _resample_closed_rows(points, n_points: int, phase: float = 0.0) -> np.ndarray:
    """:func:`~fttools.theory.tracing.resample_polyline` of many closed polylines of equal size.

    Parameters
    ----------
    points : sequence of n numpy.ndarray, each of shape (B, K + 1)
        Joint by joint, the polylines' points followed by their closing points.
    n_points : int
    phase : float
        The samples' shift along the curve in spacings, ``[0, 1)``.

    Returns
    -------
    numpy.ndarray, shape (B, n_points, n)
        The values of ``resample_polyline(poly, n_points, closing=c)[0]``, the same bits
        at ``phase = 0``.
    """
    step = [np.diff(p, axis=1) for p in points]
    # np.linalg.norm(..., axis=-1) adds the squares from the left.
    squares = step[0] * step[0]
    for d in step[1:]:
        squares = squares + d * d
    seg = np.sqrt(squares)
    n_rows, n_nodes = seg.shape[0], seg.shape[1] + 1
    cum = np.empty((n_rows, n_nodes))
    cum[:, 0] = 0.0
    np.cumsum(seg, axis=1, out=cum[:, 1:])
    length = cum[:, -1:]
    # np.linspace(0, length, n_points, endpoint=False) computes i·(length/n) + 0.
    # At phase 0 the same bits: adding 0.0 to the integers changes none.
    at = (np.arange(n_points, dtype=np.float64) + phase) * (length / n_points) + 0.0
    # One search for all rows: row r is shifted by r·width, beyond every length. Rounding
    # is monotone, so the shifted search can only overshoot (at ties), which the loop undoes.
    width = 4.0 * max(float(length.max()), 1.0)
    shift = np.arange(n_rows, dtype=np.float64)[:, None] * width
    node = np.searchsorted((cum + shift).ravel(), (at + shift).ravel(), side="right")
    node = node.reshape(n_rows, n_points) - 1 - np.arange(n_rows)[:, None] * n_nodes
    rows = np.arange(n_rows)[:, None]
    while np.any(over := cum[rows, node] > at):
        node -= over
    # np.interp: the node's own value on a node and at the end; else the chord through
    # cum[node] ≤ at < cum[node + 1], whose slope is therefore finite.
    last = n_nodes - 1
    after = np.minimum(node + 1, last)
    x0, x1 = cum[rows, node], cum[rows, after]
    on_node = (x0 == at) | (node == last)
    out = np.empty((n_rows, n_points, len(points)))
    with np.errstate(divide="ignore", invalid="ignore"):
        for j, p in enumerate(points):
            y0, y1 = p[rows, node], p[rows, after]
            slope = (y1 - y0) / (x1 - x0)
            out[..., j] = np.where(on_node, y0, slope * (at - x0) + y0)
    return out


def _with_wrist_joint(points: list, orientation) -> list:
    """The 3R polylines ``points``, and ``q₄ = φ − q₁ − q₂ − q₃`` after them for a pose.

    ``orientation``: the pose's ``φ`` per row (:data:`~fttools.model.arm.WRIST_3R`), or
    ``None`` for the position task. Continuous where the first three joints are, so the
    curve's closing point follows from theirs.
    """
    if orientation is None:
        return points
    return [*points, orientation[:, None] - ((points[0] + points[1]) + points[2])]


def _closed_branch_samples(
    arm: PlanarArm, x: np.ndarray, n_points: int, resolution: int, phase: float = 0.0,
    orientation=None,
):  # fmt: skip
    """Samples of the two branches of targets whose every ``q₁`` is feasible, ``(B, 2, n, j)``.

    Each branch is a closed curve winding once in ``q₁``; ``j`` is 3, or 4 with
    ``orientation`` (:func:`_with_wrist_joint`).
    """
    q1 = np.linspace(-np.pi, np.pi, resolution, endpoint=False)
    width = 3 if orientation is None else 4
    out = np.empty((len(x), 2, n_points, width))
    for branch, joints in enumerate(ik_3r_branches(arm, x, q1, np.cos(q1), np.sin(q1))):
        points = []
        for q in (q1[None, :], *joints):
            poly = np.broadcast_to(_unwrap_rows(q), (len(x), resolution))
            # One turn in q1 may carry whole turns of other joints with it: continue the
            # curve one grid step past its end to see where it closes.
            turns = np.round((2 * poly[:, -1] - poly[:, -2] - poly[:, 0]) / _TWO_PI)
            p = np.empty((len(x), resolution + 1))
            p[:, :-1] = poly
            p[:, -1] = poly[:, 0] + _TWO_PI * turns
            points.append(p)
        points = _with_wrist_joint(points, orientation)
        out[:, branch] = _resample_closed_rows(points, n_points, phase)
    return out


def _arc_samples(
    arm: PlanarArm, x, start, span, n_points: int, resolution: int, phase: float = 0.0,
    orientation=None,
) -> np.ndarray:  # fmt: skip
    """Samples of the closed curve over each arc ``[start, start + span]`` of ``q₁``, ``(A, n, j)``.

    Elbow up from the arc's start to its end, elbow down back: the branches meet
    at the ends, the joint-1 extremum configurations. ``j`` as in
    :func:`_closed_branch_samples`.
    """
    t = np.linspace(0.0, 1.0, resolution)
    # q1 clustered towards the ends, where the other joints move fastest.
    q1 = start[:, None] + (span * 0.5)[:, None] * (1.0 - np.cos(np.pi * t))
    up, down = ik_3r_branches(arm, x, q1, np.cos(q1), np.sin(q1))
    joint1 = _unwrap_rows(q1)  # the same on both branches
    pairs = [(joint1, joint1)]
    pairs += [(_unwrap_rows(u), _unwrap_rows(d)) for u, d in zip(up, down, strict=True)]
    points = []
    for u, d in pairs:
        # The branches meet at both ends; align the second to the first there.
        d = d + _TWO_PI * np.round((u[:, -1:] - d[:, -1:]) / _TWO_PI)
        p = np.empty((len(u), 2 * resolution - 1))
        p[:, :resolution] = u
        p[:, resolution:-1] = d[:, -2:0:-1]
        # Back at the first end the curve may have turned once in a joint (through q3 = π).
        p[:, -1] = u[:, 0] + _TWO_PI * np.round((d[:, 0] - u[:, 0]) / _TWO_PI)
        points.append(p)
    return _resample_closed_rows(_with_wrist_joint(points, orientation), n_points, phase)


def _samples_near_many(
    arm: PlanarArm, x: np.ndarray, n_points: int, resolution: int, phase: float = 0.0
):
    """The samples of :func:`self_motion_samples` for many targets, before their projection.

    Targets fall in two groups by the structure of their manifolds: no joint-1
    extremum (two closed branches winding in ``q₁``), or one closed curve per
    feasible arc between consecutive extremum angles. Each group is computed in
    blocks of curves with a common resolution; the samples are then put in the
    order of a loop over the targets.

    For the 4R pose arm (:data:`~fttools.model.arm.WRIST_3R`) the curves are those
    of its first three links for the wrist points, with ``q₄`` added before the
    resampling: the samples are evenly spaced by arc length in all four joints.

    Returns
    -------
    near : numpy.ndarray, shape (M, n)
        Target by target, manifold by manifold, ``n_points`` rows each.
    owner : numpy.ndarray of int, shape (M,)
    """
    orientation = None
    if WRIST_3R in arm.capabilities:
        orientation = x[:, 2]
        x = arm.positioning_point(x)
        arm = PlanarArm(arm.positioning_links)
    width = arm.n if orientation is None else arm.n + 1
    ends, count = q1_extremum_angles_many(arm, x)
    pieces = []  # (target, manifold number within the target, samples)
    closed = np.flatnonzero(count == 0)
    for i in range(0, len(closed), _CURVES_PER_BLOCK // 2):
        rows = closed[i : i + _CURVES_PER_BLOCK // 2]
        phi = None if orientation is None else orientation[rows]
        samples = _closed_branch_samples(arm, x[rows], n_points, resolution, phase, phi)
        pieces += [(rows, np.full(len(rows), b), samples[:, b]) for b in range(2)]
    target, slot, start, span = feasible_arcs(arm, x, ends, count)
    for i in range(0, len(target), _CURVES_PER_BLOCK):
        block = slice(i, i + _CURVES_PER_BLOCK)
        phi = None if orientation is None else orientation[target[block]]
        samples = _arc_samples(
            arm, x[target[block]], start[block], span[block], n_points, resolution, phase, phi
        )
        pieces.append((target[block], slot[block], samples))
    if not pieces:
        return np.zeros((0, width)), np.zeros(0, dtype=np.intp)
    target, slot, samples = (np.concatenate(parts) for parts in zip(*pieces, strict=True))
    order = np.lexsort((slot, target))
    return samples[order].reshape(-1, width), np.repeat(target[order], n_points)


def self_motion_samples_many(
    arm: PlanarArm, x, n_per_manifold: int = 16, *, phase: float = 0.0, method: str = "auto"
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`self_motion_samples` for many targets, projected in one batch.

    No loop over the targets: they are grouped by the structure of their
    manifolds (no joint-1 extremum, or arcs of feasible ``q₁``) and the curves
    of a group are computed, unwrapped and resampled together, in blocks. The
    samples before the projection are those of :func:`self_motion_samples`,
    bit for bit; the one projection of all of them stops when every sample has
    converged, so they may differ from the per-manifold projections of
    :func:`self_motion_samples` by round-off.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy.
    x : array_like, shape (N, m)
    n_per_manifold : int, optional
        Configurations per manifold (default 16).
    phase : float, optional
        The samples' shift along each curve, in spacings (see :func:`self_motion_samples`).
    method : {"auto", "closed_form", "numeric"}, optional
        As :func:`self_motion_samples`; ``"numeric"`` loops over the targets.

    Returns
    -------
    q : numpy.ndarray, shape (M, n)
        The configurations of all targets, target by target, manifold by manifold.
    owner : numpy.ndarray of int, shape (M,)
        The target (row of ``x``) of each configuration.

    Raises
    ------
    UnreachableTargetError, SingularConfigurationError
        For the first target (in the order of ``x``) that
        :func:`self_motion_samples` refuses, with its message.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.sampling import self_motion_samples, self_motion_samples_many
    >>> arm = PlanarArm()
    >>> q, owner = self_motion_samples_many(arm, [paper.FIG1_XD, paper.XD], 8)
    >>> np.bincount(owner).tolist()
    [16, 8]
    >>> bool(np.allclose(q[16:], self_motion_samples(arm, paper.XD, 8)[0], atol=1e-12))
    True
    """
    method = _sampling_method(arm, method, "self_motion_samples_many")
    x = as_batch(x, arm.m, "x").reshape(-1, arm.m)
    n_per_manifold = as_int(n_per_manifold, "n_per_manifold", minimum=1)
    phase = check_phase(phase)
    x = _check_targets(arm, x)
    if method == "numeric":
        return _numeric_samples(arm, x, n_per_manifold, phase)
    near, owner = _samples_near_many(arm, x, n_per_manifold, SAMPLING_RESOLUTION, phase)
    q, _ = project_to_target(arm, near, x[owner])
    return q, owner
