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

from fttools.engine import ode
from fttools.engine.chain import MAX_JOINTS, chain_kinematics, chain_solve

__all__ = ["chain_check", "chain_failed_motions", "chain_rhs"]


_SAFETY = float(ode.SAFETY)
_MIN_FACTOR = float(ode.MIN_FACTOR)
_MAX_FACTOR = float(ode.MAX_FACTOR)
_DP_STAGES = len(ode.A)
_DP_A = np.zeros((_DP_STAGES, _DP_STAGES))
for _s, _row in enumerate(ode.A):
    _DP_A[_s, : len(_row)] = _row
_DP_B = np.asarray(ode.B, dtype=np.float64)
_DP_E = np.asarray(ode.E, dtype=np.float64)
_DP_EXPONENT = float(ode.ERROR_EXPONENT)
_TWO_PI = 2.0 * np.pi


@numba.njit(cache=True, inline="always", error_model="numpy")
def _wrap(angle):
    """:func:`fttools.util.circle.wrap` of one angle: ``(−π, π]``."""
    out = np.pi - np.mod(np.pi - angle, _TWO_PI)
    return np.pi if out <= -np.pi else out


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
        e[2] = _wrap(e[2])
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
def _section_crossing(y0, y1, f0, f1, h, ref, normal, crossing):
    """The 3R kernel's section crossing (cubic Hermite, Newton) for ``n`` joints."""
    n = y0.size
    s0 = 0.0
    s1 = 0.0
    for j in range(n):
        s0 += normal[j] * _wrapped(y0[j] - ref[j])
        s1 += normal[j] * (_wrapped(y0[j] - ref[j]) + (y1[j] - y0[j]))
    a = -s0 / (s1 - s0)
    for _ in range(4):
        a2 = a * a
        a3 = a2 * a
        h10 = a3 - 2 * a2 + a
        h01 = -2 * a3 + 3 * a2
        h11 = a3 - a2
        d10 = 3 * a2 - 4 * a + 1
        d01 = -6 * a2 + 6 * a
        d11 = 3 * a2 - 2 * a
        side = 0.0
        slope = 0.0
        for j in range(n):
            base = _wrapped(y0[j] - ref[j])
            p = base + h10 * h * f0[j] + h01 * (y1[j] - y0[j]) + h11 * h * f1[j]
            dp = d10 * h * f0[j] + d01 * (y1[j] - y0[j]) + d11 * h * f1[j]
            side += normal[j] * p
            slope += normal[j] * dp
            crossing[j] = ref[j] + p
        if slope == 0.0:
            break
        a -= side / slope
        a = min(max(a, 0.0), 1.0)
    return a


@numba.njit(cache=True, inline="always", error_model="numpy")
def _wrapped(d):
    """``d`` wrapped to ``[−π, π]`` (a difference of angles on the torus, as the 3R kernel)."""
    return d - _TWO_PI * np.round(d / _TWO_PI)


