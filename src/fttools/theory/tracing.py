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
from fttools.model.arm import CLOSED_FORM_3R, PLANAR_CHAIN, PlanarArm
from fttools.model.ik3r import extrema_3r, inverse_kinematics_3r
from fttools.model.inverse import gram_inverse
from fttools.util.circle import wrap
from fttools.util.validation import as_batch, as_choice

__all__ = [
    "TracedCurve",
    "covering_seeds",
    "polish_extrema",
    "project_to_target",
    "resample_polyline",
    "sampled_seeds",
    "torus_distance",
    "trace_self_motion",
]

#: ``σ_min/σ_max`` of ``J`` below which :func:`project_to_target` takes no step: the row
#: stays where it is and is reported unconverged (the ``rcond`` it always used).
_PROJECTION_RCOND = 1e-12
#: :func:`project_to_target`'s defaults, which the compiled tracer is given too: the
#: residual to reach (relative to the reach) and the most Gauss–Newton steps.
_PROJECTION_TOL = 1e-13
_PROJECTION_ITERATIONS = 30
#: The largest turn of the tracer's direction in one accepted step (radians).
_MAX_TURN = 0.1
#: The ways of :func:`trace_self_motion`.
TRACE_ENGINES = ("auto", "compiled", "numpy")
#: A unit null vector's component below this is a turning point's round-off, not a sign.
_ZERO_COMPONENT = 1e-12
#: A joint whose angle varies less than this (radians) along a whole curve is constant.
_CONSTANT_JOINT = 1e-9
#: Slices ``q₁ = θ_k`` of :func:`covering_seeds`: 15° apart.
SEED_SLICES = 24
#: Grid angles per joint of :func:`covering_seeds`' starts (60° apart; 6³ = 216 starts a
#: slice for the 4R pose arm).
SEED_GRID = 6
#: Newton steps of :func:`covering_seeds` (each clipped to 1 rad a joint): quadratic
#: convergence from a basin's edge takes a handful; the rest is the margin for a start
#: that wanders before it is caught.
SEED_NEWTON_STEPS = 40
#: Random starts of :func:`sampled_seeds` (a spatial arm's seeds) and their generator's seed.
SAMPLED_STARTS = 400
SAMPLED_SEED = 0
#: Gauss–Newton steps of :func:`sampled_seeds` and the most a joint moves in one (radians).
SAMPLED_STEPS = 60
SAMPLED_MAX_MOVE = 0.5
#: Newton steps of :func:`polish_extrema` from a bisected turning point (already within
#: ~1e-13 of the solution: two steps reach round-off, the others confirm it).
EXTREMUM_NEWTON_STEPS = 4
#: Largest residual of ``n_i(q) = 0`` accepted as a solution, relative to ``reach**m`` (the
#: scale of the minors, products of ``m`` lever arms): round-off of a few products.
EXTREMUM_TOL = 1e-12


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
    error = arm.task_error(x.T, qr)
    G, ratio, _ = gram_inverse(arm.jacob(qr), None, rcond=_PROJECTION_RCOND)
    step = (G @ error[..., None])[..., 0]
    return np.linalg.norm(error, axis=-1), list(step.T), ratio < _PROJECTION_RCOND


