"""A batched Dormand–Prince 5(4) integrator with one step size per trajectory.

``scipy.integrate.solve_ivp`` integrates one system at a time; the analyses
here integrate thousands of independent trajectories, each stopping at its
own time (when its arm comes to rest). This module advances all live
trajectories together with vectorised stages, keeps a step size and an
error control per trajectory, and retires each one as soon as it is done.

Two drivers share one step (:func:`dp_step`) and one step-size controller
(:func:`step_factor`):

* :func:`integrate` runs each row until a per-row stop test ``check`` returns
  a status code (the failed-arm simulations of :mod:`fttools.theory.numpy_engine` and the
  separatrices of :mod:`fttools.theory.basins`);
* :func:`integrate_at` reports each row at given output times, landing on
  them exactly, and stops a row whose right-hand side reports it ``bad``
  (the healthy-arm straight-line motions of :mod:`fttools.theory.healthy`).

The right-hand sides are autonomous (``y' = f(y)``, the analyses have no
explicit time), so the stage nodes :data:`C` are never evaluated. The
coefficients and the step-size control are those of Hairer, Nørsett & Wanner,
*Solving Ordinary Differential Equations I*, §II.4–5, and the same as scipy's
``RK45`` (``scipy/integrate/_ivp/rk.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "BatchSolution",
    "as_columns",
    "continue_stiff",
    "dp_step",
    "error_norm",
    "integrate",
    "integrate_at",
    "step_factor",
]

# --- The Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, §II.5). ---

#: Stage nodes ``c_i`` (row sums of :data:`A`). Unused by the autonomous stages,
#: kept so that the tableau is complete and can be checked.
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
#: Stage coefficients ``a_ij``, row ``s`` for stage ``s`` (ragged, lower triangle).
#: Python lists of floats, not an array: the stage sums multiply Python floats.
A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
]
#: Weights ``b_i`` of the 5th-order solution (the propagated one: local extrapolation).
B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
#: 5th- minus 4th-order weights over the 7 stages; the 7th stage is ``f`` at the new
#: point, which is also the first stage of the next step (FSAL).
E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])

# --- Step-size control (Hairer, Nørsett & Wanner, §II.4). ---

#: Order of the embedded error estimator: the estimate is ``O(h^5)``.
ERROR_ESTIMATOR_ORDER = 4
#: ``err_norm`` scales like ``h^(order + 1)``, so ``h · err_norm^(-1/5)`` is the
#: step that would have met the tolerance exactly.
ERROR_EXPONENT = -1 / (ERROR_ESTIMATOR_ORDER + 1)
#: Aim a little below that step, so that the next step is likely to be accepted.
SAFETY = 0.9
#: Never shrink by more than this per step: a single large error estimate (e.g.
#: at a kink of the right-hand side) need not mean the step must collapse.
MIN_FACTOR = 0.2
#: Never grow by more than this per step (also the factor for a zero error
#: estimate): the estimate is only asymptotic, a big jump could overshoot.
MAX_FACTOR = 10.0
#: :func:`integrate_at`: the factor after a step with a ``bad`` stage, whatever
#: the error estimate (which is meaningless there): back off firmly.
BAD_STAGE_FACTOR = 0.25
#: :func:`integrate_at`: a step this short that still has a ``bad`` stage means the
#: path itself has reached the bad set (not just a stage off the path): stop the row.
MIN_BAD_STEP = 1e-10
#: :func:`integrate_at`: a step this short makes no progress in double precision for
#: output times of order 1 (the path parameter of ``healthy_motion`` runs over
#: [0, 1]): stop the row rather than loop.
MIN_STEP = 1e-14

#: The status of a row that has not stopped (what ``check`` returns to go on).
CONTINUE = -1


@dataclass
class BatchSolution:
    """The result of :func:`integrate`.

    Attributes
    ----------
    y : numpy.ndarray, shape (N, d)
        Final states (as refined by ``check`` for the rows it stopped).
    t : numpy.ndarray, shape (N,)
        Final times.
    status : numpy.ndarray of int, shape (N,)
        The stop codes returned by ``check``, or ``max_steps_status``.
    steps : numpy.ndarray of int, shape (N,)
        Accepted steps per row.
    paths : list of (t, y) or None
        Per row, the times ``(m,)`` and states ``(m, d)`` of the start and of every
        accepted step, as integrated (``y`` holds the final state as ``check``
        refined it), if ``record``; else ``None``.
    """

    y: np.ndarray
    t: np.ndarray
    status: np.ndarray
    steps: np.ndarray
    paths: list[tuple[np.ndarray, np.ndarray]] | None


def error_norm(err, y, y_new, rtol, atol):
    """RMS norm of the error estimate ``err`` over the components, per row.

    Each component is scaled by ``atol + rtol · max(|y|, |y_new|)``, so that
    ``error_norm <= 1`` means the step meets the tolerances.
    """
    scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
    return np.sqrt(np.mean((err / scale) ** 2, axis=-1))


def _combination(coefficients, stages):
    """``Σ cᵢ kᵢ`` over the nonzero ``cᵢ``, accumulated left to right in a fresh array."""
    terms = [(c, ki) for c, ki in zip(coefficients, stages, strict=False) if c != 0.0]
    c, ki = terms[0]
    out = c * ki
    for c, ki in terms[1:]:
        out += c * ki
    return out


def as_columns(a) -> np.ndarray:
    """``a`` (float64) laid out column by column (Fortran order).

    The states are ``(rows, components)`` with few components: stored column by
    column, every elementwise operation and every per-row broadcast runs over
    contiguous memory, several times faster than over short rows.
    """
    return np.asfortranarray(a, dtype=np.float64)


def _take(a, index):
    """Rows ``index`` of a column-major ``a``, still column-major."""
    return a.T[:, index].T


def dp_step(rhs, y, f, h, rows, rtol, atol):
    """One Dormand–Prince 5(4) step for a batch of rows, each with its own step.

    Parameters
    ----------
    rhs : callable
        ``rhs(y, rows) -> (f, bad)``: derivatives ``(M, d)`` of the states ``y``
        ``(M, d)`` of rows ``rows`` ``(M,)``, and per row whether the evaluation
        is bad (boolean ``(M,)``, or a scalar such as ``False``).
    y, f : numpy.ndarray, shape (M, d)
        States at the start of the step and ``rhs`` there (the first stage).
    h : numpy.ndarray, shape (M,)
        Step lengths.
    rows : numpy.ndarray of int, shape (M,)
        Passed through to ``rhs``.
    rtol, atol : float
        Tolerances of the error norm.

    Returns
    -------
    y_new, f_new : numpy.ndarray, shape (M, d)
        5th-order solution after the step and ``rhs`` there (the next first stage).
    err_norm : numpy.ndarray, shape (M,)
        :func:`error_norm` of the embedded error estimate (``O(h^5)``).
    bad : numpy.ndarray of bool, shape (M,)
        Whether any of the six stages evaluated here was bad.
    """
    hc = h[:, None]
    k = [f]
    bad = np.zeros(y.shape[0], dtype=bool)
    for s in range(1, len(A)):
        # Accumulated in place, term by term in the order of the tableau: the same
        # floating-point operations as the plain sums, without their temporaries.
        dy = _combination(A[s], k)
        dy *= hc
        dy += y
        f_s, bad_s = rhs(dy, rows)
        k.append(f_s)
        bad |= bad_s
    y_new = _combination(B, k)
    y_new *= hc
    y_new += y
    f_new, bad_new = rhs(y_new, rows)
    bad |= bad_new
    k.append(f_new)
    err = _combination(E, k)
    err *= hc
    return y_new, f_new, error_norm(err, y, y_new, rtol, atol), bad


def step_factor(err_norm, accept):
    """The factor for the next step length, per row, from the error norm of this one.

    ``SAFETY · err_norm^ERROR_EXPONENT`` clipped to ``[MIN_FACTOR, MAX_FACTOR]``
    (``MAX_FACTOR`` for a zero error), and at most 1 where the step was rejected.
    """
    with np.errstate(divide="ignore"):
        factor = np.where(err_norm == 0, MAX_FACTOR, SAFETY * err_norm**ERROR_EXPONENT)
    factor = np.clip(factor, MIN_FACTOR, MAX_FACTOR)
    # After a rejection do not grow the step (Hairer's safeguard): the estimate that
    # just failed cannot be trusted to promise a longer step.
    return np.where(accept, factor, np.minimum(factor, 1.0))


def integrate(
    rhs: Callable[[np.ndarray, np.ndarray], np.ndarray],
    y0: np.ndarray,
    check: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    *,
    rtol: float,
    atol: float,
    max_steps: int,
    max_steps_status: int,
    record: bool = False,
    observe: Callable[[np.ndarray, np.ndarray, np.ndarray], None] | None = None,
) -> BatchSolution:
    """Integrate ``y' = rhs(y, rows)`` for every row of ``y0`` until ``check`` stops it.

    All rows start at ``t = 0``. Each row has its own adaptive step; ``check`` is
    called at the start and after every accepted step, and a row stops as soon
    as it returns a code other than :data:`CONTINUE`.

    Parameters
    ----------
    rhs : callable
        ``rhs(y, rows) -> f``: derivatives ``(M, d)`` at the states ``y`` ``(M, d)``
        of the live rows, whose indices into ``y0`` are ``rows`` ``(M,)`` (so that
        per-row parameters can be looked up).
    y0 : array_like, shape (N, d)
        Initial states.
    check : callable
        ``check(y, f, rows) -> (codes, states)``: given states and derivatives,
        per row :data:`CONTINUE` or a final status code, and the states to report
        for the rows that stop (a check may refine them, e.g. by polishing an
        equilibrium; rows that go on keep their integrated state).
    rtol, atol : float
        Relative and absolute tolerances of the local error (:func:`error_norm`).
    max_steps : int
        Budget of accepted steps per row.
    max_steps_status : int
        The status of a row that takes ``max_steps`` steps without stopping.
    record : bool, optional
        Keep every accepted step in :attr:`BatchSolution.paths`.
    observe : callable, optional
        ``observe(t, y, rows)``, called before ``check`` at the start and after
        every accepted step with the times and states of those rows (e.g. to time
        an event without stopping on it).

    Returns
    -------
    BatchSolution

    Examples
    --------
    ``y' = -y`` from ``y = 1`` and ``y = 4``, stopped once ``y <= 1/2``: at
    ``t = ln 2`` and ``t = ln 8`` (to within a step).

    >>> import numpy as np
    >>> from fttools.engine import ode
    >>> def check(y, f, rows):
    ...     return np.where(y[:, 0] <= 0.5, 7, ode.CONTINUE), y
    >>> sol = ode.integrate(lambda y, rows: -y, [[1.0], [4.0]], check, rtol=1e-8,
    ...                     atol=1e-10, max_steps=100, max_steps_status=-2, record=True)
    >>> sol.status.tolist()
    [7, 7]
    >>> bool(np.all(sol.y[:, 0] <= 0.5)) and np.allclose(sol.y[:, 0], np.exp(-sol.t) * [1, 4])
    True
    >>> t1, y1 = sol.paths[1]
    >>> bool(np.all(np.diff(t1) > 0) and t1[-1] == sol.t[1])
    True
    """
    y0 = np.array(y0, dtype=np.float64)
    N, _ = y0.shape
    y = as_columns(y0)
    t = np.zeros(N)
    steps = np.zeros(N, dtype=np.int64)
    status = np.full(N, CONTINUE, dtype=np.int64)
    rec_rows: list[np.ndarray] = []
    rec_t: list[np.ndarray] = []
    rec_y: list[np.ndarray] = []

    def staged(yy, r):
        return rhs(yy, r), False

    rows = np.arange(N)
    f = rhs(y, rows)
    if observe is not None:
        observe(t.copy(), y, rows)
    code0, y_checked = check(y, f, rows)
    status[:] = code0
    y = np.where((status != CONTINUE)[:, None], y_checked, y)
    if record:
        rec_rows.append(rows.copy())
        rec_t.append(t.copy())
        rec_y.append(y.copy())

    live = status == CONTINUE
    rows = np.flatnonzero(live)
    yl, fl, tl = _take(y, rows), as_columns(_take(f, rows)), t[rows]
    h = _initial_step(rhs, yl, fl, rows, rtol, atol)
    nsteps = np.zeros(rows.size, dtype=np.int64)

    while rows.size:
        y_new, f_new, err_norm, _ = dp_step(staged, yl, fl, h, rows, rtol, atol)
        accept = err_norm <= 1.0
        factor = step_factor(err_norm, accept)

        tl = np.where(accept, tl + h, tl)
        yl = np.where(accept[:, None], y_new, yl)
        fl = np.where(accept[:, None], f_new, fl)
        nsteps += accept
        h = h * factor

        code = np.full(rows.size, CONTINUE, dtype=np.int64)
        y_report = yl
        if np.any(accept):
            acc = np.flatnonzero(accept)
            if observe is not None:
                observe(tl[acc], yl[acc], rows[acc])
            code[acc], refined = check(yl[acc], fl[acc], rows[acc])
            y_report = yl.copy()
            y_report[acc] = np.where((code[acc] != CONTINUE)[:, None], refined, yl[acc])
            if record:
                rec_rows.append(rows[acc])
                rec_t.append(tl[acc])
                rec_y.append(yl[acc])
        code = np.where((code == CONTINUE) & (nsteps >= max_steps), max_steps_status, code)
        done = code != CONTINUE
        if np.any(done):
            d = rows[done]
            y[d], t[d], status[d], steps[d] = y_report[done], tl[done], code[done], nsteps[done]
            f[d] = fl[done]
            keep = ~done
            rows, yl, fl, tl, h, nsteps = (
                rows[keep],
                _take(yl, keep),
                _take(fl, keep),
                tl[keep],
                h[keep],
                nsteps[keep],
            )

    paths = None
    if record:
        all_rows = np.concatenate(rec_rows)
        all_t = np.concatenate(rec_t)
        all_y = np.concatenate(rec_y)
        # A stable sort keeps each row's records in the order they were taken (in t).
        order = np.argsort(all_rows, kind="stable")
        counts = np.bincount(all_rows, minlength=N)
        splits = np.cumsum(counts)[:-1]
        paths = list(
            zip(np.split(all_t[order], splits), np.split(all_y[order], splits), strict=True)
        )
    return BatchSolution(y=y, t=t, status=status, steps=steps, paths=paths)


def _initial_step(rhs, y, f, rows, rtol, atol):
    """Hairer's starting step-size heuristic (Solving ODEs I, §II.4), per row.

    The numbers are Hairer's (and scipy's ``select_initial_step``): a first guess
    with a relative change of 1 %, refined by a finite-difference estimate of
    the second derivative.
    """
    if y.shape[0] == 0:
        return np.zeros(0)
    scale = atol + rtol * np.abs(y)
    d0 = np.sqrt(np.mean((y / scale) ** 2, axis=-1))
    d1 = np.sqrt(np.mean((f / scale) ** 2, axis=-1))
    h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
    f1 = rhs(y + h0[:, None] * f, rows)
    d2 = np.sqrt(np.mean(((f1 - f) / scale) ** 2, axis=-1)) / h0
    dmax = np.maximum(d1, d2)
    with np.errstate(divide="ignore"):
        h1 = np.where(dmax <= 1e-15, np.maximum(1e-6, h0 * 1e-3), (0.01 / dmax) ** 0.2)
    return np.minimum(100 * h0, h1)


def integrate_at(
    rhs: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    y0: np.ndarray,
    t_out: np.ndarray,
    *,
    rtol: float,
    atol: float,
    max_steps: int = 100_000,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate ``y' = rhs(y, rows)`` for every row of ``y0`` and report ``y`` at ``t_out``.

    The same Dormand–Prince step and step control as :func:`integrate`; each
    row's step is shortened to land exactly on its next output time, so the
    outputs are integrated values, not interpolants. A row for which any stage
    is ``bad`` (e.g. a singular configuration) retries with a shorter step
    (:data:`BAD_STAGE_FACTOR`), since the bad stage may lie off the path; once
    the step is below :data:`MIN_BAD_STEP` the path itself has met the bad set
    and the row stops: from the first output time it did not reach on, its
    outputs repeat the last one it did reach.

    Parameters
    ----------
    rhs : callable
        ``rhs(y, rows) -> (f, bad)``: derivatives ``(M, d)`` at the states ``y``
        ``(M, d)`` of rows ``rows`` ``(M,)`` (indices into ``y0``), and per row
        whether ``y`` is bad (boolean ``(M,)``).
    y0 : array_like, shape (N, d)
        States at ``t_out[0]``.
    t_out : array_like, shape (K,)
        Increasing output times, ``K >= 2``; the first is the start.
    rtol, atol : float
        Relative and absolute tolerances of the local error (:func:`error_norm`).
    max_steps : int, optional
        A row that takes this many accepted steps stops like a bad one.

    Returns
    -------
    Y : numpy.ndarray, shape (N, K, d)
        The states at ``t_out``.
    stop_index : numpy.ndarray of int, shape (N,)
        Index of the first output time a row did not reach (0 if its start is
        bad), −1 if it reached all.

    Examples
    --------
    ``y' = -y`` at uneven times; the second row is bad once ``y < 0.3``, i.e.
    after ``t = ln(1/0.3) ≈ 1.2``, so it reaches ``t = 1`` but not ``t = 1.5``.

    >>> import numpy as np
    >>> from fttools.engine import ode
    >>> def rhs(y, rows):
    ...     return -y, (rows == 1) & (y[:, 0] < 0.3)
    >>> t_out = [0.0, 0.1, 1.0, 1.5, 3.0]
    >>> Y, stop = ode.integrate_at(rhs, [[1.0], [1.0]], t_out, rtol=1e-9, atol=1e-12)
    >>> stop.tolist()
    [-1, 3]
    >>> np.allclose(Y[0, :, 0], np.exp(-np.array(t_out)))
    True
    >>> Y[1, :, 0].round(4).tolist()
    [1.0, 0.9048, 0.3679, 0.3679, 0.3679]
    """
    y0 = np.array(y0, dtype=np.float64)
    t_out = np.asarray(t_out, dtype=np.float64)
    N, n = y0.shape
    k = t_out.size
    Y = np.empty((N, k, n))
    Y[:, 0] = y0
    stop_index = np.full(N, -1, dtype=np.int64)
    rows = np.arange(N)
    yl = as_columns(y0)
    fl, bad = rhs(yl, rows)
    fl = as_columns(fl)
    if np.any(bad):
        stop_index[bad] = 0
        Y[bad] = yl[bad][:, None, :]
        keep = ~bad
        rows, yl, fl = rows[keep], _take(yl, keep), _take(fl, keep)
    tl = np.full(rows.size, t_out[0])
    nxt = np.ones(rows.size, dtype=np.int64)
    h = _initial_step(lambda y, r: rhs(y, r)[0], yl, fl, rows, rtol, atol)
    h = np.minimum(h, t_out[1] - t_out[0])
    nsteps = np.zeros(rows.size, dtype=np.int64)
    while rows.size:
        h_try = np.minimum(h, t_out[nxt] - tl)
        y_new, f_new, err_norm, failed = dp_step(rhs, yl, fl, h_try, rows, rtol, atol)
        accept = (err_norm <= 1.0) & ~failed
        factor = step_factor(err_norm, accept)
        factor = np.where(failed, BAD_STAGE_FACTOR, factor)
        landed = accept & (h_try >= t_out[nxt] - tl)
        # Landing sets t to the output time itself, not tl + h_try (which may round off).
        tl = np.where(landed, t_out[nxt], np.where(accept, tl + h_try, tl))
        yl = np.where(accept[:, None], y_new, yl)
        fl = np.where(accept[:, None], f_new, fl)
        nsteps += accept
        # A shortened step says nothing about the step the error allows: keep h then.
        h = np.where(accept & (h_try < h), h, h_try * factor)
        if np.any(landed):
            li = np.flatnonzero(landed)
            Y[rows[li], nxt[li]] = yl[li]
            nxt = nxt + landed
        # A bad stage may lie off the path, a step away from it: shrink the step until
        # the stages stay on the path, or the path itself has met the bad set.
        stopped = (failed & (h_try < MIN_BAD_STEP)) | (nsteps >= max_steps) | (h_try < MIN_STEP)
        done = stopped | (nxt >= k)
        if np.any(stopped):
            si = np.flatnonzero(stopped & (nxt < k))
            stop_index[rows[si]] = nxt[si]
            for i in si:
                Y[rows[i], nxt[i] :] = Y[rows[i], nxt[i] - 1]
        if np.any(done):
            keep = ~done
            rows, yl, fl, tl, h, nxt, nsteps = (
                rows[keep],
                _take(yl, keep),
                _take(fl, keep),
                tl[keep],
                h[keep],
                nxt[keep],
                nsteps[keep],
            )
    return Y, stop_index


