"""Angles on the torus, compiled: the recurrence test's geometry, shared by the failed kernels.

:func:`wrapped_difference` wraps a difference of angles to ``[−π, π]``;
:func:`section_crossing` locates where one accepted step crosses the recurrence test's
section plane. Both kernels of the failed motions use them
(:mod:`fttools.engine.failed_kernel`, :mod:`fttools.engine.chain_kernel`), as the numpy
engine's batched form (:mod:`fttools.theory.recurrence`) does in numpy; :func:`wrap` is
:func:`fttools.util.circle.wrap` of one angle, ``(−π, π]``, for the chain kernels' pose error.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["section_crossing", "wrap", "wrapped_difference"]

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
