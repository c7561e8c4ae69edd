"""Angles on the torus, compiled: the recurrence test's geometry, shared by the failed kernels.

:func:`wrapped_difference` wraps a difference of angles to ``[−π, π]``;
:func:`section_crossing` locates where one accepted step crosses the recurrence test's
section plane, and :func:`recurrence_step` is the test itself, one accepted step at a time
(its state :func:`recurrence_start`). Both kernels of the failed motions use them
(:mod:`fttools.engine.failed_kernel`, :mod:`fttools.engine.chain_kernel`), as the numpy
engine's batched form (:mod:`fttools.theory.recurrence`) does in numpy; :func:`wrap` is
:func:`fttools.util.circle.wrap` of one angle, ``(−π, π]``, for the chain kernels' pose error.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["recurrence_start", "recurrence_step", "section_crossing", "wrap", "wrapped_difference"]

_TWO_PI = 2.0 * np.pi


@numba.njit(cache=True, inline="always", error_model="numpy")
def wrap(angle):
    """:func:`fttools.util.circle.wrap` of one angle: ``(−π, π]``."""
    out = np.pi - np.mod(np.pi - angle, _TWO_PI)
    return np.pi if out <= -np.pi else out


@numba.njit(cache=True, inline="always", error_model="numpy")
def wrapped_difference(d):
    """``d`` wrapped to ``[−π, π]`` (a difference of angles on the torus)."""
    return d - 2.0 * np.pi * np.round(d / (2.0 * np.pi))


@numba.njit(cache=True, error_model="numpy")
def section_crossing(y0, y1, f0, f1, h, ref, normal, crossing):
    """Where the step from ``y0`` to ``y1`` crosses the plane through ``ref`` normal to ``normal``.

    On the step's cubic Hermite interpolant (``f0``, ``f1`` the derivatives at its
    ends: error ``O(h⁴)``), written as an offset from ``y0`` (the weights of ``y0``
    and ``y1`` sum to one), by Newton's method from the linear guess. Returns the
    fraction ``α`` of the step; the point is put into ``crossing``.
    """
    n = y0.size
    s0 = 0.0
    s1 = 0.0
    for j in range(n):
        s0 += normal[j] * wrapped_difference(y0[j] - ref[j])
        s1 += normal[j] * (wrapped_difference(y0[j] - ref[j]) + (y1[j] - y0[j]))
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
            base = wrapped_difference(y0[j] - ref[j])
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
def recurrence_start():
    """A motion's recurrence state before its first test: not watching, no period yet.

    ``(watching, excursion, t_ref, last_period)`` as floats, for :func:`recurrence_step`.
    """
    return np.array([0.0, 0.0, 0.0, -1.0])


@numba.njit(cache=True, error_model="numpy")
def recurrence_step(y_old, y, f_old, f, t_old, h_old, t, ref, normal, crossing, state, cycle):
    """The recurrence test after one accepted step ``y_old → y``: the period found, or NaN.

    Recurrence on the torus: a plane through a point of the path, normal to its velocity
    there; each forward crossing close to the point becomes the next reference, and two
    consecutive returns within ``cycle[2]`` with periods equal to ``cycle[3]`` make the
    motion periodic — if the path went at least ``cycle[4]`` away in between (smaller
    loops are integration noise about a rest point); a crossing counts within ``cycle[1]``
    of the point. ``f_old`` and ``f`` are the field at the step's ends, ``ref``,
    ``normal`` and ``crossing`` work arrays (n,), ``state`` the motion's
    (:func:`recurrence_start`), all updated here.
    """
    n = y.size
    if state[0] == 0.0:
        state[0] = 1.0
        state[1] = 0.0
        for j in range(n):
            ref[j] = y[j]
            normal[j] = f[j]
        state[2] = t
        return np.nan
    side_old = 0.0
    side_new = 0.0
    distance = 0.0
    for j in range(n):
        side_old += normal[j] * wrapped_difference(y_old[j] - ref[j])
        side_new += normal[j] * wrapped_difference(y[j] - ref[j])
        distance += wrapped_difference(y[j] - ref[j]) ** 2
    excursion = max(state[1], np.sqrt(distance))
    state[1] = excursion
    if not (side_old < 0.0 <= side_new and np.sqrt(distance) < cycle[1]):
        return np.nan
    a = section_crossing(y_old, y, f_old, f, h_old, ref, normal, crossing)
    t_cross = t_old + a * h_old
    gap = 0.0
    for j in range(n):
        gap += wrapped_difference(crossing[j] - ref[j]) ** 2
    this_period = t_cross - state[2]
    last_period = state[3]
    returned = np.sqrt(gap) <= cycle[2] and excursion >= cycle[4]
    found = np.nan
    if returned and last_period > 0.0 and abs(this_period - last_period) <= cycle[3] * this_period:
        found = this_period
    state[3] = this_period if returned else -1.0
    for j in range(n):
        ref[j] = crossing[j]
    state[2] = t_cross
    state[1] = 0.0
    return found
