"""The compiled healthy-path kernel of any planar chain (numba): paper §V, eqs. 5–6.

:func:`chain_paths` is what :func:`fttools.theory.healthy.healthy_motion` computes
for a planar arm of ``n ≤ 7`` joints other than the 3R positioner: the integration
of ``dq/ds = G(q) d`` (``d = x_d − x_0``, the straight task-space line) by the
Dormand–Prince 5(4) method of :func:`fttools.engine.ode.integrate_at` — its initial
step, step control, steps shortened to land exactly on the samples, the retries and
the stop where a stage is singular — one trajectory after another, then the
Gauss–Newton correction of every sample onto the line. The numpy path of
``healthy_motion`` is its reference (``tests/test_chain_kernel.py``). The linear
algebra is :mod:`fttools.engine.chain`'s; the 3R arm keeps its DOP853 kernel
(:mod:`fttools.engine.healthy_kernel`).
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine import ode
from fttools.engine.chain import chain_kinematics, chain_solve
from fttools.engine.dp_steps import (
    STAGES,
    embedded_error_norm,
    row_step_factor,
    solution,
    stage_state,
    start_guess,
    start_step,
)
from fttools.engine.torus import wrap

__all__ = ["chain_paths"]

_BAD_STAGE_FACTOR = float(ode.BAD_STAGE_FACTOR)
_MIN_BAD_STEP = float(ode.MIN_BAD_STEP)
_MIN_STEP = float(ode.MIN_STEP)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _rate(links, L, q, d, rcond, out, x, J, B, V, w):
    """``dq/ds = G(q) d`` into ``out``; True where ``J`` is singular (``out`` zero there)."""
    chain_kinematics(links, q, d.size, x, J)
    _, bad = chain_solve(J, L, d, rcond, B, V, out, w)
    return bad


@numba.njit(cache=True, error_model="numpy")
def _one_path(links, L, q0, d, s_out, rtol, atol, rcond, max_steps, Y, K, y, stage, y_new,
              x, J, B, V, w):  # fmt: skip
    """One trajectory of :func:`chain_paths` into ``Y`` (k, n); returns its stop index (−1)."""
    n = q0.size
    k = s_out.size
    for j in range(n):
        y[j] = q0[j]
        Y[0, j] = q0[j]
    if _rate(links, L, y, d, rcond, K[0], x, J, B, V, w):
        for i in range(1, k):
            for j in range(n):
                Y[i, j] = y[j]
        return 0
    # Hairer's starting step, as ode._initial_step.
    h0, d1 = start_guess(y, K[0], rtol, atol, stage)
    _rate(links, L, stage, d, rcond, K[1], x, J, B, V, w)
    h = start_step(y, K[0], K[1], h0, d1, rtol, atol)
    h = min(h, s_out[1] - s_out[0])
    t = s_out[0]
    nxt = 1
    nsteps = 0
    while True:
        h_try = min(h, s_out[nxt] - t)
        failed = False
        for st in range(1, STAGES):
            stage_state(K, y, h_try, st, stage)
            failed |= _rate(links, L, stage, d, rcond, K[st], x, J, B, V, w)
        solution(K, y, h_try, y_new)
        failed |= _rate(links, L, y_new, d, rcond, K[STAGES], x, J, B, V, w)
        err_norm = embedded_error_norm(K, y, y_new, h_try, rtol, atol)
        accept = err_norm <= 1.0 and not failed
        factor = row_step_factor(err_norm, accept)
        if failed:
            factor = _BAD_STAGE_FACTOR
        landed = accept and h_try >= s_out[nxt] - t
        if landed:
            t = s_out[nxt]
        elif accept:
            t = t + h_try
        if accept:
            for j in range(n):
                y[j] = y_new[j]
                K[0, j] = K[STAGES, j]
            nsteps += 1
        # A shortened step says nothing about the step the error allows: keep h then.
        if not (accept and h_try < h):
            h = h_try * factor
        if landed:
            for j in range(n):
                Y[nxt, j] = y[j]
            nxt += 1
        stopped = (failed and h_try < _MIN_BAD_STEP) or nsteps >= max_steps or h_try < _MIN_STEP
        if stopped and nxt < k:
            for i in range(nxt, k):
                for j in range(n):
                    Y[i, j] = Y[nxt - 1, j]
            return nxt
        if stopped or nxt >= k:
            return -1


@numba.njit(cache=True, error_model="numpy")
def _paths(links, L, q0, x0, d, s_out, rtol, atol, rcond, max_steps, Q, X, stop):
    N, n = q0.shape
    m = d.shape[1]
    k = s_out.size
    K = np.empty((STAGES + 1, n))
    y = np.empty(n)
    stage = np.empty(n)
    y_new = np.empty(n)
    x = np.empty(m)
    J = np.empty((m, n))
    B = np.empty((n, m))
    V = np.empty((m, m))
    w = np.empty(m)
    e = np.empty(m)
    c = np.empty(n)
    for r in range(N):
        stop[r] = _one_path(links, L, q0[r], d[r], s_out, rtol, atol, rcond, max_steps, Q[r], K,
                            y, stage, y_new, x, J, B, V, w)  # fmt: skip
        reached = k if stop[r] < 0 else stop[r]
        # One Gauss–Newton step onto the line x0 + s d (the minimum-norm correction adds
        # no self-motion); samples not reached repeat the last one reached, corrected.
        for i in range(k):
            if i < reached:
                chain_kinematics(links, Q[r, i], m, x, J)
                for a in range(m):
                    e[a] = x0[r, a] + s_out[i] * d[r, a] - x[a]
                if m == 3:
                    e[2] = wrap(e[2])
                _, bad = chain_solve(J, L, e, rcond, B, V, c, w)
                if not bad:
                    for j in range(n):
                        Q[r, i, j] += c[j]
            elif reached > 0:
                for j in range(n):
                    Q[r, i, j] = Q[r, reached - 1, j]
            chain_kinematics(links, Q[r, i], m, x, J)
            for a in range(m):
                X[r, i, a] = x[a]


def chain_paths(links, cholesky, q0, x0, d, s_out, *, rtol, atol, rcond, max_steps=100_000):
    """Healthy trajectories of a planar chain toward ``x0 + d``, sampled at ``s_out``.

    Parameters
    ----------
    links : array_like, shape (n,)
    cholesky : numpy.ndarray, shape (n, n), or None
        Cholesky factor of ``W⁻¹`` (``None``: the pseudoinverse).
    q0 : array_like, shape (N, n)
    x0, d : array_like, shape (N, m)
        The start's task point and the line's direction (``x_d − x_0``, a pose's angle
        the short way round).
    s_out : array_like, shape (k,)
        Increasing fractions of the line, from 0 to 1.
    rtol, atol, rcond : float
        As :func:`fttools.theory.healthy.healthy_motion`.
    max_steps : int, optional

    Returns
    -------
    Q : numpy.ndarray, shape (N, k, n)
    X : numpy.ndarray, shape (N, k, m)
        ``f(Q)``.
    stop : numpy.ndarray of int, shape (N,)
        The first sample a singular trajectory did not reach, −1 where all were.
    """
    q0 = np.ascontiguousarray(q0, dtype=np.float64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64)
    d = np.ascontiguousarray(d, dtype=np.float64)
    s_out = np.ascontiguousarray(s_out, dtype=np.float64)
    links = np.ascontiguousarray(links, dtype=np.float64)
    N, n = q0.shape
    m = d.shape[-1]
    if links.shape != (n,) or m not in (2, 3) or x0.shape != (N, m) or d.shape != (N, m):
        raise ValueError(f"q0 {q0.shape}, x0 {x0.shape}, d {d.shape} and links {links.shape} "
                         "disagree")  # fmt: skip
    L = np.ascontiguousarray(np.eye(n) if cholesky is None else cholesky, dtype=np.float64)
    Q = np.empty((N, s_out.size, n))
    X = np.empty((N, s_out.size, m))
    stop = np.empty(N, dtype=np.int64)
    _paths(links, L, q0, x0, d, s_out, float(rtol), float(atol), float(rcond), int(max_steps),
           Q, X, stop)  # fmt: skip
    return Q, X, stop
