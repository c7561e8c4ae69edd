"""The recurrence test of the numpy engine, batched: motions that never rest (paper §IV).

Item 7 of the engine contract (:mod:`fttools.theory.engines`), the algorithm of
the compiled kernel (:mod:`fttools.engine.failed_kernel`), with its settings
(:data:`~fttools.theory.engine_base.CYCLE_START_STEPS` …), written over the rows
still running at once. From ``CYCLE_START_STEPS`` accepted steps on, a row takes
a plane through its current point normal to its velocity there (on the torus:
differences of angles are wrapped to ``[−π, π]``); after each accepted step it
looks for a forward crossing of the plane within ``CYCLE_NEAR`` rad of the
point, located on the step's cubic Hermite interpolant (error ``O(h⁴)``) by
Newton's method from the linear guess. Each crossing becomes the next
reference; two consecutive returns within ``CYCLE_TOL`` rad, each after an
excursion of at least ``CYCLE_MIN_SIZE``, whose times agree to
``CYCLE_PERIOD_RTOL``, make the row :attr:`~fttools.theory.outcomes.Outcome.CYCLING`
with the later of the two as its period.

Examples
--------
A point turning about the origin at unit angular speed, ``(cos t, sin t)`` taken
as two angles: its period is ``2π``.

>>> import numpy as np
>>> from fttools.theory.engine_base import CYCLE_START_STEPS
>>> from fttools.theory.recurrence import RecurrenceTest
>>> test = RecurrenceTest(1, 2)
>>> rows, h = np.array([0]), 0.05
>>> for k in range(CYCLE_START_STEPS + 400):
...     t = k * h
...     q, f = np.array([[np.cos(t), np.sin(t)]]), np.array([[-np.sin(t), np.cos(t)]])
...     if test.step(np.array([t]), q, f, rows, np.array([True]))[0]:
...         break
>>> round(float(test.period[0]), 9)
6.283185307
"""

from __future__ import annotations

import numpy as np

from fttools.theory.engine_base import (
    CYCLE_MIN_SIZE,
    CYCLE_NEAR,
    CYCLE_PERIOD_RTOL,
    CYCLE_START_STEPS,
    CYCLE_TOL,
)

__all__ = ["RecurrenceTest", "section_crossing"]

#: Newton steps on the Hermite interpolant (as the compiled kernel).
_CROSSING_NEWTON_STEPS = 4


def _wrapped(d):
    """``d`` wrapped to ``[−π, π]`` (the compiled kernel's formula, for the same rounding)."""
    return d - 2.0 * np.pi * np.round(d / (2.0 * np.pi))


def section_crossing(y0, y1, f0, f1, h, ref, normal):
    """Where each step from ``y0`` to ``y1`` crosses the plane through ``ref`` normal to ``normal``.

    Rows of steps at once: ``y0``, ``y1``, ``f0``, ``f1`` (the derivatives at the
    step's ends), ``ref`` and ``normal`` of shape ``(K, n)``, ``h`` of shape ``(K,)``.
    On the cubic Hermite interpolant, written as an offset from ``y0`` (wrapped
    about ``ref``), by Newton's method from the linear guess, clamped to the step.
    Returns the fraction ``α`` of each step ``(K,)`` and the crossing ``(K, n)``
    (the point at the last Newton iterate before the final update, as the kernel).
    """
    base = _wrapped(y0 - ref)
    dy = y1 - y0
    s0 = np.sum(normal * base, axis=-1)
    s1 = np.sum(normal * (base + dy), axis=-1)
    a = -s0 / (s1 - s0)
    crossing = np.empty_like(y0)
    going = np.ones(a.shape, dtype=bool)
    hf0, hf1 = h[:, None] * f0, h[:, None] * f1
    for _ in range(_CROSSING_NEWTON_STEPS):
        a2 = a * a
        a3 = a2 * a
        h10, h01, h11 = a3 - 2 * a2 + a, -2 * a3 + 3 * a2, a3 - a2
        d10, d01, d11 = 3 * a2 - 4 * a + 1, -6 * a2 + 6 * a, 3 * a2 - 2 * a
        p = base + h10[:, None] * hf0 + h01[:, None] * dy + h11[:, None] * hf1
        dp = d10[:, None] * hf0 + d01[:, None] * dy + d11[:, None] * hf1
        side = np.sum(normal * p, axis=-1)
        slope = np.sum(normal * dp, axis=-1)
        crossing[going] = ref[going] + p[going]
        going &= slope != 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(going, np.clip(a - side / slope, 0.0, 1.0), a)
    return a, crossing


