"""Self-motion manifolds and post-failure reachability (paper §III, eqs. 8–9, Fig. 1).

The configurations that put the end effector at ``x`` form its *self-motion
manifolds*: for one degree of redundancy, closed curves in joint space (the
torus), one or several. If joint ``i`` locks at an angle that some
configuration of a manifold takes, ``x`` stays reachable by moving the other
joints along that manifold; the range of joint ``i`` over the manifold is
therefore the guaranteed-reachable range, and the ranges of all joints make
the manifold's *bounding box* (Lewis & Maciejewski [12]).

Two independent ways to get the ranges:

* :func:`self_motion_manifolds` with ``method="trace"`` traces every connected
  component by moving along the null vector of ``J`` (RK4 in arc length) with a
  Gauss–Newton correction back onto ``f(q) = x``, until the curve closes on the
  torus. It refines the points where a null-vector component changes sign by
  bisection along the curve, so its minima and maxima are exact, not merely
  the best of the samples. For the planar 3R arm the same manifolds have a
  closed form (inverse kinematics of links 2–3 for each ``q₁``), which
  :func:`self_motion_manifolds` uses by default there; the tracer is its
  reference.
* :func:`bounding_boxes` follows the paper: at an extremum of joint ``i`` the
  manifold is tangent to the hyperplane ``qᵢ = const``, so the ``i``-th
  component of the null vector vanishes (eqs. 8–9). For the planar 3R arm
  these equations have closed-form solutions (two links collinear with the
  end effector); the extrema partition each joint's circle and the segments
  whose midpoint the manifold attains make up the box (the midpoint test).

Angles are radians and continuous along a curve; joints are numbered from 1
wherever a user names one.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from fttools.errors import SingularConfigurationError
from fttools.model.arm import PlanarArm
from fttools.model.inverse import gram_inverse
from fttools.util.circle import AngleSet, to_degrees, unique_on_torus, wrap
from fttools.util.containers import SequenceOf
from fttools.util.validation import as_batch, as_choice, as_int, joint_indices

__all__ = [
    "ManifoldBox",
    "ReachabilityBoxes",
    "SelfMotion",
    "SelfMotionManifold",
    "bounding_boxes",
    "critical_radii",
    "extremum_configurations",
    "inverse_kinematics_3r",
    "project_to_target",
    "self_motion_manifolds",
    "self_motion_samples",
    "self_motion_samples_many",
    "two_link_ik",
]

#: Targets closer than this (relative to the reach) to a critical radius are
#: refused: their manifolds pass through, or pinch near, a singular configuration.
#: Near the margin the pinch is ~sqrt(distance) wide, and the tracer's step is
#: reduced below it (see :func:`self_motion_manifolds`).
CRITICAL_MARGIN = 1e-4


def critical_radii(arm: PlanarArm) -> np.ndarray:
    """Distances from the base at which a self-motion manifold contains a singularity.

    A planar arm's Jacobian is singular exactly when all links are collinear,
    where the end effector lies at a distance ``|±l₁ ± … ± lₙ|`` from the base.
    Targets at these radii have manifolds that touch or pinch; elsewhere the
    manifolds are smooth closed curves.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.theory.selfmotion import critical_radii
    >>> critical_radii(PlanarArm())
    array([1., 3.])
    """
    if arm.task != "position":
        raise ValueError("critical radii are defined for the position task")
    signs = np.array(list(itertools.product([1.0, -1.0], repeat=arm.n - 1)))
    sums = np.abs(arm.links[0] + signs @ arm.links[1:])
    return np.unique(np.round(sums, 12))


def _check_target(arm: PlanarArm, x) -> np.ndarray:
    if arm.task != "position" or arm.redundancy != 1:
        raise ValueError(
            "self-motion manifolds are implemented for planar arms with one degree of "
            f"redundancy (n = 3 for the position task); this arm has n = {arm.n}, m = {arm.m}"
        )
    x = arm.check_reachable(x, "x")
    if x.ndim != 1:
        raise ValueError(f"x must be one position of shape (2,), got shape {x.shape}")
    r = float(np.linalg.norm(x))
    near = np.abs(critical_radii(arm) - r) < CRITICAL_MARGIN * arm.reach
    if np.any(near):
        raise SingularConfigurationError(
            f"the self-motion manifold of x = {x.tolist()} passes through a singular "
            f"configuration: |x| = {r:.9g} is a critical radius of this arm "
            f"({critical_radii(arm)[near][0]:.9g}, all links collinear)"
        )
    return x


#: ``σ_min/σ_max`` of ``J`` below which :func:`project_to_target` takes no step: the row
#: stays where it is and is reported unconverged (the ``rcond`` it always used).
_PROJECTION_RCOND = 1e-12


def _position_residual_and_step(links: np.ndarray, q: list[np.ndarray], x: np.ndarray):
    """``x − f(q)`` and the Gauss–Newton step ``J⁺(x − f(q))`` of a planar arm, position task.

    One sine and cosine per joint give both ``f`` and ``J`` (column ``i`` of ``J`` is
    ``ẑ × (x − pᵢ)``: the tail sums of the link vectors beyond joint ``i``), and the
    2×2 Gram matrix is inverted in closed form, its determinant by Cauchy–Binet (the
    sum of the squared 2×2 minors of ``J``) as in :func:`fttools.model.inverse.gram_inverse`.

    Parameters
    ----------
    links : numpy.ndarray, shape (n,)
    q : list of n numpy.ndarray, each of shape (A,)
        The joints, one array each (contiguous columns: no strided reductions).
    x : numpy.ndarray, shape (2, A)

    Returns
    -------
    error : numpy.ndarray, shape (A,)
        ``‖x − f(q)‖``.
    step : list of n numpy.ndarray, each of shape (A,)
    singular : numpy.ndarray of bool, shape (A,)
        ``σ_min/σ_max < _PROJECTION_RCOND``: no step is defined (``step`` is then meaningless).
    """
    n = len(q)
    phi = q[0]
    tail_x, tail_y = [], []
    for k in range(n):
        if k:
            phi = phi + q[k]
        tail_x.append(links[k] * np.cos(phi))
        tail_y.append(links[k] * np.sin(phi))
    for k in range(n - 2, -1, -1):
        tail_x[k] = tail_x[k] + tail_x[k + 1]
        tail_y[k] = tail_y[k] + tail_y[k + 1]
    # J = [[-tail_y], [tail_x]]; f(q) = (tail_x[0], tail_y[0]).
    ex = x[0] - tail_x[0]
    ey = x[1] - tail_y[0]
    error = np.sqrt(ex * ex + ey * ey)
    a = sum(t * t for t in tail_y)
    d = sum(t * t for t in tail_x)
    b = -sum(ty * tx for ty, tx in zip(tail_y, tail_x, strict=True))
    det = sum(
        (tail_y[j] * tail_x[i] - tail_y[i] * tail_x[j]) ** 2
        for i in range(n)
        for j in range(i + 1, n)
    )
    half_trace = 0.5 * (a + d)
    lam_max = half_trace + np.sqrt(np.maximum(half_trace * half_trace - det, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(lam_max > 0, np.sqrt(det) / lam_max, 0.0)
        w0 = (d * ex - b * ey) / det
        w1 = (a * ey - b * ex) / det
        step = [tail_x[k] * w1 - tail_y[k] * w0 for k in range(n)]
    return error, step, ratio < _PROJECTION_RCOND


def _generic_residual_and_step(arm: PlanarArm, q: list[np.ndarray], x: np.ndarray):
    """:func:`_position_residual_and_step` for any task: ``fkine``, ``jacob``, ``gram_inverse``."""
    qr = np.stack(q, axis=-1)
    error = x.T - arm.fkine(qr)
    G, ratio, _ = gram_inverse(arm.jacob(qr), None, rcond=_PROJECTION_RCOND)
    step = (G @ error[..., None])[..., 0]
    return np.linalg.norm(error, axis=-1), list(step.T), ratio < _PROJECTION_RCOND


def project_to_target(arm: PlanarArm, q, x, *, tol: float = 1e-13, max_iter: int = 30):
    """Move configurations onto ``f(q) = x`` by Gauss–Newton steps ``q ← q + J⁺(x − f(q))``.

    The minimum-norm correction is orthogonal to the null space, so a point
    near a self-motion manifold moves straight onto it without sliding along it
    (§III: the projection that puts samples on a self-motion manifold).

    The batch stops when every configuration has ``‖x − f(q)‖ ≤ tol × reach``
    or after ``max_iter`` steps; a singular configuration
    (``σ_min/σ_max < 1e-12``) takes no step. For a position task ``f``, ``J``
    and the 2×2 solve of ``J⁺`` are in closed form from one sine and cosine per
    joint and step, elementwise over the batch.

    Returns
    -------
    q : numpy.ndarray, shape (..., n)
    converged : numpy.ndarray of bool, shape (...)
        ``‖x − f(q)‖ ≤ tol × reach`` (False where the iteration met a singularity
        or did not converge).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.selfmotion import project_to_target
    >>> arm = PlanarArm()
    >>> q, ok = project_to_target(arm, [0.1, 0.5, 0.5], paper.XD)
    >>> bool(ok), bool(np.allclose(arm.fkine(q), paper.XD, atol=1e-12))
    (True, True)
    """
    q = as_batch(q, arm.n, "q")
    x = np.asarray(x, dtype=np.float64)
    shape = np.broadcast_shapes(q.shape[:-1], x.shape[:-1])
    # Joint-major copies: each joint and coordinate one contiguous array.
    q_out = np.array(np.broadcast_to(q, (*shape, arm.n)).reshape(-1, arm.n).T)
    x_all = np.broadcast_to(x, (*shape, arm.m)).reshape(-1, arm.m).T
    if arm.m == 2:
        links = arm.links

        def residual_and_step(qa, xa):
            return _position_residual_and_step(links, qa, xa)
    else:

        def residual_and_step(qa, xa):
            return _generic_residual_and_step(arm, qa, xa)

    qa, limit = list(q_out), tol * arm.reach
    for iteration in range(max_iter + 1):
        error, step, singular = residual_and_step(qa, x_all)
        converged = error <= limit
        # One test for the whole batch, as always: a row that converged early takes the
        # others' last steps too. Stopping it alone would move it by up to tol·reach/σ_min
        # (1.7e-12 rad on the paper's sweep) for a few per cent of the time.
        if iteration == max_iter or np.all(converged):
            break
        if np.any(singular):
            # No step where J⁺ is undefined: the row stays put, unconverged.
            step = [np.where(singular, 0.0, sk) for sk in step]
        qa = [qk + sk for qk, sk in zip(qa, step, strict=True)]
    q_out = np.stack(qa, axis=-1)
    return q_out.reshape(*shape, arm.n), converged.reshape(shape)[()]


def _unit_null(arm: PlanarArm, q: np.ndarray) -> np.ndarray:
    v = arm.null_vector(q, normalize=False)
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 0, norm, 1.0)


def _torus_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.norm(wrap(a - b), axis=-1)


# --------------------------------------------------------------------------- 3R closed forms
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


def _is_3r(arm: PlanarArm) -> bool:
    return arm.task == "position" and arm.n == 3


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
    >>> from fttools.theory.selfmotion import inverse_kinematics_3r
    >>> arm = PlanarArm()
    >>> q, ok = inverse_kinematics_3r(arm, paper.XD, np.array([0.2]))
    >>> bool(ok.all()), bool(np.allclose(arm.fkine(q[ok]), paper.XD))
    (True, True)
    """
    if not _is_3r(arm):
        raise ValueError("inverse_kinematics_3r needs a planar 3R arm with the position task")
    x = np.asarray(x, dtype=np.float64)
    q1 = np.atleast_1d(np.asarray(q1, dtype=np.float64))
    l1, l2, l3 = arm.links
    elbow = l1 * np.stack([np.cos(q1), np.sin(q1)], axis=-1)
    t1, t2, valid = two_link_ik(l2, l3, x - elbow)
    q1b = np.broadcast_to(q1, t1.shape)
    q = np.stack([q1b, t1 - q1b, t2], axis=-1)
    return q, valid


