"""Compiled kernel: the healthy paths of the 3R arm (numba).

The nominal trajectories of §V — ``dq/ds = G(q) (x_d − x_0)`` from every start
configuration of a sweep, reported at evenly spaced ``s`` (eqs. 5–6 along the
straight task-space line) — are most of a sweep's work. The batched numpy
integrator (:func:`fttools.ode.integrate_at`) cannot get much faster: six sines
and cosines per evaluation are half of its time, every operation allocates,
and the rows that need many steps (those that pass near a singular
configuration) leave the batch small and the per-call overhead large.

:func:`planar_paths` integrates the trajectories compiled, :data:`_LANES` side
by side, each lane taking the next trajectory as soon as its own ends (so the
rows that need many steps never leave the others waiting), with the same
Dormand–Prince 5(4) tableau, error norm, initial step, step-size control,
landing on the output times and handling of singular stages as
:func:`fttools.ode.integrate_at` (all constants read from :mod:`fttools.ode`),
on an augmented state without trigonometry: besides ``q`` it carries the
cosines and sines of the absolute link angles ``θ_k = q_1 + … + q_k``, which
move by ``d(cos θ_k)/ds = −ω_k sin θ_k`` and ``d(sin θ_k)/ds = ω_k cos θ_k``
(``ω_k = q̇_1 + … + q̇_k``), so that the Jacobian costs products and sums only.
The exact solution keeps them equal to ``cos`` and ``sin`` of ``q``; all nine
components are in the error control, so the integrated ones stay within the
integration error of each other. The tests bound the error of the paths
against a tight DOP853 solution and compare them with the numpy engine.

The kernel is compiled on first use and cached on disk by numba.
"""

from __future__ import annotations

import numba
import numpy as np

from . import ode

__all__ = ["planar_paths"]

#: The ragged tableau of :mod:`fttools.ode` as a square array (zeros above the
#: diagonal), as the compiled code needs it.
_A = np.zeros((len(ode.A), len(ode.A)))
for _s, _row in enumerate(ode.A):
    _A[_s, : len(_row)] = _row
_B = np.asarray(ode.B, dtype=np.float64)
_E = np.asarray(ode.E, dtype=np.float64)
#: The nonzero weights, in order: fttools.ode skips the zeros in these two sums.
_B_TERMS = np.flatnonzero(_B)
_E_TERMS = np.flatnonzero(_E)
_STAGES = len(ode.A)
#: The kernel is written out for the 3R arm: three joint angles, plus the cosines
#: and sines of the three absolute link angles in the state.
_JOINTS = 3
_DIM = 3 * _JOINTS
_SAFETY = float(ode.SAFETY)
_ERROR_EXPONENT = float(ode.ERROR_EXPONENT)
_MIN_FACTOR = float(ode.MIN_FACTOR)
_MAX_FACTOR = float(ode.MAX_FACTOR)
_BAD_STAGE_FACTOR = float(ode.BAD_STAGE_FACTOR)
_MIN_BAD_STEP = float(ode.MIN_BAD_STEP)
_MIN_STEP = float(ode.MIN_STEP)


#: Trajectories integrated side by side in one compiled loop. One trajectory's
#: stages form a long chain of dependent operations; several independent ones
#: interleaved keep the processor's pipelines full (and the stage sums run over
#: the lanes, which the compiler vectorises).
_LANES = 8


