"""Newton on Theorem 1's square system for a spatial chain, compiled: the rest points of a lock.

The spatial twin of :mod:`fttools.engine.rest_newton` (whose notes state the system, the
step and the stop rules): the same iteration row by row for a chain of revolute joints in
space (:mod:`fttools.engine.spatial_chain`) with the position (``m = 3``) or the pose task
(``m = 6``). What differs is the kinematics:

* the frames by :func:`~fttools.engine.spatial_chain.chain_frames`, the geometric ``J``
  (``[zᵢ × (p − pᵢ); zᵢ]``) and its derivative column by column, the formulas of
  :meth:`fttools.model.spatial.SpatialArm.jacob_derivative`;
* the pose error ``[p_d − p; log(R_d Rᵀ)]`` and its exact derivative, ``−J`` in the
  position rows and ``−J_r(e_ω)⁻¹ J_ω`` in the orientation rows
  (:func:`fttools.model.so3.so3_log`, :func:`fttools.model.so3.so3_right_jacobian_inverse`,
  written here in scalars with the same constants).

:mod:`fttools.theory.rest_numeric` keeps the numpy Newton as the reference; a test
compares them on the same starts.
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine.chain import small_det
from fttools.engine.rest_newton import solve_in_place, take_step
from fttools.engine.spatial_chain import chain_frames

__all__ = ["spatial_erroneous_newton"]


@numba.njit(cache=True, error_model="numpy")
def _rotation_error(Rd, R, small_angle, near_pi, w, A):
    """``w = log(R_d Rᵀ)`` into ``w`` (3,) and ``J_r(w)⁻¹`` into ``A`` (3, 3)."""
    E = Rd @ R.T
    v0 = 0.5 * (E[2, 1] - E[1, 2])
    v1 = 0.5 * (E[0, 2] - E[2, 0])
    v2 = 0.5 * (E[1, 0] - E[0, 1])
    s = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    theta = np.arctan2(s, c)
    if theta < small_angle:
        f = 1.0 + theta * theta / 6.0
        w[0], w[1], w[2] = f * v0, f * v1, f * v2
    elif theta > np.pi - near_pi:
        best = 0
        for k in range(3):
            if E[k, k] - c > E[best, best] - c:
                best = k
        a = np.empty(3)
        for r in range(3):
            a[r] = 0.5 * (E[r, best] + E[best, r]) - (c if r == best else 0.0)
        norm = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        sign = -1.0 if a[0] * v0 + a[1] * v1 + a[2] * v2 < 0.0 else 1.0
        for r in range(3):
            w[r] = sign * theta * a[r] / norm
    else:
        f = theta / s
        w[0], w[1], w[2] = f * v0, f * v1, f * v2
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    t = np.sqrt(t2)
    if t < small_angle:
        k2 = 1.0 / 12.0 + t2 / 720.0
    else:
        k2 = 1.0 / t2 - (1.0 + np.cos(t)) / (2.0 * t * np.sin(t))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    KK = K @ K
    for r in range(3):
        for b in range(3):
            A[r, b] = (1.0 if r == b else 0.0) + 0.5 * K[r, b] + k2 * KK[r, b]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _cross(a0, a1, a2, b0, b1, b2, out):
    out[0] = a1 * b2 - a2 * b1
    out[1] = a2 * b0 - a0 * b2
    out[2] = a0 * b1 - a1 * b0


@numba.njit(cache=True, error_model="numpy")
def _column_derivative(origins, zaxes, p, col, l, m, out, t1, t2):  # noqa: E741
    """``∂J[:, col]/∂q_l`` into ``out`` (m,): the formulas of ``SpatialArm.jacob_derivative``."""
    zi0, zi1, zi2 = zaxes[0, col, 0], zaxes[0, col, 1], zaxes[0, col, 2]
    zl0, zl1, zl2 = zaxes[0, l, 0], zaxes[0, l, 1], zaxes[0, l, 2]
    if l < col:
        d0, d1, d2 = (
            p[0, 0] - origins[0, col, 0],
            p[0, 1] - origins[0, col, 1],
            p[0, 2] - origins[0, col, 2],
        )
        _cross(zl0, zl1, zl2, zi0, zi1, zi2, t1)  # z_l × z_i
        _cross(t1[0], t1[1], t1[2], d0, d1, d2, out)  # (z_l × z_i) × (p − p_i)
        _cross(zl0, zl1, zl2, d0, d1, d2, t2)  # z_l × (p − p_i)
        a0, a1, a2 = out[0], out[1], out[2]
        _cross(zi0, zi1, zi2, t2[0], t2[1], t2[2], out)
        out[0] += a0
        out[1] += a1
        out[2] += a2
        if m == 6:
            out[3], out[4], out[5] = t1[0], t1[1], t1[2]
    else:
        d0, d1, d2 = (
            p[0, 0] - origins[0, l, 0],
            p[0, 1] - origins[0, l, 1],
            p[0, 2] - origins[0, l, 2],
        )
        _cross(zl0, zl1, zl2, d0, d1, d2, t2)  # z_l × (p − p_l)
        _cross(zi0, zi1, zi2, t2[0], t2[1], t2[2], out)
        if m == 6:
            out[3] = out[4] = out[5] = 0.0


@numba.njit(cache=True, error_model="numpy")
def spatial_erroneous_newton(
    placements, axes, m, i, theta, xd_position, Rd, z, steps, max_move, step_done,
    round_off_band, small_angle, near_pi,
):  # fmt: skip
    """Newton on ``[e − α jᵢ; nᵢ] = 0`` from each row of ``z`` (``(k, m + 1)``), in place.

    ``z`` holds the free joints (in order, joint ``i`` left out) and ``α``; ``theta``
    (``(k,)``) the lock angle of each row; the target is ``xd_position`` (3,) and, for the
    pose, ``Rd`` (3, 3). The stop rules and constants are those of
    :mod:`fttools.theory.rest_numeric` and :mod:`fttools.model.so3` (passed in).
    """
    n = axes.shape[0]
    size_z = m + 1
    q = np.empty((1, n))
    origins = np.empty((1, n, 3))
    zaxes = np.empty((1, n, 3))
    p = np.empty((1, 3))
    R = np.empty((1, 3, 3))
    J = np.empty((m, n))
    D = np.empty((m, n))
    e = np.empty(m)
    w = np.empty(3)
    Ar = np.empty((3, 3))
    M = np.empty((m, m))
    work = np.empty((m, m))
    A = np.empty((size_z, size_z))
    F = np.empty(size_z)
    step = np.empty(size_z)
    dcol = np.empty(m)
    t1 = np.empty(3)
    t2 = np.empty(3)
    free = np.empty(m, dtype=np.int64)
    c = 0
    for k in range(n):
        if k != i:
            free[c] = k
            c += 1
    sign = 1.0 if i % 2 == 0 else -1.0
    for row in range(z.shape[0]):
        previous = np.inf
        for _ in range(steps):
            q[0, i] = theta[row]
            for a in range(m):
                q[0, free[a]] = z[row, a]
            alpha = z[row, m]
            chain_frames(placements, axes, q, origins, zaxes, p, R)
            for k in range(n):
                d0 = p[0, 0] - origins[0, k, 0]
                d1 = p[0, 1] - origins[0, k, 1]
                d2 = p[0, 2] - origins[0, k, 2]
                z0, z1, z2 = zaxes[0, k, 0], zaxes[0, k, 1], zaxes[0, k, 2]
                J[0, k] = z1 * d2 - z2 * d1
                J[1, k] = z2 * d0 - z0 * d2
                J[2, k] = z0 * d1 - z1 * d0
                if m == 6:
                    J[3, k], J[4, k], J[5, k] = z0, z1, z2
            for r in range(3):
                e[r] = xd_position[r] - p[0, r]
                for k in range(n):
                    D[r, k] = -J[r, k]
            if m == 6:
                _rotation_error(Rd, R[0], small_angle, near_pi, w, Ar)
                for r in range(3):
                    e[3 + r] = w[r]
                    for k in range(n):
                        D[3 + r, k] = -(
                            Ar[r, 0] * J[3, k] + Ar[r, 1] * J[4, k] + Ar[r, 2] * J[5, k]
                        )
            for r in range(m):
                F[r] = -(e[r] - alpha * J[r, i])  # the step solves A s = −F
            for a in range(m):
                for r in range(m):
                    M[r, a] = J[r, free[a]]
            F[m] = -sign * small_det(M, m, work)
            for a in range(m):
                l = free[a]  # noqa: E741 — the joint of the derivative
                _column_derivative(origins, zaxes, p, i, l, m, dcol, t1, t2)
                for r in range(m):
                    A[r, a] = D[r, l] - alpha * dcol[r]
                # ∂nᵢ/∂q_l: Σ_b det(M with column b replaced by ∂M[:, b]/∂q_l).
                grad = 0.0
                for b in range(m):
                    _column_derivative(origins, zaxes, p, free[b], l, m, dcol, t1, t2)
                    for r in range(m):
                        dcol[r], M[r, b] = M[r, b], dcol[r]
                    grad += small_det(M, m, work)
                    for r in range(m):
                        M[r, b] = dcol[r]
                A[m, a] = sign * grad
            for r in range(m):
                A[r, m] = -J[r, i]
            A[m, m] = 0.0
            if not solve_in_place(A, F, size_z, step) > 1e-300:
                break
            previous = take_step(z, row, step, size_z, max_move, step_done, round_off_band,
                                 previous)  # fmt: skip
            if previous < 0.0:
                break
    return z
