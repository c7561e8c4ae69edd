"""The compiled failed-motion kernel of any planar chain (numba): paper §II eqs. 3, 5–7, §IV.

:func:`chain_failed_motions` is :func:`fttools.engine.failed_kernel.planar_failed_motions`
for a planar arm of any ``n ≤`` :data:`~fttools.engine.chain.MAX_JOINTS` joints with the
position task (``m = 2``) or the pose task (``m = 3``, the orientation error wrapped): the numpy
engine's Dormand–Prince 5(4) step (:mod:`fttools.engine.ode`) and stop test, one
motion after another, each to its own end — the rest point by Newton's method and
the recurrence test — in the small fixed-size linear algebra of
:mod:`fttools.engine.chain` (the chain's kinematics, and ``G e`` with the singular rule
of an SVD).

It does not try the attraction certificate (the 3R kernel's is written for two task
coordinates): a row the numpy engine would certify runs on until ``‖S e‖ ≤ xtol``,
which is the same outcome, later (:attr:`fttools.theory.compiled_engine.CompiledEngine.lacks`).
The planar 3R arm keeps its own kernel, some times faster; the two are checked
against each other and against the numpy engine (``tests/test_chain_kernel.py``).

:func:`chain_rhs` and :func:`chain_check` expose its field and stop test for an
integrator stepped from Python (the implicit continuation).
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine.chain import MAX_JOINTS, chain_kinematics, chain_solve
from fttools.engine.dp_steps import (
    STAGES,
    embedded_error_norm,
    row_step_factor,
    solution,
    stage_state,
    start_guess,
    start_step,
)
from fttools.engine.torus import recurrence_start, recurrence_step, wrap

__all__ = ["chain_check", "chain_failed_motions", "chain_rhs"]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _field(links, L, scale, q, xd, locked, rcond, h, e, x, J, B, V):
    """The gain-free field ``h = P G e`` into ``h``; ``e = x_d − f(q)`` (wrapped) into ``e``.

    Returns ``(‖S e‖, singular)``.
    """
    m = xd.size
    chain_kinematics(links, q, m, x, J)
    for k in range(m):
        e[k] = xd[k] - x[k]
    if m == 3:
        e[2] = wrap(e[2])
    _, bad = chain_solve(J, L, e, rcond, B, V, h, x)  # f(q) is spent: x is the solve's work
    for i in range(q.size):
        if locked[i]:
            h[i] = 0.0
    norm = 0.0
    for k in range(m):
        norm += (scale[k] * e[k]) ** 2
    return np.sqrt(norm), bad


@numba.njit(cache=True, inline="always", error_model="numpy")
def _rhs(links, L, scale, q, xd, locked, rcond, gain, max_speed, out, e, x, J, B, V):
    """``q̇ = σ(‖S e‖) h`` (eq. 7 with the locked joints held) into ``out``."""
    speed, _ = _field(links, L, scale, q, xd, locked, rcond, out, e, x, J, B, V)
    sigma = min(gain, max_speed / speed)
    for k in range(q.size):
        out[k] *= sigma


@numba.njit(cache=True, error_model="numpy")
def _fd_jacobian(links, L, scale, q, xd, locked, rcond, step, A, work, hp, hm, e, x, J, B, V):
    """Central differences of the gain-free field, locked rows and columns zero (into ``A``)."""
    n = q.size
    for k in range(n):
        for j in range(n):
            work[j] = q[j]
        work[k] = q[k] + step
        _field(links, L, scale, work, xd, locked, rcond, hp, e, x, J, B, V)
        work[k] = q[k] - step
        _field(links, L, scale, work, xd, locked, rcond, hm, e, x, J, B, V)
        for i in range(n):
            A[i, k] = (hp[i] - hm[i]) / (2 * step)
    for i in range(n):
        for k in range(n):
            if locked[i] or locked[k]:
                A[i, k] = 0.0


@numba.njit(cache=True, error_model="numpy")
def _norm(v):
    acc = 0.0
    for i in range(v.size):
        acc += v[i] * v[i]
    return np.sqrt(acc)


@numba.njit(cache=True, error_model="numpy")
def _rest_point(links, L, scale, q, xd, locked, rcond, tol, rest, q_star, e, x, J, B, V):
    """Newton's method for the rest point near ``q`` into ``q_star``; True if it qualifies.

    The 3R kernel's rest test (:func:`fttools.engine.failed_kernel.planar_failed_motions`),
    for ``n`` joints: Newton on the gain-free field with central differences and a
    least-squares step, then the residual at most ``tol``, a move of at most
    ``rest[3]`` and no eigenvalue of the healthy block above ``rest[4]``.
    """
    n = q.size
    newton_steps, fd_step, newton_rcond = int(rest[0]), rest[1], rest[2]
    A = np.empty((n, n))
    work = np.empty(n)
    hp = np.empty(n)
    hm = np.empty(n)
    hq = np.empty(n)
    for j in range(n):
        q_star[j] = q[j]
    for _ in range(newton_steps):
        _field(links, L, scale, q_star, xd, locked, rcond, hq, e, x, J, B, V)
        if _norm(hq) <= tol:
            break
        _fd_jacobian(links, L, scale, q_star, xd, locked, rcond, fd_step, A, work, hp, hm,
                     e, x, J, B, V)  # fmt: skip
        P = np.linalg.pinv(A, rcond=newton_rcond)
        for i in range(n):
            if not locked[i]:
                dq = 0.0
                for k in range(n):
                    dq -= P[i, k] * hq[k]
                q_star[i] += dq
    _field(links, L, scale, q_star, xd, locked, rcond, hq, e, x, J, B, V)
    if not _norm(hq) <= tol:
        return False
    move = 0.0
    for j in range(n):
        move += (q_star[j] - q[j]) ** 2
    if not np.sqrt(move) <= rest[3]:
        return False
    _fd_jacobian(links, L, scale, q_star, xd, locked, rcond, fd_step, A, work, hp, hm,
                 e, x, J, B, V)  # fmt: skip
    C = np.zeros((n, n), dtype=np.complex128)
    for i in range(n):
        for k in range(n):
            C[i, k] = A[i, k]
        if locked[i]:
            C[i, i] -= 1.0  # a locked joint's zero row and column: a harmless −1
    return np.max(np.linalg.eigvals(C).real) <= rest[4]


@numba.njit(cache=True, error_model="numpy")
def _check(links, L, scale, q, xd, locked, rcond, xtol, rest_tol, rest, codes, h, q_star,
           e, x, J, B, V):  # fmt: skip
    """The stop test at ``q``: ``(code, ‖S e‖)``, the code ``codes[0]`` to go on.

    ``codes`` = (CONTINUE, CORRECT, ERRONEOUS, SINGULAR, …). Where the row stops at
    rest, ``q_star`` holds the polished point (otherwise ``q``).
    """
    error, bad = _field(links, L, scale, q, xd, locked, rcond, h, e, x, J, B, V)
    for j in range(q.size):
        q_star[j] = q[j]
    if bad:
        return codes[3], error
    if error <= xtol:
        return codes[1], error
    if _norm(h) <= rest_tol:
        if _rest_point(links, L, scale, q, xd, locked, rcond, 1e-3 * rest_tol, rest, q_star,
                       e, x, J, B, V):  # fmt: skip
            # The rest point's own distance from x_d decides (the numpy engine's rule).
            hq = np.empty(q.size)
            at, _ = _field(links, L, scale, q_star, xd, locked, rcond, hq, e, x, J, B, V)
            return (codes[1] if at <= xtol else codes[2]), error
        for j in range(q.size):
            q_star[j] = q[j]
    return codes[0], error


@numba.njit(cache=True, error_model="numpy")
def _motions(links, L, scale, q0, xd, locked, gain, max_speed, rtol, atol, xtol, rest_tol,
             max_steps, rcond, field_rcond, rest, cycle, arrival_tol, codes, q_out, t_out,
             steps_out, status, period_out, arrival_out, error_out):  # fmt: skip
    """Every row of :func:`chain_failed_motions`, one after the other (each to its own end)."""
    n = q0.shape[1]
    m = xd.shape[1]
    K = np.empty((STAGES + 1, n))
    y = np.empty(n)
    stage = np.empty(n)
    y_new = np.empty(n)
    h_field = np.empty(n)
    q_star = np.empty(n)
    y_old = np.empty(n)
    f_old = np.empty(n)
    ref = np.empty(n)
    normal = np.empty(n)
    crossing = np.empty(n)
    e = np.empty(m)
    x = np.empty(m)
    J = np.empty((m, n))
    B = np.empty((n, m))
    V = np.empty((m, m))
    cycle_start = int(cycle[0])
    for r in range(q0.shape[0]):
        recurrence = recurrence_start()
        period = np.nan
        target = xd[r]
        lk = locked[r]
        for j in range(n):
            y[j] = q0[r, j]
        t = 0.0
        nsteps = 0
        code, error = _check(links, L, scale, y, target, lk, rcond, xtol, rest_tol, rest, codes,
                             h_field, q_star, e, x, J, B, V)  # fmt: skip
        arrival = 0.0 if error <= arrival_tol else np.nan
        t_old = 0.0
        h_old = 0.0
        h = 0.0
        if code == codes[0]:
            _rhs(links, L, scale, y, target, lk, field_rcond, gain, max_speed, K[0], e, x, J, B,
                 V)  # fmt: skip
            # Hairer's starting step, as ode._initial_step.
            h0, d1 = start_guess(y, K[0], rtol, atol, stage)
            _rhs(links, L, scale, stage, target, lk, field_rcond, gain, max_speed, K[1], e, x, J,
                 B, V)  # fmt: skip
            h = start_step(y, K[0], K[1], h0, d1, rtol, atol)
        while code == codes[0]:
            for s in range(1, STAGES):
                stage_state(K, y, h, s, stage)
                _rhs(links, L, scale, stage, target, lk, field_rcond, gain, max_speed, K[s], e, x,
                     J, B, V)  # fmt: skip
            solution(K, y, h, y_new)
            _rhs(links, L, scale, y_new, target, lk, field_rcond, gain, max_speed, K[STAGES],
                 e, x, J, B, V)  # fmt: skip
            err_norm = embedded_error_norm(K, y, y_new, h, rtol, atol)
            accept = err_norm <= 1.0
            factor = row_step_factor(err_norm, accept)
            if accept:
                for j in range(n):
                    y_old[j] = y[j]
                    f_old[j] = K[0, j]
                t_old = t
                h_old = h
                t += h
                for j in range(n):
                    y[j] = y_new[j]
                    K[0, j] = K[STAGES, j]
                nsteps += 1
            h = h * factor
            if accept:
                error_old = error
                code, error = _check(links, L, scale, y, target, lk, rcond, xtol, rest_tol, rest,
                                     codes, h_field, q_star, e, x, J, B, V)  # fmt: skip
                if error > arrival_tol:
                    arrival = np.nan
                elif error_old > arrival_tol:
                    if error > 0.0:
                        share = np.log(error_old / arrival_tol) / np.log(error_old / error)
                    else:
                        share = 1.0
                    arrival = t_old + share * (t - t_old)
                if code == codes[0] and nsteps >= cycle_start:
                    # The recurrence test (fttools.engine.torus.recurrence_step).
                    found = recurrence_step(y_old, y, f_old, K[0], t_old, h_old, t, ref, normal,
                                            crossing, recurrence, cycle)  # fmt: skip
                    if found == found:  # not NaN: the motion is periodic
                        code = codes[5]
                        period = found
                if code == codes[0] and nsteps >= max_steps:
                    code = codes[4]
        for j in range(n):
            q_out[r, j] = y[j] if code == codes[4] or code == codes[5] else q_star[j]
        t_out[r] = t
        steps_out[r] = nsteps
        status[r] = code
        period_out[r] = period
        arrival_out[r] = arrival
        error_out[r] = error


def _as_inputs(links, cholesky, scale, n, m):
    links = np.ascontiguousarray(links, dtype=np.float64)
    scale = np.ascontiguousarray(scale, dtype=np.float64)
    if not 2 <= n <= MAX_JOINTS or m not in (2, 3) or links.shape != (n,) or scale.shape != (m,):
        raise ValueError(
            f"the chain kernel runs planar chains of 2..{MAX_JOINTS} joints with a task of 2 or "
            f"3 coordinates; got {n} joints, {links.size} links and a task of {m}"
        )
    L = np.ascontiguousarray(np.eye(n) if cholesky is None else cholesky, dtype=np.float64)
    return links, L, scale


def chain_failed_motions(links, cholesky, scale, q0, xd, locked, *, gain, max_speed, rtol, atol,
                         xtol, rest_tol, max_steps, rcond, field_rcond, rest, cycle, codes,
                         arrival_tol=None):  # fmt: skip
    """The failed planar chain's motions until they stop, compiled.

    What :func:`fttools.theory.motion.simulate_motion` computes for a planar arm of
    ``n`` joints: the arguments and the returns of
    :func:`fttools.engine.failed_kernel.planar_failed_motions`, with ``scale`` the
    diagonal of the task scale ``S`` (m,) — the task error's length ``‖S e‖`` is what
    ``xtol``, ``arrival_tol`` and the speed cap measure — and without the certificate
    (``certified`` is all False).

    Parameters
    ----------
    links : array_like, shape (n,)
    cholesky : numpy.ndarray, shape (n, n), or None
    scale : array_like, shape (m,)
    q0 : array_like, shape (N, n)
    xd : array_like, shape (N, m)
    locked : array_like of bool, shape (N, n)

    Returns
    -------
    q_final, status, steps, t, period, certified, arrival, error
        As :func:`~fttools.engine.failed_kernel.planar_failed_motions`.
    """
    q0 = np.ascontiguousarray(q0, dtype=np.float64)
    xd = np.ascontiguousarray(xd, dtype=np.float64)
    locked = np.ascontiguousarray(locked, dtype=np.bool_)
    N, n = q0.shape
    m = xd.shape[-1]
    links, L, scale = _as_inputs(links, cholesky, scale, n, m)
    if xd.shape != (N, m) or locked.shape != (N, n):
        raise ValueError(f"q0 {q0.shape}, xd {xd.shape} and locked {locked.shape} disagree")
    q_final = np.empty((N, n))
    t = np.empty(N)
    steps = np.empty(N, dtype=np.int64)
    status = np.empty(N, dtype=np.int64)
    period = np.empty(N)
    arrival = np.empty(N)
    error = np.empty(N)
    _motions(links, L, scale, q0, xd, locked, float(gain), float(max_speed), float(rtol),
             float(atol), float(xtol), float(rest_tol), int(max_steps), float(rcond),
             float(field_rcond), np.asarray(rest, dtype=np.float64),
             np.asarray(cycle, dtype=np.float64),
             float(xtol if arrival_tol is None else arrival_tol),
             np.asarray(codes, dtype=np.int64), q_final, t, steps, status, period, arrival,
             error)  # fmt: skip
    return q_final, status, steps, t, period, np.zeros(N, dtype=np.bool_), arrival, error


@numba.njit(cache=True, error_model="numpy")
def chain_rhs(links, L, scale, q, xd, locked, rcond, gain, max_speed):
    """The kernel's ``q̇ = σ(‖S e‖) P G e`` at one configuration (for the implicit continuation)."""
    n = q.size
    m = xd.size
    out = np.empty(n)
    _rhs(links, L, scale, q, xd, locked, rcond, gain, max_speed, out, np.empty(m), np.empty(m),
         np.empty((m, n)), np.empty((n, m)), np.empty((m, m)))  # fmt: skip
    return out


@numba.njit(cache=True, error_model="numpy")
def chain_check(links, L, scale, q, xd, locked, rcond, xtol, rest_tol, rest, codes):
    """The kernel's stop test at one configuration: ``(code, q_reported)``."""
    n = q.size
    m = xd.size
    h = np.empty(n)
    q_star = np.empty(n)
    code, _ = _check(links, L, scale, q, xd, locked, rcond, xtol, rest_tol, rest, codes, h,
                     q_star, np.empty(m), np.empty(m), np.empty((m, n)), np.empty((n, m)),
                     np.empty((m, m)))  # fmt: skip
    return code, q_star
