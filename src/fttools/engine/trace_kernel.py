"""The self-motion tracer of a planar chain, compiled: one closed curve from its seed (§III).

The same continuation as :func:`fttools.theory.tracing.trace_self_motion`'s numpy
loop (its reference, kept beside it), for one curve of a planar chain of ``n ≤ 7``
links with one degree of redundancy (``m = n − 1``: the position task of 3 links, the
pose task of 4):

* the unit null vector of ``J`` from its signed maximal minors,
  ``n_k = (−1)^k det(J without column k)`` (joints from 0), oriented along the
  previous direction;
* an RK4 step of length ``h`` along it, then Gauss–Newton ``q ← q + J⁺(x − f(q))`` back
  onto ``f(q) = x`` (:func:`~fttools.engine.chain.chain_solve` with ``L = I``, its
  singular rule at the projection's ``rcond``; at most ``max_iter`` steps, to
  ``tol``);
* the step is refused and halved where the projection did not converge, moved more
  than a quarter of ``h``, or turned the direction by more than ``max_turn``; grown by
  1.5 (to ``step``) where accepted;
* the curve closes once it is longer than three steps and back within ``1.01 step`` of
  its seed on the torus.

Codes: :data:`TRACE_CLOSED`, or the reason the trace stopped — a configuration
singular to :data:`SINGULAR_TRACE_RCOND`, a step below :data:`MIN_STEP`, a curve
longer than ``max_length`` — which the caller turns into its errors.
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine.chain import chain_kinematics, chain_solve, small_det
from fttools.engine.torus import wrap, wrapped_difference

__all__ = ["trace_closed_curve"]

#: The outcomes of :func:`trace_closed_curve`.
TRACE_CLOSED, TRACE_SINGULAR, TRACE_STALLED, TRACE_TOO_LONG = 0, 1, 2, 3
#: ``σ_min/σ_max`` below this at an accepted point: the curve passes a singularity.
SINGULAR_TRACE_RCOND = 1e-8
#: A step halved below this (in arc length) has stalled.
MIN_STEP = 1e-9


@numba.njit(cache=True, error_model="numpy")
def _unit_null(links, m, q, ref, x, J, M, work, out):
    """The unit null vector at ``q`` into ``out``, turned to agree with ``ref`` (if given)."""
    n = q.size
    chain_kinematics(links, q, m, x, J)
    norm = 0.0
    for k in range(n):
        c = 0
        for col in range(n):
            if col != k:
                for r in range(m):
                    M[r, c] = J[r, col]
                c += 1
        value = small_det(M, m, work)
        out[k] = value if k % 2 == 0 else -value
        norm += out[k] * out[k]
    norm = np.sqrt(norm)
    if norm > 0.0:
        for k in range(n):
            out[k] /= norm
    dot = 0.0
    for k in range(n):
        dot += out[k] * ref[k]
    if dot < 0.0:
        for k in range(n):
            out[k] = -out[k]


@numba.njit(cache=True, error_model="numpy")
def _project(links, m, q, target, tol, max_iter, rcond, x, J, eye, e, B, V, h, w):
    """Gauss–Newton onto ``f(q) = target`` in place; whether ``‖target − f(q)‖ ≤ tol``."""
    n = q.size
    for iteration in range(max_iter + 1):
        chain_kinematics(links, q, m, x, J)
        error = 0.0
        for r in range(m):
            d = target[r] - x[r]
            if r == 2:
                d = wrap(d)
            e[r] = d
            error += d * d
        if np.sqrt(error) <= tol:
            return True
        if iteration == max_iter:
            return False
        _, singular = chain_solve(J, eye, e, rcond, B, V, h, w)
        if singular:
            # No step where J⁺ is undefined: the row stays put, unconverged, as in numpy.
            continue
        for k in range(n):
            q[k] += h[k]
    return False


@numba.njit(cache=True, error_model="numpy")
def trace_closed_curve(
    links, m, target, start, step, max_length, max_turn, tol, max_iter, rcond
):  # fmt: skip
    """The closed self-motion curve of ``target`` through ``start``: ``(polyline, code)``.

    ``polyline`` ``(K, n)``: the accepted points from ``start`` on (continuous angles).
    ``tol`` (absolute), ``max_iter`` and ``rcond`` are the projection's.
    """
    n = start.size
    x = np.empty(m)
    J = np.empty((m, n))
    M = np.empty((m, m))
    work = np.empty((m, m))
    eye = np.eye(n)
    e = np.empty(m)
    B = np.empty((n, m))
    V = np.empty((m, m))
    hvec = np.empty(n)
    w = np.empty(m)
    q = start.copy()
    direction = np.empty(n)
    zero = np.zeros(n)
    _unit_null(links, m, q, zero, x, J, M, work, direction)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    stage = np.empty(n)
    q_try = np.empty(n)
    d_try = np.empty(n)
    capacity = 1024
    poly = np.empty((capacity, n))
    poly[0] = start
    count = 1
    h = step
    length = 0.0
    while True:
        _unit_null(links, m, q, direction, x, J, M, work, k1)
        for k in range(n):
            stage[k] = q[k] + 0.5 * h * k1[k]
        _unit_null(links, m, stage, direction, x, J, M, work, k2)
        for k in range(n):
            stage[k] = q[k] + 0.5 * h * k2[k]
        _unit_null(links, m, stage, direction, x, J, M, work, k3)
        for k in range(n):
            stage[k] = q[k] + h * k3[k]
        _unit_null(links, m, stage, direction, x, J, M, work, k4)
        for k in range(n):
            q_try[k] = q[k] + h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
            stage[k] = q_try[k]  # the prediction, for the correction's length
        ok = _project(links, m, q_try, target, tol, max_iter, rcond, x, J, eye, e, B, V, hvec, w)
        # A correction much longer than the step means the projection landed elsewhere
        # on the manifold (e.g. across a pinch): refuse the step and shrink it.
        moved = 0.0
        for k in range(n):
            moved += (q_try[k] - stage[k]) ** 2
        ok = ok and np.sqrt(moved) <= 0.25 * h
        _unit_null(links, m, q_try, direction, x, J, M, work, d_try)
        _, singular = chain_solve(J, eye, e, SINGULAR_TRACE_RCOND, B, V, hvec, w)
        if singular:
            return poly[:count].copy(), TRACE_SINGULAR
        dot = 0.0
        for k in range(n):
            dot += d_try[k] * direction[k]
        turn = np.arccos(min(max(dot, -1.0), 1.0))
        if not (ok and turn <= max_turn):
            h *= 0.5
            if h < MIN_STEP:
                return poly[:count].copy(), TRACE_STALLED
            continue
        advance = 0.0
        for k in range(n):
            advance += (q_try[k] - q[k]) ** 2
            q[k] = q_try[k]
            direction[k] = d_try[k]
        length += np.sqrt(advance)
        h = min(step, h * 1.5)
        if count == capacity:
            grown = np.empty((2 * capacity, n))
            grown[:count] = poly
            poly = grown
            capacity *= 2
        poly[count] = q
        count += 1
        if length > 3.0 * step:
            gap = 0.0
            for k in range(n):
                gap += wrapped_difference(q[k] - start[k]) ** 2
            if np.sqrt(gap) < 1.01 * step:
                return poly[:count].copy(), TRACE_CLOSED
        if length > max_length:
            return poly[:count].copy(), TRACE_TOO_LONG