def project_to_target(
    arm: PlanarArm, q, x, *, tol: float = _PROJECTION_TOL, max_iter: int = _PROJECTION_ITERATIONS
):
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
    covering: bool = False,
    engine: str = "auto",
) -> list[TracedCurve]:
    """Every closed self-motion curve of ``x``, traced one component at a time (§III).

    Seeds — for the planar 3R arm the closed-form extremum configurations of
    joint 1 and the inverse-kinematics solutions at ``q₁ = 0``, which meet every
    component; for any arm also ``n_random_seeds`` random configurations (from
    ``rng``, default a fixed seed) projected onto ``f(q) = x`` — are traced in
    turn; seeds that lie on a traced component are skipped. ``x`` and the options
    are those of :func:`fttools.theory.manifolds.self_motion_manifolds`, which
    checks them; ``step`` is reduced below the neck of a manifold that pinches
    near a critical radius. With ``covering`` (and for every arm without the 3R
    closed form) the seeds are :func:`covering_seeds` instead of the closed
    form's — for a spatial arm :func:`sampled_seeds`, random starts — and the
    tracer then uses the arm's kinematics only.

    ``engine``: ``"numpy"`` the loop here (the reference), ``"compiled"`` the same
    continuation in :func:`fttools.engine.trace_kernel.trace_closed_curve` (a planar
    chain of up to :data:`~fttools.engine.chain.MAX_JOINTS` joints), ``"auto"`` (default)
    the compiled one where it applies. The curves differ by round-off.
    """
    engine = as_choice(engine, "engine", TRACE_ENGINES)
    rng = np.random.default_rng(0) if rng is None else rng
    if PLANAR_CHAIN in arm.capabilities:
        # Near a critical radius the manifolds pinch to a neck ~sqrt(distance) wide. (A
        # spatial arm's singular targets have no closed form: the step control below, on
        # the turn of the direction and the length of the correction, meets a neck there.)
        r = np.linalg.norm(arm.positioning_point(x))
        gap = float(np.min(np.abs(arm.critical_radii() - r))) / arm.reach
        step = min(step, 0.5 * np.sqrt(gap))
    seeds = _seeds(arm, x, rng, n_random_seeds, covering)
    remaining = np.ones(len(seeds), dtype=bool)
    curves = []
    while np.any(remaining):
        start = seeds[np.flatnonzero(remaining)[0]]
        poly = _trace_one(arm, x, start, step=step, max_length=max_length, engine=engine)
        delta = (poly[-1] - poly[0]) + wrap(poly[0] - poly[-1])
        winding = np.round(delta / (2 * np.pi)).astype(int)
        on_it = np.array([np.min(torus_distance(poly, s)) < 2 * step for s in seeds], dtype=bool)
        # The seed itself is on its curve, so every pass retires at least one seed.
        remaining &= ~on_it
        remaining[np.flatnonzero(np.all(seeds == start, axis=1))] = False
        curves.append(TracedCurve(poly, winding, _turning_points(arm, x, poly, winding)))
    return curves


def _trace_one(arm, x, start, *, step, max_length, engine, max_turn=_MAX_TURN):
    """The closed curve through ``start``, by the compiled tracer or the numpy loop."""
    if engine != "numpy":
        # Imported here: numba compiles the kernels on first use, not on import of fttools.
        from fttools.engine import trace_kernel
        from fttools.engine.chain import MAX_JOINTS

        if arm.n > MAX_JOINTS or PLANAR_CHAIN not in arm.capabilities:
            if engine == "compiled":
                raise ValueError(
                    f"the compiled tracer runs planar chains of at most {MAX_JOINTS} joints"
                )
            engine = "numpy"
    if engine == "numpy":
        (poly,) = _trace_curves(arm, x, start[None, :], step=step, max_length=max_length,
                                max_turn=max_turn)  # fmt: skip
        return poly
    poly, code = trace_kernel.trace_closed_curve(
        arm.links.astype(np.float64), arm.m, np.asarray(x, dtype=np.float64),
        np.array(start, dtype=np.float64), float(step), float(max_length), float(max_turn),
        _PROJECTION_TOL * arm.reach, _PROJECTION_ITERATIONS, _PROJECTION_RCOND,
    )  # fmt: skip
    if code == trace_kernel.TRACE_SINGULAR:
        raise SingularConfigurationError(_SINGULAR_MESSAGE.format(x=x.tolist()))
    if code == trace_kernel.TRACE_STALLED:
        raise SingularConfigurationError(_STALLED_MESSAGE.format(x=x.tolist()))
    if code == trace_kernel.TRACE_TOO_LONG:
        raise RuntimeError(_TOO_LONG_MESSAGE.format(x=x.tolist(), length=max_length, step=step))
    return poly


