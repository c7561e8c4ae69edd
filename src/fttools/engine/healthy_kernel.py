"""The compiled healthy-path kernel of the 3R arm (numba): paper §V, eqs. 5–6.

The nominal trajectories of §V — ``dq/ds = G(q) (x_d − x_0)`` from every start
configuration of a sweep, reported at evenly spaced ``s`` (eqs. 5–6 along the
straight task-space line) — are most of a sweep's work. The batched numpy
integrator (:func:`fttools.engine.ode.integrate_at`) cannot get much faster: six sines
and cosines per evaluation are half of its time, every operation allocates,
and the rows that need many steps (those that pass near a singular
configuration) leave the batch small and the per-call overhead large.

:func:`planar_paths` integrates the trajectories compiled, :data:`_LANES` side
by side, each lane taking the next trajectory as soon as its own ends (so the
rows that need many steps never leave the others waiting). The method is
DOP853 (:mod:`fttools.engine.dop853`: order 8, its combined 5th/3rd-order error norm,
and its 7th-order dense output for the samples inside a step): at the
sweep's tolerances it takes about a quarter of the steps of the
Dormand–Prince 5(4) pair, and the dense output reaches the 51 samples of a
path without landing on them (landing had cost 40 % of the 5(4) kernel's
steps; the 4th-order dense output of that pair is too coarse for 1e-9 rad).
Step-size control, initial step and the handling of singular stages are
those of :func:`fttools.engine.ode.integrate_at` (constants read from
:mod:`fttools.engine.ode`), with DOP853's exponent ``−1/8``. The state is augmented,
without trigonometry: besides ``q`` it carries the cosines and sines of the
absolute link angles ``θ_k = q_1 + … + q_k``, which move by
``d(cos θ_k)/ds = −ω_k sin θ_k`` and ``d(sin θ_k)/ds = ω_k cos θ_k``
(``ω_k = q̇_1 + … + q̇_k``), so that the Jacobian costs products and sums only.
The exact solution keeps them equal to ``cos`` and ``sin`` of ``q``; all nine
components are in the error control, so the integrated ones stay within the
integration error of each other. The tests bound the error of the paths
against a tight scipy DOP853 solution and compare them with the numpy
Dormand–Prince 5(4) engine, which shares no code with this one.

The kernel is compiled on first use and cached on disk by numba. Its failed-arm
counterpart is :mod:`fttools.engine.failed_kernel`; the Gram solve both use is
:func:`fttools.engine.planar3r.gram_solve`.
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine import dop853, ode
from fttools.engine.planar3r import JOINTS, gram_solve

__all__ = ["planar_paths"]

_A = np.ascontiguousarray(dop853.A, dtype=np.float64)
_B = np.ascontiguousarray(dop853.B, dtype=np.float64)
_E3 = np.ascontiguousarray(dop853.E3, dtype=np.float64)
_E5 = np.ascontiguousarray(dop853.E5, dtype=np.float64)
_D = np.ascontiguousarray(dop853.D, dtype=np.float64)
_STAGES = dop853.N_STAGES
_EXTENDED = dop853.N_STAGES_EXTENDED


def _terms(weights):
    """The nonzero weights of each row, as indices padded with −1 (the sums skip the zeros)."""
    weights = np.atleast_2d(weights)
    terms = np.full(weights.shape, -1, dtype=np.int64)
    for row, w in enumerate(weights):
        nonzero = np.flatnonzero(w)
        terms[row, : nonzero.size] = nonzero
    return terms


_A_TERMS = _terms(_A)
_B_TERMS = np.flatnonzero(_B)
#: E3 and E5 weigh the same stages (the evaluation at the new point is in neither).
_E_TERMS = np.flatnonzero(np.abs(_E3) + np.abs(_E5))
_D_TERMS = np.flatnonzero(np.abs(_D).sum(axis=0))
#: The kernel is written out for the 3R arm: three joint angles, plus the cosines
#: and sines of the three absolute link angles in the state.
_JOINTS = JOINTS
_DIM = 3 * _JOINTS
_SAFETY = float(ode.SAFETY)
_ERROR_EXPONENT = -1.0 / (dop853.ERROR_ESTIMATOR_ORDER + 1)
_MIN_FACTOR = float(ode.MIN_FACTOR)
_MAX_FACTOR = float(ode.MAX_FACTOR)
_BAD_STAGE_FACTOR = float(ode.BAD_STAGE_FACTOR)
_MIN_BAD_STEP = float(ode.MIN_BAD_STEP)
_MIN_STEP = float(ode.MIN_STEP)
#: Weight of the 3rd-order estimate in DOP853's error norm (Hairer's code).
_E3_WEIGHT = 0.01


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
    ``v = G d`` (:func:`~fttools.engine.planar3r.gram_solve`; zero where singular) and
    ``ω_k = v_1 + … + v_k``,
    the rate of the absolute link angle ``θ_k``; the Jacobian rows ``a, b`` in
    closed form from the cosines and sines. Returns True where singular.
    """
    b2 = links[2] * Y[5, lane]
    a2 = -links[2] * Y[8, lane]
    a1 = -links[1] * Y[7, lane] + a2
    b1 = links[1] * Y[4, lane] + b2
    a0 = -links[0] * Y[6, lane] + a1
    b0 = links[0] * Y[3, lane] + b1
    v0, v1, v2, bad = gram_solve(L, a0, a1, a2, b0, b1, b2, D[0, lane], D[1, lane], rcond)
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
    h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** -_ERROR_EXPONENT
    return min(min(100 * h0, h1), t_out[t_out.shape[0] - 1] - t_out[0])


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
def _stage_state(weights, terms, K, Y, h, out):
    """``out = Y + h Σ weights[i] K[i]`` over ``terms`` (the nonzero weights, −1 ends them)."""
    first = terms[0]
    for j in range(out.shape[0]):
        for lane in range(out.shape[1]):
            out[j, lane] = weights[first] * K[first, j, lane]
        for i in terms[1:]:
            if i < 0:
                break
            for lane in range(out.shape[1]):
                out[j, lane] += weights[i] * K[i, j, lane]
        for lane in range(out.shape[1]):
            out[j, lane] = Y[j, lane] + h[lane] * out[j, lane]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _dense_coefficients(Y, y_new, K, h, lane, F):
    """The coefficients ``F`` (7, 3) of DOP853's dense output of the joint angles over a step.

    Those of scipy's ``Dop853DenseOutput``: ``F_0 = Δy``, ``F_1 = h f_0 − Δy``,
    ``F_2 = 2Δy − h (f_1 + f_0)`` and ``F_3…F_6 = h D K``.
    """
    for j in range(_JOINTS):
        delta = y_new[j, lane] - Y[j, lane]
        F[0, j] = delta
        F[1, j] = h * K[0, j, lane] - delta
        F[2, j] = 2.0 * delta - h * (K[_STAGES, j, lane] + K[0, j, lane])
        for k in range(_D.shape[0]):
            dk = 0.0
            for i in _D_TERMS:
                dk += _D[k, i] * K[i, j, lane]
            F[3 + k, j] = h * dk


