"""Compiled kernel: the healthy paths of the 3R arm, one trajectory at a time (numba).

The nominal trajectories of §V — ``dq/ds = G(q) (x_d − x_0)`` from every start
configuration of a sweep, reported at evenly spaced ``s`` (eqs. 5–6 along the
straight task-space line) — are most of a sweep's work. The batched numpy
integrator (:func:`fttools.ode.integrate_at`) cannot get much faster: six sines
and cosines per evaluation are half of its time, every operation allocates,
and the rows that need many steps (those that pass near a singular
configuration) leave the batch small and the per-call overhead large.

:func:`planar_paths` integrates each trajectory alone, compiled, with the same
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


@numba.njit(cache=True, inline="always", error_model="numpy")
def _field(links, L, y, d, rcond, f, row):
    """The augmented field of a 3R arm at ``y = [q, cos θ, sin θ]`` into ``f[row]``.

    Returns True where ``J`` is singular.

    ``f = [v, −ω sin θ, ω cos θ]`` with ``v = G d`` (zero if singular) and
    ``ω_k = v_1 + … + v_k``, the rate of the absolute link angle ``θ_k``. ``v``
    by the operations of :func:`fttools.field.planar_solve_links`, written out
    for three joints (scalars stay in registers; loops over arrays were nine
    times slower): Jacobian rows ``a, b`` in closed form, the columns of
    ``J L`` (``L`` the Cholesky factor of ``W⁻¹``; the identity, exactly, for
    the pseudoinverse), 2×2 Gram matrix, Cauchy–Binet determinant.
    """
    b2 = links[2] * y[5]
    a2 = -links[2] * y[8]
    a1 = -links[1] * y[7] + a2
    b1 = links[1] * y[4] + b2
    a0 = -links[0] * y[6] + a1
    b0 = links[0] * y[3] + b1
    # Columns of J L (L lower triangular).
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
    # σ_min/σ_max = √det / λ_max < rcond, squared: no square root, no division.
    bad = not (det >= rcond * rcond * lam_max * lam_max) or not (lam_max > 0.0)
    if bad:
        v0 = v1 = v2 = 0.0
    else:
        inverse = 1.0 / det
        y0 = (bb * d[0] - ab * d[1]) * inverse
        y1 = (aa * d[1] - ab * d[0]) * inverse
        u0 = a0 * y0 + b0 * y1
        u1 = a1 * y0 + b1 * y1
        u2 = a2 * y0 + b2 * y1
        v0 = L[0, 0] * u0
        v1 = L[1, 0] * u0 + L[1, 1] * u1
        v2 = L[2, 0] * u0 + L[2, 1] * u1 + L[2, 2] * u2
    f[row, 0] = v0
    f[row, 1] = v1
    f[row, 2] = v2
    omega = v0
    f[row, 3] = -omega * y[6]
    f[row, 6] = omega * y[3]
    omega += v1
    f[row, 4] = -omega * y[7]
    f[row, 7] = omega * y[4]
    omega += v2
    f[row, 5] = -omega * y[8]
    f[row, 8] = omega * y[5]
    return bad


@numba.njit(cache=True, inline="always", error_model="numpy")
def _error_norm(err, y, y_new, rtol, atol):
    total = 0.0
    for k in range(_DIM):
        scale = atol + rtol * max(abs(y[k]), abs(y_new[k]))
        total += (err[k] / scale) ** 2
    return np.sqrt(total / _DIM)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _synchronise(y, n):
    """Set the cosines and sines in ``y = [q, cos θ, sin θ]`` from ``q`` itself."""
    theta = 0.0
    for k in range(n):
        theta += y[k]
        y[n + k] = np.cos(theta)
        y[2 * n + k] = np.sin(theta)


@numba.njit(cache=True, error_model="numpy")
def _path(links, L, q0, d, t_out, rtol, atol, rcond, max_steps, Y):
    """One trajectory of :func:`planar_paths`; returns its stop index (−1: reached all)."""
    n = _JOINTS
    dim = _DIM
    k_out = t_out.shape[0]
    K = np.empty((_STAGES + 1, dim))
    y = np.empty(dim)
    y_new = np.empty(dim)
    stage = np.empty(dim)
    err = np.empty(dim)
    comb = np.empty(dim)
    f1 = np.empty((1, dim))
    for j in range(n):
        y[j] = q0[j]
        Y[0, j] = q0[j]
    _synchronise(y, n)
    if _field(links, L, y, d, rcond, K, 0):
        for i in range(1, k_out):
            for j in range(n):
                Y[i, j] = y[j]
        return 0
    # Hairer's starting step, as ode._initial_step.
    d0 = 0.0
    d1 = 0.0
    for j in range(dim):
        scale = atol + rtol * abs(y[j])
        d0 += (y[j] / scale) ** 2
        d1 += (K[0, j] / scale) ** 2
    d0 = np.sqrt(d0 / dim)
    d1 = np.sqrt(d1 / dim)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / max(d1, 1e-300)
    for j in range(dim):
        stage[j] = y[j] + h0 * K[0, j]
    _field(links, L, stage, d, rcond, f1, 0)
    d2 = 0.0
    for j in range(dim):
        scale = atol + rtol * abs(y[j])
        d2 += ((f1[0, j] - K[0, j]) / scale) ** 2
    d2 = np.sqrt(d2 / dim) / h0
    dmax = max(d1, d2)
    h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** 0.2
    h = min(100 * h0, h1)
    h = min(h, t_out[1] - t_out[0])
    t = t_out[0]
    nxt = 1
    nsteps = 0
    while True:
        h_try = min(h, t_out[nxt] - t)
        failed = False
        # Stage sums term by term in the order of the tableau, as fttools.ode adds
        # them; the inner loops run over the state, which the compiler vectorises.
        for s in range(1, _STAGES):
            for j in range(dim):
                comb[j] = _A[s, 0] * K[0, j]
            for i in range(1, s):
                for j in range(dim):
                    comb[j] += _A[s, i] * K[i, j]
            for j in range(dim):
                stage[j] = y[j] + h_try * comb[j]
            failed |= _field(links, L, stage, d, rcond, K, s)
        for j in range(dim):
            comb[j] = _B[_B_TERMS[0]] * K[_B_TERMS[0], j]
        for i in _B_TERMS[1:]:
            for j in range(dim):
                comb[j] += _B[i] * K[i, j]
        for j in range(dim):
            y_new[j] = y[j] + h_try * comb[j]
        failed |= _field(links, L, y_new, d, rcond, K, _STAGES)
        for j in range(dim):
            comb[j] = _E[_E_TERMS[0]] * K[_E_TERMS[0], j]
        for i in _E_TERMS[1:]:
            for j in range(dim):
                comb[j] += _E[i] * K[i, j]
        for j in range(dim):
            err[j] = h_try * comb[j]
        err_norm = _error_norm(err, y, y_new, rtol, atol)
        accept = err_norm <= 1.0 and not failed
        landed = accept and h_try >= t_out[nxt] - t
        if landed:
            t = t_out[nxt]
        elif accept:
            t = t + h_try
        if accept:
            for j in range(dim):
                y[j] = y_new[j]
                K[0, j] = K[_STAGES, j]
            nsteps += 1
        # A step shortened to land and accepted keeps h (as ode.integrate_at); else the
        # factor of ode.step_factor, or ode.integrate_at's for a bad stage.
        if not (accept and h_try < h):
            if failed:
                factor = _BAD_STAGE_FACTOR
            else:
                if err_norm == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = _SAFETY * err_norm**_ERROR_EXPONENT
                factor = min(max(factor, _MIN_FACTOR), _MAX_FACTOR)
                if not accept:
                    factor = min(factor, 1.0)
            h = h_try * factor
        if landed:
            for j in range(n):
                Y[nxt, j] = y[j]
            nxt += 1
        stopped = (failed and h_try < _MIN_BAD_STEP) or nsteps >= max_steps or h_try < _MIN_STEP
        if stopped and nxt < k_out:
            for i in range(nxt, k_out):
                for j in range(n):
                    Y[i, j] = Y[nxt - 1, j]
            return nxt
        if stopped or nxt >= k_out:
            return -1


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
    one: no self-motion), skipped where ``J`` is singular. ``y``, ``f`` and ``e``
    are scratch.
    """
    theta = 0.0
    for k in range(_JOINTS):
        theta += q[k]
        y[_JOINTS + k] = np.cos(theta)
        y[2 * _JOINTS + k] = np.sin(theta)
    ex = line[0]
    ey = line[1]
    for k in range(_JOINTS):
        ex -= links[k] * y[_JOINTS + k]
        ey -= links[k] * y[2 * _JOINTS + k]
    e[0] = ex
    e[1] = ey
    if not _field(links, L, y, e, rcond, f, 0):
        delta = 0.0
        for k in range(_JOINTS):
            q[k] += f[0, k]
            delta += f[0, k]
            c, s = _rotate(y[_JOINTS + k], y[2 * _JOINTS + k], delta)
            y[_JOINTS + k] = c
            y[2 * _JOINTS + k] = s
    x[0] = 0.0
    x[1] = 0.0
    for k in range(_JOINTS):
        x[0] += links[k] * y[_JOINTS + k]
        x[1] += links[k] * y[2 * _JOINTS + k]


@numba.njit(cache=True, error_model="numpy")
def _paths(links, L, q0, x0, d, t_out, rtol, atol, rcond, max_steps, Y, X, stop):
    y = np.empty(_DIM)
    f = np.empty((1, _DIM))
    line = np.empty(2)
    e = np.empty(2)
    for r in range(q0.shape[0]):
        stop[r] = _path(links, L, q0[r], d[r], t_out, rtol, atol, rcond, max_steps, Y[r])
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