_SINGULAR_MESSAGE = (
    "the self-motion manifold of x = {x} passes near a singular configuration; cannot trace it"
)
_STALLED_MESSAGE = "tracing the self-motion manifold of x = {x} stalled (step below 1e-9)"
_TOO_LONG_MESSAGE = (
    "a self-motion curve of x = {x} did not close within length {length} (tracer step {step})"
)


def _trace_curves(arm, x, starts, *, step, max_length, max_turn=_MAX_TURN):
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
            raise SingularConfigurationError(_SINGULAR_MESSAGE.format(x=x.tolist()))
        turn = np.arccos(np.clip(np.sum(d_try * da, axis=-1), -1.0, 1.0))
        accept = ok & (turn <= max_turn)
        reject_rows = rows[~accept]
        h[reject_rows] *= 0.5
        if np.any(h[reject_rows] < 1e-9):
            raise SingularConfigurationError(_STALLED_MESSAGE.format(x=x.tolist()))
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
            raise RuntimeError(_TOO_LONG_MESSAGE.format(x=x.tolist(), length=max_length, step=step))
    return [np.array(p) for p in polylines]


def _turning_points(arm, x, poly, winding):
    """Refine sign changes of each null-vector component along a closed polyline."""
    # The curve is a cycle: vertex K (after the last) is vertex 0 shifted by the windings.
    K = len(poly)
    ext = np.vstack([poly, poly + 2 * np.pi * winding])
    v = _unit_null(arm, poly)
    # Orient the null vectors along the traversal, which the tracer followed.
    forward = ext[1 : K + 1] - poly
    v = np.where(np.sum(v * forward, axis=-1, keepdims=True) < 0, -v, v)
    out = []
    for i in range(arm.n):
        # A vertex on a turning point (the seed often is one: the covering's extrema) has a
        # component of round-off size and either sign: the bracket spans it, from the
        # nonzero vertex before to the one after (cyclically), so no change is missed.
        s = np.sign(v[:, i]) * (np.abs(v[:, i]) > _ZERO_COMPONENT)
        nz = np.flatnonzero(s)
        if nz.size < 2:
            # The component vanishes all along: the joint is constant on this curve (the
            # unit arm's q2, q3 at the workspace centre), every point an extremum. One
            # stands for them, so that the box holds the single angle.
            constant = np.ptp(ext[:K, i]) < _CONSTANT_JOINT
            out.append(poly[:1].copy() if constant else np.zeros((0, arm.n)))
            continue
        after = np.append(nz[1:], nz[0] + K)
        change = np.flatnonzero(s[nz] * s[after % K] < 0)
        if change.size == 0:
            out.append(np.zeros((0, arm.n)))
            continue
        a, b = ext[nz[change]], ext[after[change]]
        idx = nz[change]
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
        out.append(polish_extrema(arm, x, i + 1, pts))
    return tuple(out)