class RecurrenceTest:
    """The recurrence test's state for ``M`` rows of ``n`` joints, stepped in batches.

    Call :meth:`step` at the start and after every accepted step with the rows
    checked (the first call of a row only records its point). ``period`` holds
    the period of the rows found cycling, NaN for the others.
    """

    def __init__(self, M: int, n: int):
        self.seen = np.zeros(M, dtype=bool)
        self.steps = np.zeros(M, dtype=np.int64)
        self.t_old = np.zeros(M)
        self.y_old = np.zeros((M, n))
        self.f_old = np.zeros((M, n))
        self.watching = np.zeros(M, dtype=bool)
        self.ref = np.zeros((M, n))
        self.normal = np.zeros((M, n))
        self.t_ref = np.zeros(M)
        self.excursion = np.zeros(M)
        self.last_period = np.full(M, -1.0)
        self.period = np.full(M, np.nan)

    def reset(self, which) -> None:
        """Rows ``which`` start again (their next call records the start)."""
        self.seen[which], self.steps[which], self.watching[which] = False, 0, False
        self.last_period[which], self.period[which] = -1.0, np.nan

    def step(self, t, y, f, rows, going) -> np.ndarray:
        """Advance rows ``rows`` to time ``t`` (K,), state ``y`` and derivative ``f`` (K, n).

        ``going`` (K,) marks the rows no other stop rule has stopped: only they are
        tested. Returns the mask (K,) of the rows found cycling now.
        """
        cycling = np.zeros(rows.size, dtype=bool)
        first = ~self.seen[rows]
        self.steps[rows[~first]] += 1
        test = going & ~first & (self.steps[rows] >= CYCLE_START_STEPS)
        starting = test & ~self.watching[rows]
        if np.any(starting):
            r = rows[starting]
            self.watching[r], self.excursion[r] = True, 0.0
            self.ref[r], self.normal[r], self.t_ref[r] = y[starting], f[starting], t[starting]
        watched = np.flatnonzero(test & ~starting)
        if watched.size:
            self._returns(t, y, f, rows, watched, cycling)
        self.seen[rows] = True
        self.t_old[rows], self.y_old[rows], self.f_old[rows] = t, y, f
        return cycling

    def _returns(self, t, y, f, rows, watched, cycling) -> None:
        """The crossings and returns of the watched rows (indices ``watched`` into ``rows``)."""
        r = rows[watched]
        ref, normal = self.ref[r], self.normal[r]
        y_old, y_new = self.y_old[r], y[watched]
        d_new = _wrapped(y_new - ref)
        side_old = np.sum(normal * _wrapped(y_old - ref), axis=-1)
        side_new = np.sum(normal * d_new, axis=-1)
        distance = np.sqrt(np.sum(d_new**2, axis=-1))
        self.excursion[r] = np.maximum(self.excursion[r], distance)
        crossed = (side_old < 0.0) & (side_new >= 0.0) & (distance < CYCLE_NEAR)
        if not np.any(crossed):
            return
        k, r = watched[crossed], r[crossed]
        h_old = t[k] - self.t_old[r]
        a, crossing = section_crossing(
            y_old[crossed], y_new[crossed], self.f_old[r], f[k], h_old, ref[crossed],
            normal[crossed],
        )  # fmt: skip
        t_cross = self.t_old[r] + a * h_old
        gap = np.sqrt(np.sum(_wrapped(crossing - ref[crossed]) ** 2, axis=-1))
        this_period = t_cross - self.t_ref[r]
        returned = (gap <= CYCLE_TOL) & (self.excursion[r] >= CYCLE_MIN_SIZE)
        last = self.last_period[r]
        found = (
            returned
            & (last > 0.0)
            & (np.abs(this_period - last) <= CYCLE_PERIOD_RTOL * this_period)
        )
        cycling[k[found]] = True
        self.period[r[found]] = this_period[found]
        self.last_period[r] = np.where(returned, this_period, -1.0)
        self.ref[r], self.t_ref[r], self.excursion[r] = crossing, t_cross, 0.0