@numba.njit(cache=True, inline="always", error_model="numpy")
def _field_lane(links, L, Y, D, rcond, F, s, lane):
    """The augmented field of a 3R arm for lane ``lane`` of ``Y`` into ``F[s, :, lane]``.

    ``Y`` holds states ``[q, cos θ, sin θ]`` lane by lane (shape ``(9, lanes)``),
    ``D`` the directions ``d``. The field is ``[v, −ω sin θ, ω cos θ]`` with
    ``v = G d`` (zero where singular) and ``ω_k = v_1 + … + v_k``, the rate of
    the absolute link angle ``θ_k``. ``v`` by the operations of
    :func:`fttools.field.planar_solve_links`, written out for three joints
    (scalars in registers; loops over small arrays were nine times slower):
    Jacobian rows ``a, b`` in closed form, the columns of ``J L`` (``L`` the
    Cholesky factor of ``W⁻¹``; the identity, exactly, for the pseudoinverse),
    the 2×2 Gram matrix and its Cauchy–Binet determinant, and the singular rule
    ``σ_min/σ_max = √det/λ_max < rcond`` squared. Returns True where singular.
    """
    b2 = links[2] * Y[5, lane]
    a2 = -links[2] * Y[8, lane]
    a1 = -links[1] * Y[7, lane] + a2
    b1 = links[1] * Y[4, lane] + b2
    a0 = -links[0] * Y[6, lane] + a1
    b0 = links[0] * Y[3, lane] + b1
    a0, a1, a2 = (
        a0 * L[0, 0] + a1 * L[1, 0] + a2 * L[2, 0],
        a1 * L[1, 1] + a2 * L[2, 1],
        a2 * L[2, 2],
    )
    b0, b1, b2 = (
        b0 * L[0, 0] + b1 * L[1, 0] + b2 * L[2, 0],
        b1 * L[1, 1] + b2 * L[2, 1],
        b2 * L[2, 2],
    )
    aa = a0 * a0 + a1 * a1 + a2 * a2
    bb = b0 * b0 + b1 * b1 + b2 * b2
    ab = a0 * b0 + a1 * b1 + a2 * b2
    m01 = a0 * b1 - a1 * b0
    m02 = a0 * b2 - a2 * b0
    m12 = a1 * b2 - a2 * b1
    det = m01 * m01 + m02 * m02 + m12 * m12
    half_trace = 0.5 * (aa + bb)
    lam_max = half_trace + np.sqrt(max(half_trace * half_trace - det, 0.0))
    bad = not (det >= rcond * rcond * lam_max * lam_max) or not (lam_max > 0.0)
    inverse = 0.0 if bad else 1.0 / det
    y0 = (bb * D[0, lane] - ab * D[1, lane]) * inverse
    y1 = (aa * D[1, lane] - ab * D[0, lane]) * inverse
    u0 = a0 * y0 + b0 * y1
    u1 = a1 * y0 + b1 * y1
    u2 = a2 * y0 + b2 * y1
    v0 = L[0, 0] * u0
    v1 = L[1, 0] * u0 + L[1, 1] * u1
    v2 = L[2, 0] * u0 + L[2, 1] * u1 + L[2, 2] * u2
    F[s, 0, lane] = v0
    F[s, 1, lane] = v1
    F[s, 2, lane] = v2
    omega = v0
    F[s, 3, lane] = -omega * Y[6, lane]
    F[s, 6, lane] = omega * Y[3, lane]
    omega += v1
    F[s, 4, lane] = -omega * Y[7, lane]
    F[s, 7, lane] = omega * Y[4, lane]
    omega += v2
    F[s, 5, lane] = -omega * Y[8, lane]
    F[s, 8, lane] = omega * Y[5, lane]
    return bad


@numba.njit(cache=True, error_model="numpy")
def _lane_start(links, L, q0, d, t_out, rtol, atol, rcond, r, lane, Y, D, K, work, out):
    """Put trajectory ``r`` into ``lane``: its state, first stage and first step.

    Returns the first step length, or −1 if its start is singular (then its
    outputs are filled in and the lane stays free).
    """
    theta = 0.0
    for k in range(_JOINTS):
        Y[k, lane] = q0[r, k]
        theta += q0[r, k]
        Y[_JOINTS + k, lane] = np.cos(theta)
        Y[2 * _JOINTS + k, lane] = np.sin(theta)
        out[r, 0, k] = q0[r, k]
    D[0, lane] = d[r, 0]
    D[1, lane] = d[r, 1]
    if _field_lane(links, L, Y, D, rcond, K, 0, lane):
        for i in range(1, t_out.shape[0]):
            for k in range(_JOINTS):
                out[r, i, k] = q0[r, k]
        return -1.0
    # Hairer's starting step, as ode._initial_step.
    d0 = 0.0
    d1 = 0.0
    for j in range(_DIM):
        scale = atol + rtol * abs(Y[j, lane])
        d0 += (Y[j, lane] / scale) ** 2
        d1 += (K[0, j, lane] / scale) ** 2
    d0 = np.sqrt(d0 / _DIM)
    d1 = np.sqrt(d1 / _DIM)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / max(d1, 1e-300)
    for j in range(_DIM):
        work[j, lane] = Y[j, lane] + h0 * K[0, j, lane]
    _field_lane(links, L, work, D, rcond, K, _STAGES, lane)
    d2 = 0.0
    for j in range(_DIM):
        scale = atol + rtol * abs(Y[j, lane])
        d2 += ((K[_STAGES, j, lane] - K[0, j, lane]) / scale) ** 2
    d2 = np.sqrt(d2 / _DIM) / h0
    dmax = max(d1, d2)
    h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** 0.2
    return min(min(100 * h0, h1), t_out[1] - t_out[0])