#: The implicit method of :func:`continue_stiff`: scipy's LSODA (Adams where the
#: problem is not stiff, BDF where it is, switching by itself).
STIFF_METHOD = "LSODA"
#: A horizon no motion reaches: the rows stop by their ``check``, not by time.
_NO_END = 1e12


def continue_stiff(
    rhs, jac, y0, t0, check, *, rtol, atol, max_steps, max_steps_status, observe=None
):
    """Integrate rows with an implicit method from given states and times.

    For rows that exhausted the step budget of :func:`integrate` — near a singular
    configuration the failed arm's field is stiff, and an explicit method crawls
    (:func:`fttools.theory.motion.simulate_motion` starts them again from their start).
    Each row is integrated by :data:`STIFF_METHOD` (``scipy.integrate.LSODA``,
    stepping one step at a time), with ``check`` after every step as in
    :func:`integrate`, until ``check`` stops it or after ``max_steps`` steps.

    Parameters
    ----------
    rhs : callable
        ``rhs(y, rows) -> f`` as for :func:`integrate`.
    jac : callable or None
        ``jac(y, row) -> (d, d)``, the Jacobian of ``rhs`` at one state of row
        ``row`` (``None``: LSODA's finite differences).
    y0 : array_like, shape (N, d)
    t0 : array_like, shape (N,)
        The states and times to start from.
    check : callable
        As for :func:`integrate`.
    rtol, atol : float
    max_steps : int
        Steps of the implicit method per row.
    max_steps_status : int
    observe : callable, optional
        As for :func:`integrate`: at the start and after every step.

    Returns
    -------
    BatchSolution
        ``steps`` counts the implicit method's steps.

    Examples
    --------
    A stiff linear system, ``y' = −1000 (y − 1)``, stopped once ``y > 0.99``:

    >>> import numpy as np
    >>> from fttools.engine import ode
    >>> sol = ode.continue_stiff(
    ...     lambda y, rows: -1000.0 * (y - 1.0), None, [[0.0]], [0.0],
    ...     lambda y, f, rows: (np.where(y[:, 0] > 0.99, 7, ode.CONTINUE), y),
    ...     rtol=1e-8, atol=1e-10, max_steps=1000, max_steps_status=-2)
    >>> sol.status.tolist(), bool(sol.t[0] < 0.01)
    ([7], True)
    """
    from scipy.integrate import LSODA

    y0 = np.array(y0, dtype=np.float64)
    t0 = np.array(t0, dtype=np.float64)
    N = y0.shape[0]
    y, t = y0.copy(), t0.copy()
    status = np.full(N, max_steps_status, dtype=np.int64)
    steps = np.zeros(N, dtype=np.int64)
    for r in range(N):
        rows = np.array([r])

        def fun(_, yy, rows=rows):
            return rhs(yy[None], rows)[0]

        jacobian = None if jac is None else (lambda _, yy, r=r: jac(yy, r))
        solver = LSODA(fun, t0[r], y0[r], _NO_END, rtol=rtol, atol=atol, jac=jacobian)
        if observe is not None:
            observe(t0[r : r + 1], y0[r][None], rows)
        while steps[r] < max_steps:
            solver.step()
            if solver.status == "failed":  # the step size underflowed: no decision
                break
            steps[r] += 1
            if observe is not None:
                observe(np.array([solver.t]), solver.y[None], rows)
            code, state = check(solver.y[None], fun(solver.t, solver.y)[None], rows)
            y[r], t[r] = solver.y, solver.t
            if code[0] != CONTINUE:
                status[r], y[r] = code[0], state[0]
                break
    return BatchSolution(y=y, t=t, status=status, steps=steps, paths=None)
