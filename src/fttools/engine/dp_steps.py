"""The Dormand–Prince 5(4) step of :mod:`fttools.engine.ode` for one trajectory, compiled.

The pieces the planar chain's kernels share (:mod:`fttools.engine.chain_kernel`,
:mod:`fttools.engine.chain_paths`), each the numpy integrator's arithmetic for one row:
Hairer's starting step in its two halves around the second evaluation of the field
(:func:`start_guess`, :func:`start_step`), a stage's state (:func:`stage_state`), the
5th-order solution (:func:`solution`), the error norm of the embedded estimate
(:func:`embedded_error_norm`) and the next step's factor (:func:`row_step_factor`). The
stages ``K`` are an array ``(7, n)``: the six of the step and the field at its end (FSAL).
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine import ode

__all__ = [
    "embedded_error_norm",
    "row_step_factor",
    "solution",
    "stage_state",
    "start_guess",
    "start_step",
]

#: The number of stages of a step (the seventh row of ``K`` is the field at its end).
STAGES = len(ode.A)
#: The tableau as square arrays and the step-size control's constants, the compiled kernels'
#: one copy of :mod:`fttools.engine.ode`'s (the 3R kernel's inline step reads them too).
TABLEAU_A = np.zeros((STAGES, STAGES))
for _s, _row in enumerate(ode.A):
    TABLEAU_A[_s, : len(_row)] = _row
TABLEAU_B = np.asarray(ode.B, dtype=np.float64)
TABLEAU_E = np.asarray(ode.E, dtype=np.float64)
SAFETY = float(ode.SAFETY)
MIN_FACTOR = float(ode.MIN_FACTOR)
MAX_FACTOR = float(ode.MAX_FACTOR)
ERROR_EXPONENT = float(ode.ERROR_EXPONENT)


@numba.njit(cache=True, inline="always", error_model="numpy")
def start_guess(y, f, rtol, atol, stage):
    """The first half of ``ode._initial_step``: ``(h0, d1)``, and ``stage = y + h0 f``."""
    n = y.size
    d0 = 0.0
    d1 = 0.0
    for j in range(n):
        sc = atol + rtol * abs(y[j])
        d0 += (y[j] / sc) ** 2
        d1 += (f[j] / sc) ** 2
    d0 = np.sqrt(d0 / n)
    d1 = np.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / max(d1, 1e-300)
    for j in range(n):
        stage[j] = y[j] + h0 * f[j]
    return h0, d1


@numba.njit(cache=True, inline="always", error_model="numpy")
def start_step(y, f0, f1, h0, d1, rtol, atol):
    """The second half: the starting step from the field ``f1`` at ``y + h0 f0``."""
    n = y.size
    d2 = 0.0
    for j in range(n):
        sc = atol + rtol * abs(y[j])
        d2 += ((f1[j] - f0[j]) / sc) ** 2
    d2 = np.sqrt(d2 / n) / h0
    dmax = max(d1, d2)
    h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** 0.2
    return min(100 * h0, h1)


@numba.njit(cache=True, inline="always", error_model="numpy")
def stage_state(K, y, h, s, out):
    """The state where stage ``s`` (1..5) is evaluated, into ``out``."""
    for j in range(y.size):
        acc = TABLEAU_A[s, 0] * K[0, j]
        for i in range(1, s):
            acc += TABLEAU_A[s, i] * K[i, j]
        out[j] = y[j] + h * acc


@numba.njit(cache=True, inline="always", error_model="numpy")
def solution(K, y, h, out):
    """The 5th-order solution after the step, into ``out``."""
    for j in range(y.size):
        acc = 0.0
        for i in range(STAGES):
            acc += TABLEAU_B[i] * K[i, j]
        out[j] = y[j] + h * acc


@numba.njit(cache=True, inline="always", error_model="numpy")
def embedded_error_norm(K, y, y_new, h, rtol, atol):
    """:func:`fttools.engine.ode.error_norm` of the step's embedded error estimate."""
    n = y.size
    total = 0.0
    for j in range(n):
        err = 0.0
        for i in range(STAGES + 1):
            err += TABLEAU_E[i] * K[i, j]
        sc = atol + rtol * max(abs(y[j]), abs(y_new[j]))
        total += (h * err / sc) ** 2
    return np.sqrt(total / n)


@numba.njit(cache=True, inline="always", error_model="numpy")
def row_step_factor(err_norm, accept):
    """:func:`fttools.engine.ode.step_factor` of one row."""
    if err_norm == 0.0:
        factor = MAX_FACTOR
    else:
        factor = min(max(SAFETY * err_norm**ERROR_EXPONENT, MIN_FACTOR), MAX_FACTOR)
    return factor if accept else min(factor, 1.0)
