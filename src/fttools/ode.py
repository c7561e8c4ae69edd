"""A batched Dormand–Prince 5(4) integrator with one step size per trajectory.

``scipy.integrate.solve_ivp`` integrates one system at a time; the analyses
here integrate thousands of independent trajectories, each stopping at its
own time (when its arm comes to rest). This integrator advances all live
trajectories together with vectorised stages, keeps a step size and an
error control per trajectory, and retires each one as soon as its stop test
says so. The coefficients and the step-size control are those of
Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.4–5 (the same as scipy's RK45).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
]
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
# Difference between the 5th- and 4th-order weights (7 stages, FSAL).
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])

CONTINUE = -1


@dataclass
class BatchSolution:
    y: np.ndarray  # final states, (N, d)
    t: np.ndarray  # final times, (N,)
    status: np.ndarray  # stop codes returned by `check`, or `max_steps_status`
    steps: np.ndarray  # accepted steps per trajectory
    paths: list[tuple[np.ndarray, np.ndarray]] | None  # per trajectory (t, y), if recorded


def _error_norm(err, y, y_new, rtol, atol):
    scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
    return np.sqrt(np.mean((err / scale) ** 2, axis=-1))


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
) -> BatchSolution:
    """Integrate ``y' = rhs(y, rows)`` for every row of ``y0`` until ``check`` stops it.

    ``rhs(y, rows)`` gets the states of the live rows and their indices into
    ``y0`` (so per-row parameters can be looked up). ``check(y, f, rows)``
    gets states and derivatives after each accepted step and returns, per row,
    ``(codes, states)``: per row ``CONTINUE`` or a final status code, and the
    states to report for the rows that stop (a check may refine them, e.g. by
    polishing an equilibrium). A row that takes ``max_steps`` steps without
    stopping gets ``max_steps_status``.
    """
    y0 = np.array(y0, dtype=np.float64)
    N, _ = y0.shape
    y = y0.copy()
    t = np.zeros(N)
    steps = np.zeros(N, dtype=np.int64)
    status = np.full(N, CONTINUE, dtype=np.int64)
    rec_rows: list[np.ndarray] = []
    rec_t: list[np.ndarray] = []
    rec_y: list[np.ndarray] = []

    rows = np.arange(N)
    f = rhs(y, rows)
    code0, y_checked = check(y, f, rows)
    status[:] = code0
    y = np.where((status != CONTINUE)[:, None], y_checked, y)
    if record:
        rec_rows.append(rows.copy())
        rec_t.append(t.copy())
        rec_y.append(y.copy())

    live = status == CONTINUE
    rows = np.flatnonzero(live)
    yl, fl, tl = y[rows], f[rows], t[rows]
    h = _initial_step(rhs, yl, fl, rows, rtol, atol)
    nsteps = np.zeros(rows.size, dtype=np.int64)

    while rows.size:
        k = [fl]
        for s in range(1, 6):
            dy = sum(a * ki for a, ki in zip(_A[s], k, strict=False))
            k.append(rhs(yl + h[:, None] * dy, rows))
        y_new = yl + h[:, None] * sum(b * ki for b, ki in zip(_B, k, strict=False) if b != 0.0)
        f_new = rhs(y_new, rows)
        k.append(f_new)
        err = h[:, None] * sum(e * ki for e, ki in zip(_E, k, strict=False) if e != 0.0)
        err_norm = _error_norm(err, yl, y_new, rtol, atol)
        accept = err_norm <= 1.0
        with np.errstate(divide="ignore"):
            factor = np.where(err_norm == 0, 10.0, 0.9 * err_norm ** (-0.2))
        factor = np.clip(factor, 0.2, 10.0)
        # After a rejection do not grow the step (Hairer's safeguard).
        factor = np.where(accept, factor, np.minimum(factor, 1.0))

        tl = np.where(accept, tl + h, tl)
        yl = np.where(accept[:, None], y_new, yl)
        fl = np.where(accept[:, None], f_new, fl)
        nsteps += accept
        h = h * factor

        code = np.full(rows.size, CONTINUE, dtype=np.int64)
        y_report = yl
        if np.any(accept):
            acc = np.flatnonzero(accept)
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
                yl[keep],
                fl[keep],
                tl[keep],
                h[keep],
                nsteps[keep],
            )

    paths = None
    if record:
        all_rows = np.concatenate(rec_rows)
        all_t = np.concatenate(rec_t)
        all_y = np.concatenate(rec_y)
        order = np.argsort(all_rows, kind="stable")
        counts = np.bincount(all_rows, minlength=N)
        splits = np.cumsum(counts)[:-1]
        paths = list(
            zip(np.split(all_t[order], splits), np.split(all_y[order], splits), strict=True)
        )
    return BatchSolution(y=y, t=t, status=status, steps=steps, paths=paths)


def _initial_step(rhs, y, f, rows, rtol, atol):
    """Hairer's starting step-size heuristic (Solving ODEs I, §II.4), per row."""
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

    The same Dormand–Prince pair and step control as :func:`integrate`; each
    row's step is shortened to land exactly on its next output time, so the
    outputs are integrated values, not interpolants. ``rhs(y, rows)`` returns
    ``(f, bad)``: a row for which any stage is ``bad`` (e.g. a singular
    configuration) stops, and from the first output time it did not reach
    on, its outputs repeat the last one it did reach.

    Returns
    -------
    Y : numpy.ndarray, shape (N, len(t_out), n)
    stop_index : numpy.ndarray of int, shape (N,)
        Index of the first output time a row did not reach (0 if its start is
        bad), −1 if it reached all.
    """
    y0 = np.array(y0, dtype=np.float64)
    t_out = np.asarray(t_out, dtype=np.float64)
    N, n = y0.shape
    k = t_out.size
    Y = np.empty((N, k, n))
    Y[:, 0] = y0
    stop_index = np.full(N, -1, dtype=np.int64)
    rows = np.arange(N)
    yl = y0.copy()
    fl, bad = rhs(yl, rows)
    if np.any(bad):
        stop_index[bad] = 0
        Y[bad] = yl[bad][:, None, :]
        keep = ~bad
        rows, yl, fl = rows[keep], yl[keep], fl[keep]
    tl = np.full(rows.size, t_out[0])
    nxt = np.ones(rows.size, dtype=np.int64)
    h = _initial_step(lambda y, r: rhs(y, r)[0], yl, fl, rows, rtol, atol)
    h = np.minimum(h, t_out[1] - t_out[0])
    nsteps = np.zeros(rows.size, dtype=np.int64)
    while rows.size:
        h_try = np.minimum(h, t_out[nxt] - tl)
        kk = [fl]
        failed = np.zeros(rows.size, dtype=bool)
        for s in range(1, 6):
            dy = sum(a * ki for a, ki in zip(_A[s], kk, strict=False))
            f_s, b_s = rhs(yl + h_try[:, None] * dy, rows)
            kk.append(f_s)
            failed |= b_s
        y_new = yl + h_try[:, None] * sum(b * ki for b, ki in zip(_B, kk, strict=False) if b != 0.0)
        f_new, b_new = rhs(y_new, rows)
        failed |= b_new
        kk.append(f_new)
        err = h_try[:, None] * sum(e * ki for e, ki in zip(_E, kk, strict=False) if e != 0.0)
        err_norm = _error_norm(err, yl, y_new, rtol, atol)
        accept = (err_norm <= 1.0) & ~failed
        with np.errstate(divide="ignore"):
            factor = np.where(err_norm == 0, 10.0, 0.9 * err_norm ** (-0.2))
        factor = np.clip(factor, 0.2, 10.0)
        factor = np.where(accept, factor, np.minimum(factor, 1.0))
        factor = np.where(failed, 0.25, factor)
        landed = accept & (h_try >= t_out[nxt] - tl)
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
        stopped = (failed & (h_try < 1e-10)) | (nsteps >= max_steps) | (h_try < 1e-14)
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
                yl[keep],
                fl[keep],
                tl[keep],
                h[keep],
                nxt[keep],
                nsteps[keep],
            )
    return Y, stop_index