def _extrema_3r(arm: PlanarArm, x: np.ndarray, joint_index: int) -> np.ndarray:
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


# --------------------------------------------------------------------------- tracing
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
        return {
            "length": self.length,
            "winding": self.winding.tolist(),
            "q_deg": to_degrees(self.q).tolist(),
        }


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
            [np.min(_torus_distance(q[..., None, :], m.trace), axis=-1) for m in self.manifolds],
            axis=-1,
        )
        return np.argmin(dists, axis=-1)


def _trace_curves(arm, x, starts, *, step, max_length, max_turn=0.1):
    """Trace the closed curves through each start point (rows traced together)."""
    R = starts.shape[0]
    q = starts.copy()
    h = np.full(R, step)
    length = np.zeros(R)
    active = np.ones(R, dtype=bool)
    polylines: list[list[np.ndarray]] = [[starts[r].copy()] for r in range(R)]
    direction = _unit_null(arm, q)

    def field_along(qq, ref):
        v = _unit_null(arm, qq)
        return np.where(np.sum(v * ref, axis=-1, keepdims=True) < 0, -v, v)

    while np.any(active):
        rows = np.flatnonzero(active)
        qa, ha, da = q[rows], h[rows][:, None], direction[rows]
        k1 = field_along(qa, da)
        k2 = field_along(qa + 0.5 * ha * k1, da)
        k3 = field_along(qa + 0.5 * ha * k2, da)
        k4 = field_along(qa + ha * k3, da)
        q_pred = qa + ha / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        q_try, ok = project_to_target(arm, q_pred, x)
        # A correction much longer than the step means the projection landed elsewhere
        # on the manifold (e.g. across a pinch): refuse the step and shrink it.
        ok &= np.linalg.norm(q_try - q_pred, axis=-1) <= 0.25 * ha[:, 0]
        d_try = field_along(q_try, da)
        ratio = gram_inverse(arm.jacob(q_try), None)[1]
        if np.any(ratio < 1e-8):
            raise SingularConfigurationError(
                f"the self-motion manifold of x = {x.tolist()} passes near a singular "
                "configuration; cannot trace it"
            )
        turn = np.arccos(np.clip(np.sum(d_try * da, axis=-1), -1.0, 1.0))
        accept = ok & (turn <= max_turn)
        reject_rows = rows[~accept]
        h[reject_rows] *= 0.5
        if np.any(h[reject_rows] < 1e-9):
            raise SingularConfigurationError(
                f"tracing the self-motion manifold of x = {x.tolist()} stalled (step below 1e-9)"
            )
        acc_rows = rows[accept]
        length[acc_rows] += np.linalg.norm(q_try[accept] - qa[accept], axis=-1)
        q[acc_rows] = q_try[accept]
        direction[acc_rows] = d_try[accept]
        h[acc_rows] = np.minimum(step, h[acc_rows] * 1.5)
        for r in acc_rows:
            polylines[r].append(q[r].copy())
        closed = (length[acc_rows] > 3 * step) & (
            _torus_distance(q[acc_rows], starts[acc_rows]) < 1.01 * step
        )
        active[acc_rows[closed]] = False
        if np.any(length[active] > max_length):
            raise RuntimeError(
                f"a self-motion curve of x = {x.tolist()} did not close within length "
                f"{max_length} (tracer step {step})"
            )
    return [np.array(p) for p in polylines]