@numba.njit(cache=True, inline="always", error_model="numpy")
def _refill(links, L, q0, d, t_out, rtol, atol, rcond, following, lane,
            Y, D, K, work, out, stop, row, h, t, nxt, nsteps):  # fmt: skip
    """Give ``lane`` the next trajectory from ``following`` on; returns the new ``following``.

    Trajectories with a singular start are finished on the way; with none
    left the lane goes idle (``row[lane] = −1``).
    """
    while following < q0.shape[0]:
        r = following
        following += 1
        h0 = _lane_start(links, L, q0, d, t_out, rtol, atol, rcond, r, lane, Y, D, K, work, out)
        if h0 < 0.0:
            stop[r] = 0
            continue
        row[lane] = r
        h[lane] = h0
        t[lane] = t_out[0]
        nxt[lane] = 1
        nsteps[lane] = 0
        return following
    row[lane] = -1
    return following


@numba.njit(cache=True, inline="always", error_model="numpy")
def _weighted_sum(weights, terms, K, out):
    """``out = Σ weights[i] K[i]`` over ``terms`` (the nonzero weights), in their order."""
    first = terms[0]
    for j in range(out.shape[0]):
        for lane in range(out.shape[1]):
            out[j, lane] = weights[first] * K[first, j, lane]
        for i in terms[1:]:
            for lane in range(out.shape[1]):
                out[j, lane] += weights[i] * K[i, j, lane]


@numba.njit(cache=True, error_model="numpy")
def _integrate_lanes(links, L, q0, d, t_out, rtol, atol, rcond, max_steps, out, stop):
    """Every trajectory of :func:`planar_paths`, :data:`_LANES` at a time, refilled as they end."""
    W = _LANES
    k_out = t_out.shape[0]
    Y = np.zeros((_DIM, W))
    Y[3, :] = 1.0  # a harmless state for an idle lane
    D = np.zeros((2, W))
    K = np.zeros((_STAGES + 1, _DIM, W))
    stage = np.zeros((_DIM, W))
    y_new = np.zeros((_DIM, W))
    comb = np.zeros((_DIM, W))
    row = np.full(W, -1)
    h = np.zeros(W)
    h_try = np.zeros(W)
    t = np.zeros(W)
    nxt = np.ones(W, dtype=np.int64)
    nsteps = np.zeros(W, dtype=np.int64)
    failed = np.zeros(W, dtype=np.bool_)
    following = 0
    for lane in range(W):
        following = _refill(links, L, q0, d, t_out, rtol, atol, rcond, following, lane,
                            Y, D, K, stage, out, stop, row, h, t, nxt, nsteps)  # fmt: skip
    live = 0
    for lane in range(W):
        live += row[lane] >= 0
    while live > 0:
        for lane in range(W):
            h_try[lane] = min(h[lane], t_out[nxt[lane]] - t[lane]) if row[lane] >= 0 else 0.0
            failed[lane] = False
        for s in range(1, _STAGES):
            for j in range(_DIM):
                for lane in range(W):
                    comb[j, lane] = _A[s, 0] * K[0, j, lane]
                for i in range(1, s):
                    for lane in range(W):
                        comb[j, lane] += _A[s, i] * K[i, j, lane]
                for lane in range(W):
                    stage[j, lane] = Y[j, lane] + h_try[lane] * comb[j, lane]
            for lane in range(W):
                failed[lane] |= _field_lane(links, L, stage, D, rcond, K, s, lane)
        _weighted_sum(_B, _B_TERMS, K, comb)
        for j in range(_DIM):
            for lane in range(W):
                y_new[j, lane] = Y[j, lane] + h_try[lane] * comb[j, lane]
        for lane in range(W):
            failed[lane] |= _field_lane(links, L, y_new, D, rcond, K, _STAGES, lane)
        _weighted_sum(_E, _E_TERMS, K, comb)
        for lane in range(W):
            r = row[lane]
            if r < 0:
                continue
            total = 0.0
            for j in range(_DIM):
                scale = atol + rtol * max(abs(Y[j, lane]), abs(y_new[j, lane]))
                total += (h_try[lane] * comb[j, lane] / scale) ** 2
            err_norm = np.sqrt(total / _DIM)
            accept = err_norm <= 1.0 and not failed[lane]
            landed = accept and h_try[lane] >= t_out[nxt[lane]] - t[lane]
            if landed:
                t[lane] = t_out[nxt[lane]]
            elif accept:
                t[lane] = t[lane] + h_try[lane]
            if accept:
                for j in range(_DIM):
                    Y[j, lane] = y_new[j, lane]
                    K[0, j, lane] = K[_STAGES, j, lane]
                nsteps[lane] += 1
            if not (accept and h_try[lane] < h[lane]):
                if failed[lane]:
                    factor = _BAD_STAGE_FACTOR
                else:
                    if err_norm == 0.0:
                        factor = _MAX_FACTOR
                    else:
                        factor = _SAFETY * err_norm**_ERROR_EXPONENT
                    factor = min(max(factor, _MIN_FACTOR), _MAX_FACTOR)
                    if not accept:
                        factor = min(factor, 1.0)
                h[lane] = h_try[lane] * factor
            if landed:
                for k in range(_JOINTS):
                    out[r, nxt[lane], k] = Y[k, lane]
                nxt[lane] += 1
            stopped = (
                (failed[lane] and h_try[lane] < _MIN_BAD_STEP)
                or nsteps[lane] >= max_steps
                or h_try[lane] < _MIN_STEP
            )
            if not (stopped or nxt[lane] >= k_out):
                continue
            if stopped and nxt[lane] < k_out:
                stop[r] = nxt[lane]
                for i in range(nxt[lane], k_out):
                    for k in range(_JOINTS):
                        out[r, i, k] = out[r, nxt[lane] - 1, k]
            else:
                stop[r] = -1
            following = _refill(links, L, q0, d, t_out, rtol, atol, rcond, following, lane,
                                Y, D, K, stage, out, stop, row, h, t, nxt, nsteps)  # fmt: skip
            live -= row[lane] < 0


