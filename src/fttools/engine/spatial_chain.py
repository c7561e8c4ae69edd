"""A spatial chain of revolute joints, compiled: its frames, ``f(q)`` and ``J`` (eqs. 1–2).

The chain is the form pinocchio gives a URDF's joints and a Denavit–Hartenberg table
gives too (:mod:`fttools.model.spatial`): joint ``i`` sits at a fixed placement
``Pᵢ`` (a 4×4 transform from joint ``i − 1``'s frame, the base for joint 1) and turns
its frame by ``qᵢ`` about its unit axis ``aᵢ``; a last fixed placement ``P_tool``
carries joint ``n``'s frame to the tool. So

``T(q) = P₁ Rot(a₁, q₁) P₂ Rot(a₂, q₂) ⋯ Pₙ Rot(aₙ, qₙ) P_tool``.

:func:`chain_frames` returns, for a batch of configurations, each joint's origin and
axis in the base frame and the tool's position and rotation; the geometric Jacobian
in the base frame follows from them, column ``i`` being ``[zᵢ × (p − pᵢ); zᵢ]``
(:func:`chain_jacobian`). One loop over the rows with 3×3 arithmetic in scalars: numpy
would pay its call overhead on every joint of the small batches the tracer moves.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["chain_frames", "chain_jacobian"]


@numba.njit(cache=True, error_model="numpy")
def chain_frames(placements, axes, q, origins, zaxes, position, rotation):
    """Every joint's origin and axis, and the tool's pose, in the base frame (in place).

    Parameters
    ----------
    placements : (n + 1, 4, 4) float64
        ``P₁ … Pₙ`` and ``P_tool``.
    axes : (n, 3) float64
        Unit joint axes in their own frames.
    q : (N, n) float64
    origins, zaxes : (N, n, 3) float64
        Out: ``pᵢ`` and ``zᵢ``.
    position : (N, 3) float64
    rotation : (N, 3, 3) float64
        Out: the tool's position and rotation.
    """
    N, n = q.shape
    R = np.empty((3, 3))
    S = np.empty((3, 3))
    p = np.empty(3)
    for r in range(N):
        for a in range(3):
            p[a] = 0.0
            for b in range(3):
                R[a, b] = 1.0 if a == b else 0.0
        for i in range(n + 1):
            P = placements[i]
            # p ← p + R t,  R ← R P_R
            for a in range(3):
                p[a] += R[a, 0] * P[0, 3] + R[a, 1] * P[1, 3] + R[a, 2] * P[2, 3]
            for a in range(3):
                for b in range(3):
                    S[a, b] = R[a, 0] * P[0, b] + R[a, 1] * P[1, b] + R[a, 2] * P[2, b]
            if i == n:
                for a in range(3):
                    position[r, a] = p[a]
                    for b in range(3):
                        rotation[r, a, b] = S[a, b]
                break
            ux, uy, uz = axes[i, 0], axes[i, 1], axes[i, 2]
            for a in range(3):
                origins[r, i, a] = p[a]
                zaxes[r, i, a] = S[a, 0] * ux + S[a, 1] * uy + S[a, 2] * uz
            # R ← S Rot(u, qᵢ) (Rodrigues: c I + s [u] + (1 − c) u uᵀ)
            c = np.cos(q[r, i])
            s = np.sin(q[r, i])
            v = 1.0 - c
            K00 = c + v * ux * ux
            K01 = v * ux * uy - s * uz
            K02 = v * ux * uz + s * uy
            K10 = v * uy * ux + s * uz
            K11 = c + v * uy * uy
            K12 = v * uy * uz - s * ux
            K20 = v * uz * ux - s * uy
            K21 = v * uz * uy + s * ux
            K22 = c + v * uz * uz
            for a in range(3):
                s0, s1, s2 = S[a, 0], S[a, 1], S[a, 2]
                R[a, 0] = s0 * K00 + s1 * K10 + s2 * K20
                R[a, 1] = s0 * K01 + s1 * K11 + s2 * K21
                R[a, 2] = s0 * K02 + s1 * K12 + s2 * K22


@numba.njit(cache=True, error_model="numpy")
def chain_jacobian(origins, zaxes, position, m, J):
    """The geometric Jacobian ``[zᵢ × (p − pᵢ); zᵢ]`` (its first ``m`` rows) into ``J`` (N, m, n).

    ``m = 3``: the position rows; ``m = 6``: position and angular velocity, both in
    the base frame.
    """
    N, n, _ = origins.shape
    for r in range(N):
        for i in range(n):
            dx = position[r, 0] - origins[r, i, 0]
            dy = position[r, 1] - origins[r, i, 1]
            dz = position[r, 2] - origins[r, i, 2]
            zx, zy, zz = zaxes[r, i, 0], zaxes[r, i, 1], zaxes[r, i, 2]
            J[r, 0, i] = zy * dz - zz * dy
            J[r, 1, i] = zz * dx - zx * dz
            J[r, 2, i] = zx * dy - zy * dx
            if m == 6:
                J[r, 3, i] = zx
                J[r, 4, i] = zy
                J[r, 5, i] = zz