def _turning_points(arm, x, poly, winding):
    """Refine sign changes of each null-vector component along a closed polyline."""
    closing = poly[0] + 2 * np.pi * winding
    ext = np.vstack([poly, closing[None, :]])
    v = _unit_null(arm, ext)
    # Orient the null vectors along the traversal, which the tracer followed.
    forward = np.diff(ext, axis=0)
    forward = np.vstack([forward, forward[-1:]])
    v = np.where(np.sum(v * forward, axis=-1, keepdims=True) < 0, -v, v)
    out = []
    for i in range(arm.n):
        s = np.sign(v[:, i])
        idx = np.flatnonzero(s[:-1] * s[1:] < 0)
        if idx.size == 0:
            out.append(np.zeros((0, arm.n)))
            continue
        a, b = ext[idx], ext[idx + 1]
        lo, hi = np.zeros(idx.size), np.ones(idx.size)
        # The raw minors field is smooth along the curve, so its sign at the
        # bracket's start tells on which side of the zero a point lies.
        s_start = np.sign(arm.null_vector(a, normalize=False)[:, i])
        for _ in range(48):
            mid = 0.5 * (lo + hi)
            pts, _ = project_to_target(arm, a + mid[:, None] * (b - a), x)
            same = np.sign(arm.null_vector(pts, normalize=False)[:, i]) == s_start
            lo = np.where(same, mid, lo)
            hi = np.where(same, hi, mid)
        pts, _ = project_to_target(arm, a + (0.5 * (lo + hi))[:, None] * (b - a), x)
        out.append(pts)
    return tuple(out)


