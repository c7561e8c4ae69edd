"""Numeric continuation of self-motion manifolds: the tracer (paper §III, Fig. 1).

The configurations that put the end effector at ``x`` form its self-motion
manifolds: for one degree of redundancy, closed curves on the torus of joint
angles. :func:`trace_self_motion` finds every connected component by moving
along the null vector of ``J`` (RK4 in arc length) with a Gauss–Newton
correction back onto ``f(q) = x`` (:func:`project_to_target`), until the curve
closes on the torus; it refines the points where a null-vector component
changes sign (the joints' minima and maxima, the solutions of eqs. 8–9) by
bisection along the curve. It applies to any arm with one degree of
redundancy; for the planar 3R arm :mod:`fttools.theory.manifolds` has the same
manifolds in closed form, and the tracer is its reference.

Also here, as the tracer's tools that the closed form and the samplers share:
the projection onto ``f(q) = x``, the distance on the torus and the resampling
of a polyline by arc length. Angles are radians and continuous along a curve.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fttools.errors import SingularConfigurationError
from fttools.model.arm import CLOSED_FORM_3R, PlanarArm
from fttools.model.ik3r import critical_radii, extrema_3r, inverse_kinematics_3r
from fttools.model.inverse import gram_inverse
from fttools.util.circle import wrap
from fttools.util.validation import as_batch

__all__ = [
    "TracedCurve",
    "project_to_target",
    "resample_polyline",
    "torus_distance",
    "trace_self_motion",
]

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
    >>> from fttools.theory.tracing import project_to_target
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


def torus_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance on the torus of configurations ``a`` and ``b`` (..., n): differences wrapped."""
    return np.linalg.norm(wrap(a - b), axis=-1)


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


@dataclass(frozen=True, eq=False)
class TracedCurve:
    """One closed self-motion curve as the tracer found it.

    Attributes
    ----------
    poly : numpy.ndarray, shape (K, n)
        The tracer's steps from its seed on (continuous angles); the curve closes
        from ``poly[-1]`` back to ``poly[0]`` plus ``2π × winding``.
    winding : numpy.ndarray of int, shape (n,)
        Full turns each joint makes once around the curve.
    turning_points : tuple of numpy.ndarray
        For each joint (index 0 is joint 1), the configurations where its
        null-vector component changes sign along the curve, refined by bisection
        (one at the starting point may be missed).
    """

    poly: np.ndarray
    winding: np.ndarray
    turning_points: tuple = field(repr=False)


def trace_self_motion(
    arm: PlanarArm,
    x: np.ndarray,
    *,
    step: float,
    n_random_seeds: int,
    rng: np.random.Generator | None,
    max_length: float,
) -> list[TracedCurve]:
    """Every closed self-motion curve of ``x``, traced one component at a time (§III).

    Seeds — for the planar 3R arm the closed-form extremum configurations of
    joint 1 and the inverse-kinematics solutions at ``q₁ = 0``, which meet every
    component; for any arm also ``n_random_seeds`` random configurations (from
    ``rng``, default a fixed seed) projected onto ``f(q) = x`` — are traced in
    turn; seeds that lie on a traced component are skipped. ``x`` and the options
    are those of :func:`fttools.theory.manifolds.self_motion_manifolds`, which
    checks them; ``step`` is reduced below the neck of a manifold that pinches
    near a critical radius.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    # Near a critical radius the manifolds pinch to a neck ~sqrt(distance) wide.
    gap = float(np.min(np.abs(critical_radii(arm) - np.linalg.norm(x)))) / arm.reach
    step = min(step, 0.5 * np.sqrt(gap))
    seeds = _seeds(arm, x, rng, n_random_seeds)
    remaining = np.ones(len(seeds), dtype=bool)
    curves = []
    while np.any(remaining):
        start = seeds[np.flatnonzero(remaining)[0]]
        (poly,) = _trace_curves(arm, x, start[None, :], step=step, max_length=max_length)
        delta = (poly[-1] - poly[0]) + wrap(poly[0] - poly[-1])
        winding = np.round(delta / (2 * np.pi)).astype(int)
        on_it = np.array([np.min(torus_distance(poly, s)) < 2 * step for s in seeds], dtype=bool)
        # The seed itself is on its curve, so every pass retires at least one seed.
        remaining &= ~on_it
        remaining[np.flatnonzero(np.all(seeds == start, axis=1))] = False
        curves.append(TracedCurve(poly, winding, _turning_points(arm, x, poly, winding)))
    return curves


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
            torus_distance(q[acc_rows], starts[acc_rows]) < 1.01 * step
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
    if CLOSED_FORM_3R in arm.capabilities:
        # Every component either has extrema of joint 1 or takes every q1, q1 = 0 included.
        seeds.append(extrema_3r(arm, x, 0))
        q, ok = inverse_kinematics_3r(arm, x, np.array([0.0]))
        seeds.append(q[ok])
    if n_random:
        q0 = rng.uniform(-np.pi, np.pi, size=(n_random, arm.n))
        q, ok = project_to_target(arm, q0, x)
        seeds.append(q[ok])
    return np.vstack([s for s in seeds if len(s)])