def polish_extrema(arm: PlanarArm, x, joint: int, q, *, max_iter: int = EXTREMUM_NEWTON_STEPS):
    """Newton on the square system of eqs. (8)–(9), ``f(q) = x`` and ``n_i(q) = 0``, from ``q``.

    The ``n`` equations (``m`` of the task, one null-vector component, the raw
    minors of :meth:`~fttools.model.arm.PlanarArm.null_vector`) in the ``n``
    joints have isolated solutions, the extremum configurations of joint ``i``;
    their Jacobian stacks ``J`` on the row ``∂n_i/∂q``
    (:meth:`~fttools.model.arm.PlanarArm.null_vector_derivative`). A row whose
    step is not defined (the stacked matrix singular) or that ends farther than
    :data:`EXTREMUM_TOL` from a solution keeps its starting point, which the
    bisection along the traced curve put on the solution already to its tolerance.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy.
    x : numpy.ndarray, shape (m,)
    joint : int
        The joint, numbered from 1.
    q : numpy.ndarray, shape (k, n)
        Starting configurations near solutions.

    Returns
    -------
    numpy.ndarray, shape (k, n)
    """
    q = np.array(q, dtype=np.float64).reshape(-1, arm.n)
    if not len(q):
        return q
    i = joint - 1
    start = q.copy()
    for _ in range(max_iter):
        F, A = _extremum_system(arm, x, i, q)
        det = np.linalg.det(A)
        ok = np.abs(det) > 0
        step = np.zeros_like(q)
        if np.any(ok):
            step[ok] = np.linalg.solve(A[ok], F[ok][..., None])[..., 0]
        q = q + step
    F, _ = _extremum_system(arm, x, i, q)
    good = np.max(np.abs(F), axis=-1) <= EXTREMUM_TOL * arm.reach**arm.m
    good &= np.linalg.norm(q - start, axis=-1) < 1e-4
    return np.where(good[:, None], q, start)


def _extremum_system(arm, x, i, q):
    """Residual ``[x − f(q); −n_i(q)]`` and its Jacobian ``[J; ∂n_i/∂q]``: the step is ``A⁻¹F``."""
    F = np.concatenate(
        [arm.task_error(x, q), -arm.null_vector(q, normalize=False)[..., i : i + 1]], axis=-1
    )
    A = np.concatenate([arm.jacob(q), arm.null_vector_derivative(q)[..., i : i + 1, :]], axis=-2)
    return F, A


def covering_seeds(arm: PlanarArm, x, *, slices: int = SEED_SLICES, grid: int = SEED_GRID):
    """Configurations on ``f(q) = x`` that meet every self-motion component (the tracer's seeds).

    A closed curve either takes every ``q₁`` or has a minimum and a maximum of
    ``q₁``. So the seeds are (a) the solutions in the slices ``q₁ = θ_k``
    (``slices`` angles evenly spaced over the circle; the other ``n − 1 = m``
    joints solve the square system ``f(q) = x`` by Newton) and (b) the
    extremum configurations of joint 1 (eqs. 8–9, Newton on ``f(q) = x``,
    ``n₁(q) = 0``). Both start from the regular grid of ``grid`` angles per joint
    (``grid**(n-1)`` starts per slice, ``grid**n`` for the extrema): a covering of
    the torus whose spacing, ``2π/grid``, is the scale of the Newton basins of a
    smooth curve's points. Completeness is checked by the tests (a finer
    covering finds no new component; every extremum of every joint lies on a
    traced component), not claimed.

    Returns
    -------
    numpy.ndarray, shape (k, n)
        Converged seeds (``‖x − f(q)‖ ≤ 1e-12 × reach``), angles wrapped.
    """
    x = np.asarray(x, dtype=np.float64)
    axis = np.linspace(-np.pi, np.pi, grid, endpoint=False) + np.pi / grid
    starts = np.stack(np.meshgrid(*[axis] * (arm.n - 1), indexing="ij"), -1).reshape(-1, arm.n - 1)
    thetas = np.linspace(-np.pi, np.pi, slices, endpoint=False)
    q = np.concatenate(
        [np.repeat(thetas, len(starts))[:, None], np.tile(starts, (slices, 1))], axis=-1
    )
    for _ in range(SEED_NEWTON_STEPS):
        A = arm.jacob(q)[..., :, 1:]
        det = np.linalg.det(A)
        ok = np.abs(det) > 1e-12 * arm.reach**arm.m
        step = np.zeros_like(q[:, 1:])
        step[ok] = np.linalg.solve(A[ok], arm.task_error(x, q[ok])[..., None])[..., 0]
        q[:, 1:] += np.clip(step, -1.0, 1.0)
    on_slice = q[np.linalg.norm(arm.task_error(x, q), axis=-1) <= 1e-12 * arm.reach]
    full = np.concatenate([np.repeat(axis, len(starts))[:, None], np.tile(starts, (grid, 1))], -1)
    for _ in range(SEED_NEWTON_STEPS):
        F, A = _extremum_system(arm, x, 0, full)
        ok = np.abs(np.linalg.det(A)) > 1e-12 * arm.reach ** (2 * arm.m)
        step = np.zeros_like(full)
        step[ok] = np.linalg.solve(A[ok], F[ok][..., None])[..., 0]
        full += np.clip(step, -1.0, 1.0)
    F, _ = _extremum_system(arm, x, 0, full)
    extrema = full[
        (np.linalg.norm(F[:, : arm.m], axis=-1) <= 1e-12 * arm.reach)
        & (np.abs(F[:, arm.m]) <= EXTREMUM_TOL * arm.reach**arm.m)
    ]
    seeds = wrap(np.concatenate([extrema, on_slice]))
    # Many starts converge to one solution: one copy each (a copy left at ±π is harmless).
    _, first = np.unique(np.round(seeds, 6), axis=0, return_index=True)
    return seeds[np.sort(first)]