@numba.njit(cache=True, error_model="numpy")
def _motions(links, L, scale, q0, xd, locked, gain, max_speed, rtol, atol, xtol, rest_tol,
             max_steps, rcond, field_rcond, rest, cycle, arrival_tol, codes, q_out, t_out,
             steps_out, status, period_out, arrival_out, error_out):  # fmt: skip
    """Every row of :func:`chain_failed_motions`, one after the other (each to its own end)."""
    n = q0.shape[1]
    m = xd.shape[1]
    K = np.empty((_DP_STAGES + 1, n))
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
    cycle_start, cycle_near, cycle_tol, cycle_rtol = int(cycle[0]), cycle[1], cycle[2], cycle[3]
    cycle_size = cycle[4]
    for r in range(q0.shape[0]):
        watching = False
        period = np.nan
        last_period = -1.0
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
        excursion = 0.0
        t_ref = 0.0
        h = 0.0
        if code == codes[0]:
            _rhs(links, L, scale, y, target, lk, field_rcond, gain, max_speed, K[0], e, x, J, B,
                 V)  # fmt: skip
            # Hairer's starting step, as ode._initial_step.
            d0 = 0.0
            d1 = 0.0
            for j in range(n):
                sc = atol + rtol * abs(y[j])
                d0 += (y[j] / sc) ** 2
                d1 += (K[0, j] / sc) ** 2
            d0 = np.sqrt(d0 / n)
            d1 = np.sqrt(d1 / n)
            h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / max(d1, 1e-300)
            for j in range(n):
                stage[j] = y[j] + h0 * K[0, j]
            _rhs(links, L, scale, stage, target, lk, field_rcond, gain, max_speed, K[1], e, x, J,
                 B, V)  # fmt: skip
            d2 = 0.0
            for j in range(n):
                sc = atol + rtol * abs(y[j])
                d2 += ((K[1, j] - K[0, j]) / sc) ** 2
            d2 = np.sqrt(d2 / n) / h0
            dmax = max(d1, d2)
            h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** 0.2
            h = min(100 * h0, h1)
        while code == codes[0]:
            for s in range(1, _DP_STAGES):
                for j in range(n):
                    acc = _DP_A[s, 0] * K[0, j]
                    for i in range(1, s):
                        acc += _DP_A[s, i] * K[i, j]
                    stage[j] = y[j] + h * acc
                _rhs(links, L, scale, stage, target, lk, field_rcond, gain, max_speed, K[s], e, x,
                     J, B, V)  # fmt: skip
            for j in range(n):
                acc = 0.0
                for i in range(_DP_STAGES):
                    acc += _DP_B[i] * K[i, j]
                y_new[j] = y[j] + h * acc
            _rhs(links, L, scale, y_new, target, lk, field_rcond, gain, max_speed, K[_DP_STAGES],
                 e, x, J, B, V)  # fmt: skip
            total = 0.0
            for j in range(n):
                err = 0.0
                for i in range(_DP_STAGES + 1):
                    err += _DP_E[i] * K[i, j]
                sc = atol + rtol * max(abs(y[j]), abs(y_new[j]))
                total += (h * err / sc) ** 2
            err_norm = np.sqrt(total / n)
            accept = err_norm <= 1.0
            if err_norm == 0.0:
                factor = _MAX_FACTOR
            else:
                factor = min(max(_SAFETY * err_norm**_DP_EXPONENT, _MIN_FACTOR), _MAX_FACTOR)
            if not accept:
                factor = min(factor, 1.0)
            if accept:
                for j in range(n):
                    y_old[j] = y[j]
                    f_old[j] = K[0, j]
                t_old = t
                h_old = h
                t += h
                for j in range(n):
                    y[j] = y_new[j]
                    K[0, j] = K[_DP_STAGES, j]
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
                    # The recurrence test of the 3R kernel (and of theory.recurrence).
                    if not watching:
                        watching = True
                        excursion = 0.0
                        for j in range(n):
                            ref[j] = y[j]
                            normal[j] = K[0, j]
                        t_ref = t
                    else:
                        side_old = 0.0
                        side_new = 0.0
                        distance = 0.0
                        for j in range(n):
                            side_old += normal[j] * _wrapped(y_old[j] - ref[j])
                            side_new += normal[j] * _wrapped(y[j] - ref[j])
                            distance += _wrapped(y[j] - ref[j]) ** 2
                        excursion = max(excursion, np.sqrt(distance))
                        if side_old < 0.0 <= side_new and np.sqrt(distance) < cycle_near:
                            a = _section_crossing(y_old, y, f_old, K[0], h_old, ref, normal,
                                                  crossing)  # fmt: skip
                            t_cross = t_old + a * h_old
                            gap = 0.0
                            for j in range(n):
                                gap += _wrapped(crossing[j] - ref[j]) ** 2
                            this_period = t_cross - t_ref
                            returned = np.sqrt(gap) <= cycle_tol and excursion >= cycle_size
                            if (
                                returned
                                and last_period > 0.0
                                and abs(this_period - last_period) <= cycle_rtol * this_period
                            ):
                                code = codes[5]
                                period = this_period
                            last_period = this_period if returned else -1.0
                            for j in range(n):
                                ref[j] = crossing[j]
                            t_ref = t_cross
                            excursion = 0.0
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