def _seeds(arm, x, rng, n_random):
    seeds = []
    if _is_3r(arm):
        # Every component either has extrema of joint 1 or takes every q1, q1 = 0 included.
        seeds.append(_extrema_3r(arm, x, 0))
        q, ok = inverse_kinematics_3r(arm, x, np.array([0.0]))
        seeds.append(q[ok])
    if n_random:
        q0 = rng.uniform(-np.pi, np.pi, size=(n_random, arm.n))
        q, ok = project_to_target(arm, q0, x)
        seeds.append(q[ok])
    return np.vstack([s for s in seeds if len(s)])


#: The ways of :func:`self_motion_manifolds`.
_MANIFOLD_METHODS = ("auto", "closed_form", "trace")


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
    """Every connected self-motion manifold of the position ``x`` (§III, Fig. 1).

    Two ways, with the same manifolds in the same order:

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

    Parameters
    ----------
    arm : PlanarArm
        A planar arm with one degree of redundancy (3 joints, position task).
    x : array_like, shape (2,)
        The target position.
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
    method : {"auto", "closed_form", "trace"}, optional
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
        is a critical radius, see :func:`critical_radii`).
    ValueError
        If ``method`` is none of the above, or the arm is not a planar arm with
        one degree of redundancy.

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §III and Fig. 1; Lewis & Maciejewski [12].

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.selfmotion import self_motion_manifolds
    >>> arm = PlanarArm()
    >>> len(self_motion_manifolds(arm, paper.XD)), len(self_motion_manifolds(arm, paper.FIG1_XD))
    (1, 2)
    >>> traced = self_motion_manifolds(arm, paper.FIG1_XD, method="trace")
    >>> [m.winding.tolist() for m in traced]
    [[1, 0, 0], [-1, 0, 0]]
    >>> [m.winding.tolist() for m in self_motion_manifolds(arm, paper.FIG1_XD)]
    [[1, 0, 0], [-1, 0, 0]]
    """
    method = as_choice(method, "method", _MANIFOLD_METHODS)
    x = _check_target(arm, x)
    n_points = as_int(n_points, "n_points", minimum=3)
    if not step > 0:
        raise ValueError(f"step must be positive, got {step!r}")
    # _check_target admits the planar 3R arm only, for which the closed form holds.
    if method != "trace":
        return _closed_form_manifolds(arm, x, n_points)
    rng = np.random.default_rng(0) if rng is None else rng
    # Near a critical radius the manifolds pinch to a neck ~sqrt(distance) wide.
    gap = float(np.min(np.abs(critical_radii(arm) - np.linalg.norm(x)))) / arm.reach
    step = min(step, 0.5 * np.sqrt(gap))
    seeds = _seeds(arm, x, rng, n_random_seeds)
    remaining = np.ones(len(seeds), dtype=bool)
    manifolds = []
    while np.any(remaining):
        start = seeds[np.flatnonzero(remaining)[0]]
        (poly,) = _trace_curves(arm, x, start[None, :], step=step, max_length=max_length)
        delta = (poly[-1] - poly[0]) + wrap(poly[0] - poly[-1])
        winding = np.round(delta / (2 * np.pi)).astype(int)
        on_it = np.array([np.min(_torus_distance(poly, s)) < 2 * step for s in seeds], dtype=bool)
        # The seed itself is on its curve, so every pass retires at least one seed.
        remaining &= ~on_it
        remaining[np.flatnonzero(np.all(seeds == start, axis=1))] = False
        manifolds.append(_finish_manifold(arm, x, poly, winding, n_points))
    return SelfMotion(arm=arm, x=x, manifolds=tuple(manifolds))