def sampled_seeds(arm, x, *, count: int = SAMPLED_STARTS, rng: np.random.Generator):
    """Configurations on ``f(q) = x`` from ``count`` random starts: the seeds of a spatial arm.

    A grid covering (:func:`covering_seeds`) would take ``grid**(n − 1)`` starts a slice,
    46 656 for seven joints; instead the starts are uniform on the torus and each moves
    by Gauss–Newton steps ``J⁺ e``, clipped to :data:`SAMPLED_MAX_MOVE` a joint (a far
    start takes the long way in small moves, not one leap to anywhere). A component is
    found when one start lands on it; the tests check completeness with other starts.

    Returns
    -------
    numpy.ndarray, shape (k, n)
        The converged seeds (``‖x − f(q)‖ ≤ 1e-12 × reach``), angles wrapped, one copy each.
    """
    x = np.asarray(x, dtype=np.float64)
    q = rng.uniform(-np.pi, np.pi, size=(count, arm.n))
    for _ in range(SAMPLED_STEPS):
        error = arm.task_error(x, q)
        done = np.linalg.norm(error, axis=-1) <= 1e-12 * arm.reach
        if np.all(done):
            break
        G, ratio, _ = gram_inverse(arm.jacob(q), None, rcond=_PROJECTION_RCOND)
        step = (G @ error[..., None])[..., 0]
        step[(ratio < _PROJECTION_RCOND) | done] = 0.0
        q += np.clip(step, -SAMPLED_MAX_MOVE, SAMPLED_MAX_MOVE)
    ok = np.linalg.norm(arm.task_error(x, q), axis=-1) <= 1e-12 * arm.reach
    seeds = wrap(q[ok])
    _, first = np.unique(np.round(seeds, 6), axis=0, return_index=True)
    return seeds[np.sort(first)]


def _seeds(arm, x, rng, n_random, covering):
    seeds = []
    if CLOSED_FORM_3R in arm.capabilities and not covering:
        # Every component either has extrema of joint 1 or takes every q1, q1 = 0 included.
        seeds.append(extrema_3r(arm, x, 0))
        q, ok = inverse_kinematics_3r(arm, x, np.array([0.0]))
        seeds.append(q[ok])
    elif PLANAR_CHAIN in arm.capabilities:
        seeds.append(covering_seeds(arm, x))
    else:
        seeds.append(sampled_seeds(arm, x, rng=np.random.default_rng(SAMPLED_SEED)))
    if n_random:
        q0 = rng.uniform(-np.pi, np.pi, size=(n_random, arm.n))
        q, ok = project_to_target(arm, q0, x)
        seeds.append(q[ok])
    return np.vstack([s for s in seeds if len(s)])
