"""The compiled failed-motion kernel of the 3R arm (numba): paper §II eqs. 3, 5–7, §IV.

:func:`planar_failed_motions` runs the failed arm's motions of the brute force
and the truth (the compiled engine of :mod:`fttools.theory.engines`): the numpy
engine's Dormand–Prince 5(4) step (:mod:`fttools.engine.ode`) and stop test, one
motion after another, each to its own end (no batch waits for its slowest row):
the rest point found by Newton's method, the attraction certificate
(:mod:`fttools.model.certificate`), and a recurrence test for motions that never
rest. :func:`failed_rhs` and :func:`failed_check` expose its field and stop test
for an integrator stepped from Python (the implicit continuation).

The kernel is compiled on first use and cached on disk by numba. Its healthy-path
counterpart is :mod:`fttools.engine.healthy_kernel`; the Gram solve both use is
:func:`fttools.engine.planar3r.gram_solve`.
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine.dp_steps import (
    ERROR_EXPONENT,
    MAX_FACTOR,
    MIN_FACTOR,
    SAFETY,
    STAGES,
    TABLEAU_A,
    TABLEAU_B,
    TABLEAU_E,
)
from fttools.engine.planar3r import JOINTS, gram_solve
from fttools.engine.torus import recurrence_start, recurrence_step

__all__ = ["failed_check", "failed_rhs", "planar_failed_motions"]

_JOINTS = JOINTS


@numba.njit(cache=True, inline="always", error_model="numpy")
def _failed_field(links, L, q, xd0, xd1, locked, rcond, h):
    """The gain-free field ``h = P G e`` of the failed arm at ``q`` into ``h`` (3,).

    Returns ``(e0, e1, singular)`` with ``e = x_d − f(q)``; ``h`` is zero in the
    locked joints and everywhere where ``J`` is singular (as
    :meth:`fttools.model.field.VelocityField.gain_free`).
    """
    t0 = q[0]
    t1 = t0 + q[1]
    t2 = t1 + q[2]
    c0, s0 = np.cos(t0), np.sin(t0)
    c1, s1 = np.cos(t1), np.sin(t1)
    c2, s2 = np.cos(t2), np.sin(t2)
    b2 = links[2] * c2
    a2 = -links[2] * s2
    b1 = links[1] * c1 + b2
    a1 = -links[1] * s1 + a2
    b0 = links[0] * c0 + b1
    a0 = -links[0] * s0 + a1
    e0 = xd0 - b0
    e1 = xd1 + a0
    v0, v1, v2, bad = gram_solve(L, a0, a1, a2, b0, b1, b2, e0, e1, rcond)
    h[0] = 0.0 if locked[0] else v0
    h[1] = 0.0 if locked[1] else v1
    h[2] = 0.0 if locked[2] else v2
    return e0, e1, bad


@numba.njit(cache=True, inline="always", error_model="numpy")
def _failed_rhs(links, L, q, xd0, xd1, locked, rcond, gain, max_speed, out):
    """``q̇ = σ(‖e‖) h`` (eq. 7 with the locked joints held) into ``out``; returns nothing useful."""
    e0, e1, _ = _failed_field(links, L, q, xd0, xd1, locked, rcond, out)
    sigma = min(gain, max_speed / np.sqrt(e0 * e0 + e1 * e1))
    for k in range(_JOINTS):
        out[k] *= sigma


@numba.njit(cache=True, error_model="numpy")
def _fd_jacobian(links, L, q, xd0, xd1, locked, rcond, step, A, work, hp, hm):
    """Central differences of the gain-free field, locked rows and columns zero (into ``A``)."""
    for k in range(_JOINTS):
        for j in range(_JOINTS):
            work[j] = q[j]
        work[k] = q[k] + step
        _failed_field(links, L, work, xd0, xd1, locked, rcond, hp)
        work[k] = q[k] - step
        _failed_field(links, L, work, xd0, xd1, locked, rcond, hm)
        for i in range(_JOINTS):
            A[i, k] = (hp[i] - hm[i]) / (2 * step)
    for i in range(_JOINTS):
        for k in range(_JOINTS):
            if locked[i] or locked[k]:
                A[i, k] = 0.0


@numba.njit(cache=True, error_model="numpy")
def _rest_point(links, L, q, xd0, xd1, locked, rcond, tol, newton_steps, fd_step, newton_rcond,
                max_move, stability_tol, q_star):  # fmt: skip
    """Newton's method for the rest point near ``q`` into ``q_star``; True if it qualifies.

    :func:`fttools.theory.motion.simulate_motion`'s rest test for one row: Newton on the
    gain-free field with central differences and a least-squares step
    (:func:`fttools.model.field.newton_rest`), then the residual at most ``tol``, a
    move of at most ``max_move`` and no eigenvalue of the healthy block above
    ``stability_tol`` (:func:`fttools.model.field.is_attracting`).
    """
    A = np.empty((_JOINTS, _JOINTS))
    work = np.empty(_JOINTS)
    hp = np.empty(_JOINTS)
    hm = np.empty(_JOINTS)
    hq = np.empty(_JOINTS)
    for j in range(_JOINTS):
        q_star[j] = q[j]
    for _ in range(newton_steps):
        _failed_field(links, L, q_star, xd0, xd1, locked, rcond, hq)
        if np.sqrt(hq[0] ** 2 + hq[1] ** 2 + hq[2] ** 2) <= tol:
            break
        _fd_jacobian(links, L, q_star, xd0, xd1, locked, rcond, fd_step, A, work, hp, hm)
        P = np.linalg.pinv(A, rcond=newton_rcond)
        for i in range(_JOINTS):
            if not locked[i]:
                dq = 0.0
                for k in range(_JOINTS):
                    dq -= P[i, k] * hq[k]
                q_star[i] += dq
    _failed_field(links, L, q_star, xd0, xd1, locked, rcond, hq)
    if not np.sqrt(hq[0] ** 2 + hq[1] ** 2 + hq[2] ** 2) <= tol:
        return False
    move = 0.0
    for j in range(_JOINTS):
        move += (q_star[j] - q[j]) ** 2
    if not np.sqrt(move) <= max_move:
        return False
    _fd_jacobian(links, L, q_star, xd0, xd1, locked, rcond, fd_step, A, work, hp, hm)
    C = np.zeros((_JOINTS, _JOINTS), dtype=np.complex128)
    for i in range(_JOINTS):
        for k in range(_JOINTS):
            C[i, k] = A[i, k]
        if locked[i]:
            C[i, i] -= 1.0  # a locked joint's zero row and column: a harmless −1
    return np.max(np.linalg.eigvals(C).real) <= stability_tol


@numba.njit(cache=True, error_model="numpy")
def _check(links, L, q, xd0, xd1, locked, rcond, xtol, rest_tol, rest, codes, h, q_star):
    """The stop test of :func:`fttools.theory.motion.simulate_motion` at ``q``.

    Returns ``(code, ‖x_d − x‖)``; the code is −1 to go on.

    ``codes`` = (CONTINUE, CORRECT, ERRONEOUS, SINGULAR); ``rest`` the Newton
    settings. Where the row stops at rest, ``q_star`` holds the polished point
    (otherwise ``q``).
    """
    e0, e1, bad = _failed_field(links, L, q, xd0, xd1, locked, rcond, h)
    error = np.sqrt(e0 * e0 + e1 * e1)
    for j in range(_JOINTS):
        q_star[j] = q[j]
    if bad:
        return codes[3], error
    if error <= xtol:
        return codes[1], error
    if np.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2) <= rest_tol:
        tol = 1e-3 * rest_tol
        if _rest_point(links, L, q, xd0, xd1, locked, rcond, tol, int(rest[0]), rest[1], rest[2],
                       rest[3], rest[4], q_star):  # fmt: skip
            t0 = q_star[0]
            t1 = t0 + q_star[1]
            t2 = t1 + q_star[2]
            x0 = links[0] * np.cos(t0) + links[1] * np.cos(t1) + links[2] * np.cos(t2)
            x1 = links[0] * np.sin(t0) + links[1] * np.sin(t1) + links[2] * np.sin(t2)
            at_target = np.sqrt((xd0 - x0) ** 2 + (xd1 - x1) ** 2) <= xtol
            return (codes[1] if at_target else codes[2]), error
        for j in range(_JOINTS):
            q_star[j] = q[j]
    return codes[0], error


@numba.njit(cache=True, inline="always", error_model="numpy")
def _norm2(m00, m01, m10, m11):
    """``(σ_max, σ_min)`` of a 2×2 matrix, in closed form."""
    p = 0.5 * (m00 * m00 + m01 * m01 + m10 * m10 + m11 * m11)
    d = abs(m00 * m11 - m01 * m10)
    big = np.sqrt(p + np.sqrt(max(p * p - d * d, 0.0)))
    return big, (d / big if big > 0.0 else 0.0)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _jacobian_rows(links, q, a, b):
    """The rows ``a = ∂x/∂q`` and ``b = ∂y/∂q`` of a 3R arm's Jacobian at ``q`` (into ``a``, ``b``).

    The end effector is ``(b[0], −a[0])``.
    """
    t0 = q[0]
    t1 = t0 + q[1]
    t2 = t1 + q[2]
    b[2] = links[2] * np.cos(t2)
    a[2] = -links[2] * np.sin(t2)
    b[1] = links[1] * np.cos(t1) + b[2]
    a[1] = -links[1] * np.sin(t1) + a[2]
    b[0] = links[0] * np.cos(t0) + b[1]
    a[0] = -links[0] * np.sin(t0) + a[1]


@numba.njit(cache=True, error_model="numpy")
def _certify(links, L, q, xd0, xd1, locked, rcond, xtol, certify, limit, q_star):
    """:func:`fttools.model.certificate.attraction_certificate` for one row of the 3R arm.

    ``certify`` = (enabled, Lipschitz constant of ``J``, ‖L‖, largest error,
    radius factor, eigenvalue gap, largest condition number, Newton steps, retry
    factor); tried only where ``‖e‖ ≤ limit``. Returns ``(certified, limit)``:
    if the row provably reaches ``x_d``, ``q_star`` holds where it tends to;
    otherwise the next try waits until ``‖e‖`` has shrunk by the retry factor.
    """
    lip, L_norm, radius = certify[1], certify[2], certify[4]
    gap, max_condition, newton_steps = certify[5], certify[6], int(certify[7])
    n_locked = 0
    k = 0
    for j in range(_JOINTS):
        if locked[j]:
            n_locked += 1
            k = j
    if n_locked != 1:
        return False, -1.0
    i0, i1 = (1, 2) if k == 0 else ((0, 2) if k == 1 else (0, 1))
    a = np.empty(_JOINTS)
    b = np.empty(_JOINTS)
    _jacobian_rows(links, q, a, b)
    e0 = xd0 - b[0]
    e1 = xd1 + a[0]
    error = np.sqrt(e0 * e0 + e1 * e1)
    if not error <= limit:
        return False, limit
    retry = certify[8] * error
    # J = (a; b) (rows ∂x, ∂y); the weighted J L and its Gram matrix.
    aw = np.zeros(_JOINTS)
    bw = np.zeros(_JOINTS)
    for c in range(_JOINTS):
        for r in range(_JOINTS):
            aw[c] += a[r] * L[r, c]
            bw[c] += b[r] * L[r, c]
    aa = aw[0] * aw[0] + aw[1] * aw[1] + aw[2] * aw[2]
    bb = bw[0] * bw[0] + bw[1] * bw[1] + bw[2] * bw[2]
    ab = aw[0] * bw[0] + aw[1] * bw[1] + aw[2] * bw[2]
    det = aa * bb - ab * ab
    half_trace = 0.5 * (aa + bb)
    lam_max = half_trace + np.sqrt(max(half_trace * half_trace - det, 0.0))
    if not (det > 0.0 and lam_max > 0.0):
        return False, retry
    s_max = np.sqrt(lam_max)
    s_min = np.sqrt(det / lam_max)
    # The locked row of G = L (J L)ᵀ (J L J_Lᵀ)⁻¹ and the locked column of J: C = j gᵀ.
    g0 = 0.0
    g1 = 0.0
    for c in range(_JOINTS):
        g0 += L[k, c] * (aw[c] * bb - bw[c] * ab) / det
        g1 += L[k, c] * (bw[c] * aa - aw[c] * ab) / det
    j0, j1 = a[k], b[k]
    j_norm = np.sqrt(j0 * j0 + j1 * j1)
    g_norm = np.sqrt(g0 * g0 + g1 * g1)
    # Coordinates in which C is diagonal: its eigenvectors j and g⊥ (C has rank 1).
    eigen = j0 * g0 + j1 * g1
    T00, T01, T10, T11 = 1.0, 0.0, 0.0, 1.0
    if abs(eigen) > gap and j_norm > 0.0 and g_norm > 0.0:
        T00, T10 = j0 / j_norm, j1 / j_norm
        T01, T11 = -g1 / g_norm, g0 / g_norm
        t_big, t_small = _norm2(T00, T01, T10, T11)
        if not t_big <= max_condition * t_small:
            T00, T01, T10, T11 = 1.0, 0.0, 0.0, 1.0
    t_det = T00 * T11 - T01 * T10
    I00, I01, I10, I11 = T11 / t_det, -T01 / t_det, -T10 / t_det, T00 / t_det
    t_norm, _ = _norm2(T00, T01, T10, T11)
    i_norm, _ = _norm2(I00, I01, I10, I11)
    condition = t_norm * i_norm
    # T⁻¹ C T = (T⁻¹ j)(Tᵀ g)ᵀ
    p0, p1 = I00 * j0 + I01 * j1, I10 * j0 + I11 * j1
    r0, r1 = T00 * g0 + T10 * g1, T01 * g0 + T11 * g1
    kappa = np.sqrt(p0 * p0 + p1 * p1) * np.sqrt(r0 * r0 + r1 * r1)
    u0, u1 = I00 * e0 + I01 * e1, I10 * e0 + I11 * e1
    u = np.sqrt(u0 * u0 + u1 * u1)
    if not kappa < 1.0:
        return False, retry
    rho = radius * L_norm / s_min * t_norm * u / (1.0 - kappa)
    dJ = lip * rho
    s_lo = s_min - dJ * L_norm
    s_hi = s_max + dJ * L_norm
    if not (s_lo > 0.0 and s_lo >= rcond * s_hi):
        return False, retry
    g_hi = L_norm / s_lo
    dG = L_norm * (dJ * L_norm) / s_min * (1.0 / s_min + 1.0 / s_lo)
    kappa_hi = kappa + condition * (dJ * g_hi + j_norm * dG)
    if not kappa_hi < 1.0:
        return False, retry
    if not g_hi * t_norm * u / (1.0 - kappa_hi) < rho:
        return False, retry
    _, sF = _norm2(a[i0], a[i1], b[i0], b[i1])
    if not dJ < sF:
        return False, retry
    # Newton's method for the one solution of f(q) = x_d in the ball.
    for j in range(_JOINTS):
        q_star[j] = q[j]
    for _ in range(newton_steps):
        _jacobian_rows(links, q_star, a, b)
        r0, r1 = xd0 - b[0], xd1 + a[0]
        d = a[i0] * b[i1] - a[i1] * b[i0]
        q_star[i0] += (b[i1] * r0 - a[i1] * r1) / d
        q_star[i1] += (a[i0] * r1 - b[i0] * r0) / d
    _jacobian_rows(links, q_star, a, b)  # b[0], −a[0]: the end effector
    move = 0.0
    for j in range(_JOINTS):
        move += (q_star[j] - q[j]) ** 2
    if np.sqrt((xd0 - b[0]) ** 2 + (xd1 + a[0]) ** 2) <= xtol and np.sqrt(move) <= rho:
        return True, limit
    for j in range(_JOINTS):
        q_star[j] = q[j]
    return False, retry


@numba.njit(cache=True, error_model="numpy")
def _failed_motions(links, L, q0, xd, locked, gain, max_speed, rtol, atol, xtol, rest_tol,
                    max_steps, rcond, field_rcond, rest, cycle, certify, arrival_tol, codes,
                    q_out, t_out, steps_out, status, period_out, certified_out, arrival_out,
                    error_out):  # fmt: skip
    """Every row of :func:`planar_failed_motions`, one after the other (each to its own end)."""
    K = np.empty((STAGES + 1, _JOINTS))
    y = np.empty(_JOINTS)
    stage = np.empty(_JOINTS)
    y_new = np.empty(_JOINTS)
    h_field = np.empty(_JOINTS)
    q_star = np.empty(_JOINTS)
    y_old = np.empty(_JOINTS)
    f_old = np.empty(_JOINTS)
    ref = np.empty(_JOINTS)
    normal = np.empty(_JOINTS)
    crossing = np.empty(_JOINTS)
    cycle_start = int(cycle[0])
    for r in range(q0.shape[0]):
        recurrence = recurrence_start()
        period = np.nan
        xd0 = xd[r, 0]
        xd1 = xd[r, 1]
        lk = locked[r]
        for j in range(_JOINTS):
            y[j] = q0[r, j]
        t = 0.0
        nsteps = 0
        code, error = _check(
            links, L, y, xd0, xd1, lk, rcond, xtol, rest_tol, rest, codes, h_field, q_star
        )
        # Arrival: the time the error last entered the ball of radius arrival_tol (NaN
        # while outside), interpolated in log(error) between the accepted steps.
        arrival = 0.0 if error <= arrival_tol else np.nan
        t_old = 0.0
        certified = False
        limit = certify[3]
        if code == codes[0] and certify[0] and error <= limit:
            certified, limit = _certify(links, L, y, xd0, xd1, lk, rcond, xtol, certify, limit,
                                        q_star)  # fmt: skip
            if certified:
                code = codes[1]
        if code == codes[0]:
            _failed_rhs(links, L, y, xd0, xd1, lk, field_rcond, gain, max_speed, K[0])
            # Hairer's starting step, as ode._initial_step.
            d0 = 0.0
            d1 = 0.0
            for j in range(_JOINTS):
                scale = atol + rtol * abs(y[j])
                d0 += (y[j] / scale) ** 2
                d1 += (K[0, j] / scale) ** 2
            d0 = np.sqrt(d0 / _JOINTS)
            d1 = np.sqrt(d1 / _JOINTS)
            h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / max(d1, 1e-300)
            for j in range(_JOINTS):
                stage[j] = y[j] + h0 * K[0, j]
            _failed_rhs(links, L, stage, xd0, xd1, lk, field_rcond, gain, max_speed, K[1])
            d2 = 0.0
            for j in range(_JOINTS):
                scale = atol + rtol * abs(y[j])
                d2 += ((K[1, j] - K[0, j]) / scale) ** 2
            d2 = np.sqrt(d2 / _JOINTS) / h0
            dmax = max(d1, d2)
            h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** 0.2
            h = min(100 * h0, h1)
        while code == codes[0]:
            for s in range(1, STAGES):
                for j in range(_JOINTS):
                    acc = TABLEAU_A[s, 0] * K[0, j]
                    for i in range(1, s):
                        acc += TABLEAU_A[s, i] * K[i, j]
                    stage[j] = y[j] + h * acc
                _failed_rhs(links, L, stage, xd0, xd1, lk, field_rcond, gain, max_speed, K[s])
            for j in range(_JOINTS):
                acc = 0.0
                for i in range(STAGES):
                    acc += TABLEAU_B[i] * K[i, j]
                y_new[j] = y[j] + h * acc
            _failed_rhs(links, L, y_new, xd0, xd1, lk, field_rcond, gain, max_speed,
                        K[STAGES])  # fmt: skip
            total = 0.0
            for j in range(_JOINTS):
                err = 0.0
                for i in range(STAGES + 1):
                    err += TABLEAU_E[i] * K[i, j]
                scale = atol + rtol * max(abs(y[j]), abs(y_new[j]))
                total += (h * err / scale) ** 2
            err_norm = np.sqrt(total / _JOINTS)
            accept = err_norm <= 1.0
            if err_norm == 0.0:
                factor = MAX_FACTOR
            else:
                factor = min(max(SAFETY * err_norm**ERROR_EXPONENT, MIN_FACTOR), MAX_FACTOR)
            if not accept:
                factor = min(factor, 1.0)
            if accept:
                for j in range(_JOINTS):
                    y_old[j] = y[j]
                    f_old[j] = K[0, j]
                t_old = t
                h_old = h
                t += h
                for j in range(_JOINTS):
                    y[j] = y_new[j]
                    K[0, j] = K[STAGES, j]
                nsteps += 1
            h = h * factor
            if accept:
                error_old = error
                code, error = _check(links, L, y, xd0, xd1, lk, rcond, xtol, rest_tol, rest,
                                     codes, h_field, q_star)  # fmt: skip
                if error > arrival_tol:
                    arrival = np.nan
                elif error_old > arrival_tol:
                    if error > 0.0:
                        share = np.log(error_old / arrival_tol) / np.log(error_old / error)
                    else:
                        share = 1.0
                    arrival = t_old + share * (t - t_old)
                if code == codes[0] and certify[0] and error <= limit:
                    certified, limit = _certify(links, L, y, xd0, xd1, lk, rcond, xtol, certify,
                                                limit, q_star)  # fmt: skip
                    if certified:
                        code = codes[1]
                if code == codes[0] and nsteps >= cycle_start:
                    # The recurrence test (fttools.engine.torus.recurrence_step).
                    found = recurrence_step(y_old, y, f_old, K[0], t_old, h_old, t, ref, normal,
                                            crossing, recurrence, cycle)  # fmt: skip
                    if found == found:  # not NaN: the motion is periodic
                        code = codes[5]
                        period = found
                if code == codes[0] and nsteps >= max_steps:
                    code = codes[4]
        for j in range(_JOINTS):
            q_out[r, j] = y[j] if code == codes[4] or code == codes[5] else q_star[j]
        t_out[r] = t
        steps_out[r] = nsteps
        status[r] = code
        period_out[r] = period
        certified_out[r] = certified
        arrival_out[r] = arrival
        error_out[r] = error


def planar_failed_motions(links, cholesky, q0, xd, locked, *, gain, max_speed, rtol, atol, xtol,
                          rest_tol, max_steps, rcond, field_rcond, rest, cycle, certify,
                          codes, arrival_tol=None):  # fmt: skip
    """The failed 3R arm's motions until they stop, compiled.

    What :func:`fttools.theory.motion.simulate_motion` computes for the 3R arm.

    The numpy engine's integration — Dormand–Prince 5(4), its error norm, initial
    step and step control (:mod:`fttools.engine.ode`) — and its stop test after every
    accepted step, row by row: singular ``J``, ``‖x_d − x‖ ≤ xtol``, or the
    gain-free speed below ``rest_tol`` and Newton's method finding an attracting
    equilibrium within reach (then the polished equilibrium is reported), or —
    a periodic motion found by the recurrence test (the numpy engine's batched
    form: :mod:`fttools.theory.recurrence`)
    (``cycle``), or ``max_steps`` accepted steps.

    Parameters
    ----------
    links : array_like, shape (3,)
    cholesky : numpy.ndarray, shape (3, 3), or None
        Cholesky factor of ``W⁻¹`` (``None``: the pseudoinverse).
    q0 : array_like, shape (N, 3)
    xd : array_like, shape (N, 2)
    locked : array_like of bool, shape (N, 3)
    gain, max_speed : float
        ``K_e`` and the speed cap (``inf`` for none): ``σ = min(K_e, max_speed/‖e‖)``.
    rtol, atol, xtol, rest_tol : float
    max_steps : int
    rcond : float
        The singular rule of :class:`fttools.model.field.VelocityField` for the stop test.
    field_rcond : float
        The same rule for the field the motion is integrated in (at most ``rcond``:
        a field zeroed where the motion stops would make steps chatter there).
    rest : sequence of 5 floats
        Newton steps, finite-difference step, least-squares rcond, largest move and
        stability tolerance of the rest test.
    cycle : sequence of 5 floats
        The recurrence test: the accepted steps after which it starts, the distance
        within which a crossing of the section counts as close, the largest gap of a
        return, the relative difference of two periods that make a cycle, and the
        least distance the path must go away between two returns.
    certify : sequence of 9 floats
        The attraction certificate (:mod:`fttools.model.certificate`): whether to try it
        (0 or 1), the Lipschitz constant of ``J``, ``‖L‖``, the largest task error
        at which it is tried, the radius factor, the eigenvalue gap, the largest
        condition number, the Newton steps and the retry factor. A certified row is accepted as
        CORRECT where it is certified, with the configuration it tends to.
    codes : sequence of 6 ints
        The status codes CONTINUE, CORRECT, ERRONEOUS, SINGULAR, NOT_CONVERGED, CYCLING.

    Returns
    -------
    q_final : numpy.ndarray, shape (N, 3)
    status, steps : numpy.ndarray of int, shape (N,)
    t : numpy.ndarray, shape (N,)
    period : numpy.ndarray, shape (N,)
        The period of a cycling row, NaN for the others.
    certified : numpy.ndarray of bool, shape (N,)
        Rows accepted by the certificate.
    arrival : numpy.ndarray, shape (N,)
        When ``‖x_d − x‖`` last entered the ball of radius ``arrival_tol``
        (default ``xtol``) to stay in it until the stop; NaN if outside at the stop.
    error : numpy.ndarray, shape (N,)
        ``‖x_d − x‖`` at the last accepted step.
    """
    q0 = np.ascontiguousarray(q0, dtype=np.float64)
    xd = np.ascontiguousarray(xd, dtype=np.float64)
    locked = np.ascontiguousarray(locked, dtype=np.bool_)
    links = np.ascontiguousarray(links, dtype=np.float64)
    N, n = q0.shape
    if n != 3 or links.shape != (3,) or xd.shape != (N, 2) or locked.shape != (N, 3):
        raise ValueError(f"planar_failed_motions is written for three joints; got {n}")
    L = np.ascontiguousarray(np.eye(3) if cholesky is None else cholesky, dtype=np.float64)
    q_final = np.empty((N, 3))
    t = np.empty(N)
    steps = np.empty(N, dtype=np.int64)
    status = np.empty(N, dtype=np.int64)
    period = np.empty(N)
    certified = np.empty(N, dtype=np.bool_)
    arrival = np.empty(N)
    error = np.empty(N)
    _failed_motions(links, L, q0, xd, locked, float(gain), float(max_speed), float(rtol),
                    float(atol), float(xtol), float(rest_tol), int(max_steps), float(rcond),
                    float(field_rcond), np.asarray(rest, dtype=np.float64),
                    np.asarray(cycle, dtype=np.float64), np.asarray(certify, dtype=np.float64),
                    float(xtol if arrival_tol is None else arrival_tol),
                    np.asarray(codes, dtype=np.int64), q_final, t, steps, status,
                    period, certified, arrival, error)  # fmt: skip
    return q_final, status, steps, t, period, certified, arrival, error


@numba.njit(cache=True, error_model="numpy")
def failed_rhs(links, L, q, xd, locked, rcond, gain, max_speed):
    """The failed 3R arm's ``q̇ = σ(‖e‖) P G e`` at one configuration (the kernel's own field).

    For an integrator stepped from Python (:func:`fttools.engine.ode.continue_stiff`):
    ``links`` (3,), ``L`` the Cholesky factor of ``W⁻¹`` (3, 3), ``q`` (3,),
    ``xd`` (2,), ``locked`` (3,) of bool, and the arguments of
    :func:`planar_failed_motions`.
    """
    out = np.empty(_JOINTS)
    _failed_rhs(links, L, q, xd[0], xd[1], locked, rcond, gain, max_speed, out)
    return out


@numba.njit(cache=True, error_model="numpy")
def failed_check(links, L, q, xd, locked, rcond, xtol, rest_tol, rest, codes):
    """The kernel's stop test at one configuration: ``(code, q_reported)``.

    The arguments as for :func:`failed_rhs` and :func:`planar_failed_motions`
    (``codes[0]``, CONTINUE, to go on).
    """
    h = np.empty(_JOINTS)
    q_star = np.empty(_JOINTS)
    code, _ = _check(
        links, L, q, xd[0], xd[1], locked, rcond, xtol, rest_tol, rest, codes, h, q_star
    )
    return code, q_star