def resample_polyline(poly: np.ndarray, n_points: int, *, closing=None):
    """Points evenly spaced by arc length along a polyline ``(K, n)``.

    With ``closing`` (the point the curve returns to after ``poly[-1]``, e.g.
    ``poly[0]`` shifted by whole turns) the curve is closed and the last
    point is not repeated; otherwise both ends are included.

    Returns
    -------
    points : numpy.ndarray, shape (n_points, n)
    length : float
    """
    ext = poly if closing is None else np.vstack([poly, np.asarray(closing)[None, :]])
    seg = np.linalg.norm(np.diff(ext, axis=0), axis=-1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(cum[-1])
    targets = np.linspace(0.0, length, int(n_points), endpoint=closing is None)
    pts = np.stack([np.interp(targets, cum, ext[:, j]) for j in range(ext.shape[1])], axis=-1)
    return pts, length


def _finish_manifold(arm, x, poly, winding, n_points, turning_points=None):
    """The manifold of a closed polyline: evenly spaced points, put back on ``f(q) = x``.

    ``turning_points`` (per joint) are found along the polyline unless given.
    """
    q, length = resample_polyline(poly, n_points, closing=poly[0] + 2 * np.pi * winding)
    q, _ = project_to_target(arm, q, x)
    if turning_points is None:
        turning_points = _turning_points(arm, x, poly, winding)
    return SelfMotionManifold(
        arm=arm,
        x=x,
        q=q,
        length=length,
        winding=winding,
        trace=poly,
        turning_points=turning_points,
    )


# --------------------------------------------------------------------------- closed form (3R)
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


def _branch_vertices(arm: PlanarArm, x: np.ndarray, q1: np.ndarray, branch: int) -> np.ndarray:
    """The configurations ``(k, 3)`` of one inverse-kinematics branch at the angles ``q1``."""
    q2, q3 = _ik_3r_branches(arm, x[None, :], q1[None, :], np.cos(q1), np.sin(q1))[branch]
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
    order of :func:`_extrema_3r`. The curves come in the order of their seeds,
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
    ends, count = _q1_extremum_angles_many(arm, x[None, :])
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
    _, _, start, span = _feasible_arcs(arm, x[None, :], ends, count)
    angles = np.round(wrap(q1_extrema[:, 0]), _EXTREMUM_DECIMALS)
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


def _closed_form_manifolds(arm: PlanarArm, x: np.ndarray, n_points: int) -> SelfMotion:
    """:func:`self_motion_manifolds` of a planar 3R arm in closed form (§III, eqs. 8–9).

    Each curve of :func:`_closed_form_cycles` starts at its seed and runs along
    the null vector there, as the tracer's does; it is unwrapped into continuous
    angles (which gives its winding), the extremum configurations of every joint
    are put on it exactly (they are vertices already, up to round-off) and become
    its turning points, and ``n_points`` configurations evenly spaced by arc length
    are projected onto ``f(q) = x``.
    """
    extrema = [_extrema_3r(arm, x, i) for i in range(arm.n)]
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
            distance = [_torus_distance(poly, e) for poly in curves]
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


# --------------------------------------------------------------------------- boxes (eqs. 8–9)
def extremum_configurations(arm: PlanarArm, x, joint: int, *, motion: SelfMotion | None = None):
    """Configurations with ``f(q) = x`` and ``n_J(i) = 0`` (eqs. 8–9) for a joint numbered from 1.

    For the planar 3R arm the solutions are in closed form (see the module
    notes); for other arms they are the tracer's refined turning points, a
    numerical solution of the same equations.

    Returns
    -------
    numpy.ndarray, shape (k, n)
        Angles wrapped to ``(-π, π]``.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.selfmotion import extremum_configurations
    >>> q = extremum_configurations(PlanarArm(), paper.XD, joint=1)
    >>> np.degrees(np.sort(q[:, 0])).round(2).tolist()
    [-24.3, 114.3]
    """
    (i,) = joint_indices(joint, arm.n)
    x = _check_target(arm, x)
    if _is_3r(arm):
        return _extrema_3r(arm, x, i)
    motion = self_motion_manifolds(arm, x) if motion is None else motion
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

    def to_dict(self) -> dict:
        return {
            "bounds_deg": self.bounds_deg(),
            "unconstrained": [bool(s.is_full) for s in self.intervals],
            "extrema_q_deg": {
                str(i + 1): to_degrees(e).tolist() for i, e in enumerate(self.extrema)
            },
        }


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

    def to_dict(self) -> dict:
        return {
            "xd": self.x.tolist(),
            "links": self.arm.links.tolist(),
            "manifolds": [box.to_dict() for box in self.boxes],
        }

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
        >>> from fttools.theory.selfmotion import bounding_boxes
        >>> fig = bounding_boxes(PlanarArm(), paper.FIG1_XD).plot()
        >>> [ax.name for ax in fig.axes]
        ['3d', 'rectilinear']
        """
        from fttools.plotting import plot_reachability

        return plot_reachability(self, **kwargs)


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
    x : array_like, shape (2,)
    motion : SelfMotion, optional
        The manifolds of ``x`` (:func:`self_motion_manifolds`); found here when
        omitted, in closed form for the planar 3R arm. They only decide which
        extrema and which segments belong to which box, so the bounds are those
        of the extremum equations either way. Manifolds of another target or
        arm raise ``ValueError``.
    **trace_options
        Passed to :func:`self_motion_manifolds` (e.g. ``method="trace"``).

    Returns
    -------
    ReachabilityBoxes

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §III eqs. (8)–(9) and §V.

    Examples
    --------
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.selfmotion import bounding_boxes
    >>> boxes = bounding_boxes(PlanarArm(), paper.XD)
    >>> [[round(v, 2) for v in b] for b in boxes[0].bounds_deg()]
    [[-24.3, 114.3], [-111.8, 111.8], [-111.8, 111.8]]
    """
    x = _check_target(arm, x)
    if motion is None:
        motion = self_motion_manifolds(arm, x, **trace_options)
    elif not isinstance(motion, SelfMotion):
        raise TypeError(
            f"motion must be the SelfMotion of self_motion_manifolds, got {type(motion).__name__}"
        )
    elif not (
        np.array_equal(motion.arm.links, arm.links) and np.allclose(motion.x, x, rtol=0, atol=1e-12)
    ):
        # Boxes built from another target's manifolds would silently be that target's.
        raise ValueError(
            f"motion holds the manifolds of x = {motion.x.tolist()} for links "
            f"{motion.arm.links.tolist()}, not of x = {x.tolist()} for links "
            f"{arm.links.tolist()}; pass self_motion_manifolds(arm, x) or omit it"
        )
    per_joint = [extremum_configurations(arm, x, j + 1, motion=motion) for j in range(arm.n)]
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


# --------------------------------------------------------------------------- fast sampling (3R)
#: Points of the dense polyline on each branch of a manifold (values of ``q₁``)
#: that :func:`self_motion_samples` resamples by arc length.
SAMPLING_RESOLUTION = 721
#: Curves sampled together by the batched sampler: enough to amortise numpy's
#: per-call cost, few enough that a block's temporaries (~0.7 MB each) stay in cache.
_CURVES_PER_BLOCK = 64
#: Joint-1 extrema of a 3R target: links 2 and 3 collinear (``q₃ ∈ {0, π}``),
#: two solutions each (eqs. 8–9).
_MAX_Q1_EXTREMA = 4
#: Joint-1 extremum angles are compared rounded to this many decimals, so that
#: round-off cannot split one end of an arc into two.
_EXTREMUM_DECIMALS = 13
#: As in :func:`_extrema_3r`: a folded pair of links shorter than this has no
#: extremum; candidates farther than this (relative to the reach) from ``x`` are
#: dropped; candidates closer than this on the torus are one configuration.
_FOLDED_LINK = 1e-12
_EXTREMUM_RESIDUAL = 1e-9
_SAME_CONFIGURATION = 1e-9
#: A batched decision this close (relative) to its threshold is taken again with
#: the single-target arithmetic (the norm of one vector is a BLAS dot, which may
#: fuse multiply-adds), so batching never changes a borderline outcome.
_RECHECK_MARGIN = 1e-9
_TWO_PI = 2.0 * np.pi


def self_motion_samples(
    arm: PlanarArm, x, n_per_manifold: int = 16, *, resolution: int = SAMPLING_RESOLUTION
) -> list[np.ndarray]:
    """Configurations evenly spaced by arc length on every self-motion manifold of ``x``.

    The closed-form counterpart of :func:`self_motion_manifolds` for the planar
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
        A planar 3R arm with the position task.
    x : array_like, shape (2,)
    n_per_manifold : int, optional
        Configurations per manifold (default 16).
    resolution : int, optional
        Points of the dense polyline per branch.

    Returns
    -------
    list of numpy.ndarray, each of shape (n_per_manifold, 3)
        One array per manifold (continuous angles).

    Raises
    ------
    UnreachableTargetError, SingularConfigurationError
        As :func:`self_motion_manifolds`.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.selfmotion import self_motion_samples
    >>> arm = PlanarArm()
    >>> [s.shape for s in self_motion_samples(arm, paper.FIG1_XD, 8)]
    [(8, 3), (8, 3)]
    >>> samples = self_motion_samples(arm, paper.XD, 8)
    >>> bool(np.allclose(arm.fkine(samples[0]), paper.XD, atol=1e-12))
    True
    """
    if not _is_3r(arm):
        raise ValueError("self_motion_samples needs a planar 3R arm with the position task")
    x = _check_target(arm, x)
    n_per_manifold = as_int(n_per_manifold, "n_per_manifold", minimum=1)
    resolution = as_int(resolution, "resolution", minimum=2)
    near, _ = _samples_near_many(arm, x[None, :], n_per_manifold, resolution)
    manifolds = np.split(near, len(near) // n_per_manifold)
    return [project_to_target(arm, pts, x)[0] for pts in manifolds]


def _check_targets(arm: PlanarArm, x: np.ndarray) -> np.ndarray:
    """:func:`_check_target` for targets ``(N, 2)``: raises for the first bad one, in order.

    Only the targets near a threshold take the single-target check, which raises
    the very error a loop over the targets would have raised first.
    """
    r = np.linalg.norm(x, axis=-1)
    slack = _RECHECK_MARGIN * arm.reach
    suspect = (r > arm.reach - slack) | ((arm.inner_radius > 0) & (r < arm.inner_radius + slack))
    critical = np.abs(critical_radii(arm) - r[:, None]) < CRITICAL_MARGIN * arm.reach + slack
    suspect |= np.any(critical, axis=-1)
    for k in np.flatnonzero(suspect):
        _check_target(arm, x[k])
    return x


def _q1_extremum_angles_many(arm: PlanarArm, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct angles of joint 1 at its extrema, for many targets of a planar 3R arm.

    :func:`_extrema_3r` for joint 1, batched: at ``n_J(1) = 0`` links 2 and 3
    are collinear and act as one link of length ``|l₂ ± l₃|``.

    Parameters
    ----------
    x : numpy.ndarray, shape (N, 2)

    Returns
    -------
    ends : numpy.ndarray, shape (N, 4)
        Per target, the distinct values of ``wrap(q₁)`` at the extrema, rounded to
        ``_EXTREMUM_DECIMALS`` decimals, sorted and padded with ``inf``.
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
    angles = np.where(keep, np.round(wrap(q[..., 0]), _EXTREMUM_DECIMALS), np.inf)
    angles = np.sort(angles, axis=-1)
    # np.unique: equal rounded angles are one end (the mask is taken before the writes).
    angles[:, 1:][angles[:, 1:] == angles[:, :-1]] = np.inf
    ends[:, : angles.shape[1]] = np.sort(angles, axis=-1)
    return ends, np.count_nonzero(np.isfinite(ends), axis=-1)


def _ik_3r_branches(arm: PlanarArm, x: np.ndarray, q1, cos_q1, sin_q1):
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


def _resample_closed_rows(points, n_points: int) -> np.ndarray:
    """:func:`resample_polyline` of many closed polylines, all with the same number of points.

    Parameters
    ----------
    points : sequence of 3 numpy.ndarray, each of shape (B, K + 1)
        Joint by joint, the polylines' points followed by their closing points.
    n_points : int

    Returns
    -------
    numpy.ndarray, shape (B, n_points, 3)
        The values of ``resample_polyline(poly, n_points, closing=c)[0]``, the same bits.
    """
    step = [np.diff(p, axis=1) for p in points]
    # np.linalg.norm(..., axis=-1) adds the three squares from the left.
    seg = np.sqrt((step[0] * step[0] + step[1] * step[1]) + step[2] * step[2])
    n_rows, n_nodes = seg.shape[0], seg.shape[1] + 1
    cum = np.empty((n_rows, n_nodes))
    cum[:, 0] = 0.0
    np.cumsum(seg, axis=1, out=cum[:, 1:])
    length = cum[:, -1:]
    # np.linspace(0, length, n_points, endpoint=False) computes i·(length/n) + 0.
    at = np.arange(n_points, dtype=np.float64) * (length / n_points) + 0.0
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
    out = np.empty((n_rows, n_points, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        for j, p in enumerate(points):
            y0, y1 = p[rows, node], p[rows, after]
            slope = (y1 - y0) / (x1 - x0)
            out[..., j] = np.where(on_node, y0, slope * (at - x0) + y0)
    return out


def _closed_branch_samples(arm: PlanarArm, x: np.ndarray, n_points: int, resolution: int):
    """Samples of the two branches of targets whose every ``q₁`` is feasible, ``(B, 2, n, 3)``.

    Each branch is a closed curve winding once in ``q₁``.
    """
    q1 = np.linspace(-np.pi, np.pi, resolution, endpoint=False)
    out = np.empty((len(x), 2, n_points, 3))
    for branch, joints in enumerate(_ik_3r_branches(arm, x, q1, np.cos(q1), np.sin(q1))):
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
        out[:, branch] = _resample_closed_rows(points, n_points)
    return out


def _feasible_arcs(arm: PlanarArm, x: np.ndarray, ends: np.ndarray, count: np.ndarray):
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
    borderline = np.minimum(np.abs(r - low), np.abs(r - high)) <= _RECHECK_MARGIN * high
    for k in np.flatnonzero(borderline):
        feasible[k] = low <= np.linalg.norm(rest[k]) <= high
    return target[feasible], slot[feasible], start[feasible], span[feasible]


def _arc_samples(arm: PlanarArm, x, start, span, n_points: int, resolution: int) -> np.ndarray:
    """Samples of the closed curve over each arc ``[start, start + span]`` of ``q₁``, ``(A, n, 3)``.

    Elbow up from the arc's start to its end, elbow down back: the branches meet
    at the ends, the joint-1 extremum configurations.
    """
    t = np.linspace(0.0, 1.0, resolution)
    # q1 clustered towards the ends, where the other joints move fastest.
    q1 = start[:, None] + (span * 0.5)[:, None] * (1.0 - np.cos(np.pi * t))
    up, down = _ik_3r_branches(arm, x, q1, np.cos(q1), np.sin(q1))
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
    return _resample_closed_rows(points, n_points)


def _samples_near_many(arm: PlanarArm, x: np.ndarray, n_points: int, resolution: int):
    """The samples of :func:`self_motion_samples` for many targets, before their projection.

    Targets fall in two groups by the structure of their manifolds: no joint-1
    extremum (two closed branches winding in ``q₁``), or one closed curve per
    feasible arc between consecutive extremum angles. Each group is computed in
    blocks of curves with a common resolution; the samples are then put in the
    order of a loop over the targets.

    Returns
    -------
    near : numpy.ndarray, shape (M, 3)
        Target by target, manifold by manifold, ``n_points`` rows each.
    owner : numpy.ndarray of int, shape (M,)
    """
    ends, count = _q1_extremum_angles_many(arm, x)
    pieces = []  # (target, manifold number within the target, samples)
    closed = np.flatnonzero(count == 0)
    for i in range(0, len(closed), _CURVES_PER_BLOCK // 2):
        rows = closed[i : i + _CURVES_PER_BLOCK // 2]
        samples = _closed_branch_samples(arm, x[rows], n_points, resolution)
        pieces += [(rows, np.full(len(rows), b), samples[:, b]) for b in range(2)]
    target, slot, start, span = _feasible_arcs(arm, x, ends, count)
    for i in range(0, len(target), _CURVES_PER_BLOCK):
        block = slice(i, i + _CURVES_PER_BLOCK)
        samples = _arc_samples(
            arm, x[target[block]], start[block], span[block], n_points, resolution
        )
        pieces.append((target[block], slot[block], samples))
    if not pieces:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.intp)
    target, slot, samples = (np.concatenate(parts) for parts in zip(*pieces, strict=True))
    order = np.lexsort((slot, target))
    return samples[order].reshape(-1, 3), np.repeat(target[order], n_points)


def self_motion_samples_many(
    arm: PlanarArm, x, n_per_manifold: int = 16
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
        A planar 3R arm with the position task.
    x : array_like, shape (N, 2)
    n_per_manifold : int, optional
        Configurations per manifold (default 16).

    Returns
    -------
    q : numpy.ndarray, shape (M, 3)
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
    >>> from fttools.theory.selfmotion import self_motion_samples, self_motion_samples_many
    >>> arm = PlanarArm()
    >>> q, owner = self_motion_samples_many(arm, [paper.FIG1_XD, paper.XD], 8)
    >>> np.bincount(owner).tolist()
    [16, 8]
    >>> bool(np.allclose(q[16:], self_motion_samples(arm, paper.XD, 8)[0], atol=1e-12))
    True
    """
    if not _is_3r(arm):
        raise ValueError("self_motion_samples needs a planar 3R arm with the position task")
    x = as_batch(x, 2, "x").reshape(-1, 2)
    n_per_manifold = as_int(n_per_manifold, "n_per_manifold", minimum=1)
    x = _check_targets(arm, x)
    near, owner = _samples_near_many(arm, x, n_per_manifold, SAMPLING_RESOLUTION)
    q, _ = project_to_target(arm, near, x[owner])
    return q, owner