#: Below this size the correction's change of an absolute angle is rotated in by
#: its Taylor series (error ``δ⁶/720 < 1e-26``), not by two more trigonometric calls.
_SMALL_ROTATION = 1e-4


@numba.njit(cache=True, inline="always", error_model="numpy")
def _rotate(c, s, delta):
    """``(cos, sin)`` of ``θ + δ`` from those of ``θ``."""
    if abs(delta) < _SMALL_ROTATION:
        d2 = delta * delta
        cd = 1.0 - 0.5 * d2 + d2 * d2 / 24.0
        sd = delta * (1.0 - d2 / 6.0 + d2 * d2 / 120.0)
    else:
        cd = np.cos(delta)
        sd = np.sin(delta)
    return c * cd - s * sd, s * cd + c * sd


@numba.njit(cache=True, error_model="numpy")
def _correct(links, L, q, line, rcond, y, f, e, x):
    """One Gauss–Newton step of ``q`` onto ``f(q) = line`` in place, and ``x = f(q)`` after it.

    The step is ``G (line − f(q))`` with the inverse of the field (the minimum-norm
    one: no self-motion), skipped where ``J`` is singular. ``y`` (9, 1), ``f``
    (1, 9, 1) and ``e`` (2, 1) are scratch in the lane layout of :func:`_field_lane`.
    """
    theta = 0.0
    for k in range(_JOINTS):
        theta += q[k]
        y[_JOINTS + k, 0] = np.cos(theta)
        y[2 * _JOINTS + k, 0] = np.sin(theta)
    e[0, 0] = line[0]
    e[1, 0] = line[1]
    for k in range(_JOINTS):
        e[0, 0] -= links[k] * y[_JOINTS + k, 0]
        e[1, 0] -= links[k] * y[2 * _JOINTS + k, 0]
    if not _field_lane(links, L, y, e, rcond, f, 0, 0):
        delta = 0.0
        for k in range(_JOINTS):
            q[k] += f[0, k, 0]
            delta += f[0, k, 0]
            c, s = _rotate(y[_JOINTS + k, 0], y[2 * _JOINTS + k, 0], delta)
            y[_JOINTS + k, 0] = c
            y[2 * _JOINTS + k, 0] = s
    x[0] = 0.0
    x[1] = 0.0
    for k in range(_JOINTS):
        x[0] += links[k] * y[_JOINTS + k, 0]
        x[1] += links[k] * y[2 * _JOINTS + k, 0]


