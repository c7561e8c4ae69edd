"""The 3R arm's weighted Gram solve, compiled: shared by the two kernels (paper eq. 5).

Both compiled kernels — the healthy paths (:mod:`fttools.engine.healthy_kernel`)
and the failed-arm motions (:mod:`fttools.engine.failed_kernel`) — map a task
vector to joint rates by the generalized inverse ``G = L (J L)ᵀ (J L Lᵀ Jᵀ)⁻¹``
of eq. (5), written out for three joints and two task coordinates, with the
singular rule of :class:`fttools.model.field.VelocityField`. The one copy of it
is here, with the number of joints the kernels are written for.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["gram_solve"]

#: The kernels are written out for the 3R arm: three joint angles.
JOINTS = 3


@numba.njit(cache=True, inline="always", error_model="numpy")
def gram_solve(L, a0, a1, a2, b0, b1, b2, d0, d1, rcond):
    """``v = G d`` of a 3R arm from the rows ``a, b`` of its Jacobian; ``(v0, v1, v2, singular)``.

    The operations of :func:`fttools.model.field.planar_solve_links`, written out for
    three joints (scalars in registers; loops over small arrays were nine times
    slower): the columns of ``J L`` (``L`` the Cholesky factor of ``W⁻¹``; the
    identity, exactly, for the pseudoinverse), the 2×2 Gram matrix and its
    Cauchy–Binet determinant, and the singular rule
    ``σ_min/σ_max = √det/λ_max < rcond`` squared; ``v = 0`` where singular.
    """
    a0, a1, a2 = (
        a0 * L[0, 0] + a1 * L[1, 0] + a2 * L[2, 0],
        a1 * L[1, 1] + a2 * L[2, 1],
        a2 * L[2, 2],
    )
    b0, b1, b2 = (
        b0 * L[0, 0] + b1 * L[1, 0] + b2 * L[2, 0],
        b1 * L[1, 1] + b2 * L[2, 1],
        b2 * L[2, 2],
    )
    aa = a0 * a0 + a1 * a1 + a2 * a2
    bb = b0 * b0 + b1 * b1 + b2 * b2
    ab = a0 * b0 + a1 * b1 + a2 * b2
    m01 = a0 * b1 - a1 * b0
    m02 = a0 * b2 - a2 * b0
    m12 = a1 * b2 - a2 * b1
    det = m01 * m01 + m02 * m02 + m12 * m12
    half_trace = 0.5 * (aa + bb)
    lam_max = half_trace + np.sqrt(max(half_trace * half_trace - det, 0.0))
    bad = not (det >= rcond * rcond * lam_max * lam_max) or not (lam_max > 0.0)
    inverse = 0.0 if bad else 1.0 / det
    y0 = (bb * d0 - ab * d1) * inverse
    y1 = (aa * d1 - ab * d0) * inverse
    u0 = a0 * y0 + b0 * y1
    u1 = a1 * y0 + b1 * y1
    u2 = a2 * y0 + b2 * y1
    v0 = L[0, 0] * u0
    v1 = L[1, 0] * u0 + L[1, 1] * u1
    v2 = L[2, 0] * u0 + L[2, 1] * u1 + L[2, 2] * u2
    return v0, v1, v2, bad