@numba.njit(cache=True, inline="always", error_model="numpy")
def _dense(Y, F, x, lane, q):
    """The dense output at ``t + x h`` into ``q``: ``F`` summed from the highest term down,
    with the factors ``x`` and ``1 − x`` alternating (scipy's order of operations)."""
    for j in range(_JOINTS):
        value = 0.0
        for k in range(F.shape[0] - 1, -1, -1):
            value += F[k, j]
            value *= x if (k % 2 == 0) else 1.0 - x
        q[j] = Y[j, lane] + value


@numba.njit(cache=True, error_model="numpy")
def _integrate_lanes(links, L, q0, d, t_out, rtol, atol, rcond, max_steps, out, stop):
    """Every trajectory of :func:`planar_paths`, :data:`_LANES` at a time, refilled as they end."""
    W = _LANES
    k_out = t_out.shape[0]
    t_end = t_out[k_out - 1]
    Y = np.zeros((_DIM, W))
    Y[3, :] = 1.0  # a harmless state for an idle lane
    D = np.zeros((2, W))
    K = np.zeros((_EXTENDED, _DIM, W))
    stage = np.zeros((_DIM, W))
    y_new = np.zeros((_DIM, W))
    row = np.full(W, -1)
    h = np.zeros(W)
    h_try = np.zeros(W)
    t = np.zeros(W)
    nxt = np.ones(W, dtype=np.int64)
    nsteps = np.zeros(W, dtype=np.int64)
    failed = np.zeros(W, dtype=np.bool_)
    accept = np.zeros(W, dtype=np.bool_)
    dense = np.zeros(W, dtype=np.bool_)
    err5 = np.zeros(W)
    err3 = np.zeros(W)
    q = np.empty(_JOINTS)
    F = np.empty((dop853.INTERPOLATOR_POWER, _JOINTS))
    following = 0
    for lane in range(W):
        following = _refill(links, L, q0, d, t_out, rtol, atol, rcond, following, lane,
                            Y, D, K, stage, out, stop, row, h, t, nxt, nsteps)  # fmt: skip
    live = 0
    for lane in range(W):
        live += row[lane] >= 0
    while live > 0:
        for lane in range(W):
            h_try[lane] = min(h[lane], t_end - t[lane]) if row[lane] >= 0 else 0.0
            failed[lane] = False
        for s in range(1, _STAGES):
            _stage_state(_A[s], _A_TERMS[s], K, Y, h_try, stage)
            for lane in range(W):
                failed[lane] |= _field_lane(links, L, stage, D, rcond, K, s, lane)
        _stage_state(_B, _B_TERMS, K, Y, h_try, y_new)
        for lane in range(W):
            failed[lane] |= _field_lane(links, L, y_new, D, rcond, K, _STAGES, lane)
        # DOP853's error norm: |h| ‖e5‖² / √((‖e5‖² + 0.01 ‖e3‖²) · dim), scaled per component.
        for lane in range(W):
            err5[lane] = 0.0
            err3[lane] = 0.0
        for j in range(_DIM):
            for lane in range(W):
                e5 = 0.0
                e3 = 0.0
                for i in _E_TERMS:
                    e5 += _E5[i] * K[i, j, lane]
                    e3 += _E3[i] * K[i, j, lane]
                scale = atol + rtol * max(abs(Y[j, lane]), abs(y_new[j, lane]))
                err5[lane] += (e5 / scale) ** 2
                err3[lane] += (e3 / scale) ** 2
        any_dense = False
        for lane in range(W):
            if row[lane] < 0:
                accept[lane] = False
                dense[lane] = False
                continue
            if err5[lane] == 0.0 and err3[lane] == 0.0:
                err5[lane] = 0.0
            else:
                err5[lane] = (
                    h_try[lane]
                    * err5[lane]
                    / np.sqrt((err5[lane] + _E3_WEIGHT * err3[lane]) * _DIM)
                )
            accept[lane] = err5[lane] <= 1.0 and not failed[lane]
            t_new = t_end if h_try[lane] >= t_end - t[lane] else t[lane] + h_try[lane]
            # A sample inside the step (or at its end, short of the last) needs the dense output.
            dense[lane] = accept[lane] and t_out[nxt[lane]] <= t_new and nxt[lane] < k_out - 1
            any_dense |= dense[lane]
        if any_dense:
            for s in range(_STAGES + 1, _EXTENDED):
                _stage_state(_A[s], _A_TERMS[s], K, Y, h_try, stage)
                for lane in range(W):
                    if dense[lane] and _field_lane(links, L, stage, D, rcond, K, s, lane):
                        failed[lane] = True
                        accept[lane] = False
        for lane in range(W):
            r = row[lane]
            if r < 0:
                continue
            err_norm = err5[lane]
            landed = h_try[lane] >= t_end - t[lane]
            if accept[lane]:
                t_new = t_end if landed else t[lane] + h_try[lane]
                if dense[lane]:
                    _dense_coefficients(Y, y_new, K, h_try[lane], lane, F)
                while nxt[lane] < k_out - 1 and t_out[nxt[lane]] <= t_new:
                    x = (t_out[nxt[lane]] - t[lane]) / h_try[lane]
                    _dense(Y, F, x, lane, q)
                    for k in range(_JOINTS):
                        out[r, nxt[lane], k] = q[k]
                    nxt[lane] += 1
                if landed:
                    for k in range(_JOINTS):
                        out[r, k_out - 1, k] = y_new[k, lane]
                    nxt[lane] = k_out
                t[lane] = t_new
                for j in range(_DIM):
                    Y[j, lane] = y_new[j, lane]
                    K[0, j, lane] = K[_STAGES, j, lane]
                nsteps[lane] += 1
            if failed[lane]:
                factor = _BAD_STAGE_FACTOR
            else:
                if err_norm == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = _SAFETY * err_norm**_ERROR_EXPONENT
                factor = min(max(factor, _MIN_FACTOR), _MAX_FACTOR)
                if not accept[lane]:
                    factor = min(factor, 1.0)
            h[lane] = h_try[lane] * factor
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

    What :func:`fttools.theory.healthy.healthy_motion` computes for the 3R arm: DOP853
    on the augmented state of the module docstring, the samples from its dense
    output (the step control, singular rule and stopping of
    :func:`fttools.engine.ode.integrate_at`), then at every sample reached one Gauss–Newton step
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
        Tolerances of the local error (:func:`fttools.engine.ode.error_norm`).
    rcond : float
        The singular rule of :class:`fttools.model.field.VelocityField`.
    max_steps : int, optional
        A row that takes this many accepted steps stops like a singular one.

    Returns
    -------
    Y : numpy.ndarray, shape (N, K, 3)
        The corrected configurations.
    X : numpy.ndarray, shape (N, K, 2)
        ``f(Y)``.
    stop_index : numpy.ndarray of int, shape (N,)
        As :func:`fttools.engine.ode.integrate_at`: the first sample a row did not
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
    >>> from fttools.engine.healthy_kernel import planar_paths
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