@numba.njit(cache=True, error_model="numpy")
def _paths(links, L, q0, x0, d, t_out, rtol, atol, rcond, max_steps, Y, X, stop):
    _integrate_lanes(links, L, q0, d, t_out, rtol, atol, rcond, max_steps, Y, stop)
    y = np.empty((_DIM, 1))
    f = np.empty((1, _DIM, 1))
    line = np.empty(2)
    e = np.empty((2, 1))
    for r in range(q0.shape[0]):
        reached = t_out.shape[0] if stop[r] < 0 else stop[r]
        for i in range(t_out.shape[0]):
            if reached == 0:  # a singular start: the path is its start
                X[r, i, 0] = x0[r, 0]
                X[r, i, 1] = x0[r, 1]
            elif i < reached:
                line[0] = x0[r, 0] + t_out[i] * d[r, 0]
                line[1] = x0[r, 1] + t_out[i] * d[r, 1]
                _correct(links, L, Y[r, i], line, rcond, y, f, e, X[r, i])
            else:  # unreached: a repeat of the last sample reached
                for j in range(_JOINTS):
                    Y[r, i, j] = Y[r, reached - 1, j]
                X[r, i, 0] = X[r, reached - 1, 0]
                X[r, i, 1] = X[r, reached - 1, 1]


def planar_paths(links, cholesky, q0, x0, d, t_out, *, rtol, atol, rcond, max_steps=100_000):
    """The healthy paths ``dq/ds = G(q) d`` of a planar 3R arm at ``t_out``, compiled.

    What :func:`fttools.motion.healthy_motion` computes for the 3R arm: the
    integration of :func:`fttools.ode.integrate_at` (on the augmented state of
    the module docstring), then at every sample reached one Gauss–Newton step
    ``q ← q + G (x(s) − f(q))`` onto the line ``x(s) = x_0 + s d`` (skipped where
    ``J`` is singular), and the positions ``f(q)`` after it.

    Parameters
    ----------
    links : array_like, shape (3,)
    cholesky : numpy.ndarray, shape (3, 3), or None
        Cholesky factor of ``W⁻¹`` (``None``: the pseudoinverse).
    q0 : array_like, shape (N, 3)
        Start configurations.
    x0 : array_like, shape (N, 2)
        Their positions ``f(q0)``, the start of each line.
    d : array_like, shape (N, 2)
        The constant task-space direction of each row (``x_d − x_0``).
    t_out : array_like, shape (K,)
        Increasing output values of the path parameter, ``K >= 2``.
    rtol, atol : float
        Tolerances of the local error (:func:`fttools.ode.error_norm`).
    rcond : float
        The singular rule of :class:`fttools.field.VelocityField`.
    max_steps : int, optional
        A row that takes this many accepted steps stops like a singular one.

    Returns
    -------
    Y : numpy.ndarray, shape (N, K, 3)
        The corrected configurations.
    X : numpy.ndarray, shape (N, K, 2)
        ``f(Y)``.
    stop_index : numpy.ndarray of int, shape (N,)
        As :func:`fttools.ode.integrate_at`: the first sample a row did not
        reach (it and the later ones repeat the last one reached), −1 if it
        reached all.

    Raises
    ------
    ValueError
        For an arm without three joints.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.compiled import planar_paths
    >>> arm, q0 = PlanarArm(), np.array([[0.1, 0.8, 0.3], [0.0, 0.0, 0.0]])
    >>> x0 = arm.fkine(q0)
    >>> s = np.linspace(0.0, 1.0, 5)
    >>> Y, X, stop = planar_paths(arm.links, None, q0, x0, paper.XD - x0, s,
    ...                           rtol=1e-9, atol=1e-11, rcond=1e-4)
    >>> stop.tolist()  # the second start is singular (the arm stretched out)
    [-1, 0]
    >>> line = x0[0] + s[:, None] * (paper.XD - x0[0])
    >>> bool(np.allclose(X[0], line, rtol=0, atol=1e-15) and np.allclose(arm.fkine(Y[0]), X[0]))
    True
    """
    q0 = np.ascontiguousarray(q0, dtype=np.float64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    d = np.ascontiguousarray(d, dtype=np.float64)
    t_out = np.ascontiguousarray(t_out, dtype=np.float64)
    links = np.ascontiguousarray(links, dtype=np.float64)
    N, n = q0.shape
    if n != 3 or links.shape != (3,):
        raise ValueError(f"planar_paths is written for three joints; got {n}")
    L = np.ascontiguousarray(np.eye(3) if cholesky is None else cholesky, dtype=np.float64)
    Y = np.empty((N, t_out.size, n))
    X = np.empty((N, t_out.size, 2))
    stop = np.empty(N, dtype=np.int64)
    _paths(links, L, q0, x0, d, t_out, float(rtol), float(atol), float(rcond),
           int(max_steps), Y, X, stop)  # fmt: skip
    return Y, X, stop
