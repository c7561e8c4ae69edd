"""A planar chain's kinematics and generalized inverse, compiled: shared by its two kernels (eq. 5).

* :func:`chain_kinematics`: absolute angles, ``f(q)`` and ``J`` (``m × n``) of a planar
  chain of ``n`` links with the position task (``m = 2``) or the pose task (``m = 3``),
  by suffix sums.
* :func:`chain_solve`: ``G e = L (J L)⁺ e`` (``L`` the Cholesky factor of ``W⁻¹``) with
  the singular rule ``σ_min/σ_max < rcond`` of an SVD: a Cholesky solve of the Gram
  matrix where a bound on the ratio clears the rule, a one-sided Jacobi SVD of
  ``(J L)ᵀ`` (Hestenes; singular values to high relative accuracy) elsewhere.

The 3R arm's counterpart, written out in scalars, is :mod:`fttools.engine.planar3r`.
Used by :mod:`fttools.engine.chain_kernel` (failed motions) and
:mod:`fttools.engine.chain_paths` (healthy paths).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["chain_kinematics", "chain_solve", "gauss_eliminate", "small_det"]

#: The most joints a chain may have: the issue's ``n ≤ 7`` (a spatial arm with one
#: degree of redundancy has at most 7). The kernels size their work arrays per call.
MAX_JOINTS = 7
#: Sweeps of the one-sided Jacobi SVD: for ``m ≤ 6`` columns it converges
#: quadratically in 5–6; a matrix still rotating after this many is singular to the rule.
_JACOBI_SWEEPS = 30


@numba.njit(cache=True, inline="always", error_model="numpy")
def chain_kinematics(links, q, m, x, J):
    """``f(q)`` into ``x`` (m,) and ``J`` into ``J`` (m, n) of a planar chain.

    Column ``k`` of the position rows is the sum over the links from ``k`` on (the
    suffix sums of ``lⱼ [cos θⱼ, sin θⱼ]``, ``θⱼ = q₁ + … + qⱼ``); the pose's row is ones.
    """
    n = q.size
    theta = 0.0
    for k in range(n):
        theta += q[k]
        J[0, k] = theta  # the absolute angles, overwritten below
    sx = 0.0
    sy = 0.0
    for k in range(n - 1, -1, -1):
        t = J[0, k]
        sx += links[k] * np.cos(t)
        sy += links[k] * np.sin(t)
        J[0, k] = -sy
        J[1, k] = sx
        if m == 3:
            J[2, k] = 1.0
    x[0] = sx
    x[1] = sy
    if m == 3:
        x[2] = theta


@numba.njit(cache=True, inline="always", error_model="numpy")
def chain_solve(J, L, e, rcond, B, V, h, w):
    """``h = L (J L)⁺ e`` (n,) and the singular rule ``σ_min/σ_max < rcond``; ``h = 0`` there.

    ``B`` (n, m), ``V`` (m, m) and ``w`` (m,) are work arrays.

    Returns ``(ratio, singular)``; ``ratio`` is exact only where it decides (see below).
    With ``B = (J L)ᵀ`` (n × m) and the Gram matrix ``A = Bᵀ B = R Rᵀ`` (Cholesky),
    ``λ_min(A) ≥ 1/‖R⁻¹‖²_F`` and ``λ_max(A) ≤ tr A`` bound the ratio from below: where
    the bound clears ``rcond`` the rule is decided and ``h = B A⁻¹ e`` (the common case,
    a few dozen operations). Elsewhere — within a factor ``m^{3/4}`` of the rule, or
    ``A`` not numerically positive definite — the one-sided Jacobi SVD decides it
    exactly (:func:`_jacobi_solve`), as the numpy engine's SVD does.
    """
    m, n = J.shape
    for i in range(n):
        for k in range(m):
            acc = 0.0
            for j in range(i, n):  # L is lower triangular: (J L)[k, i] = Σ_{j ≥ i} J[k, j] L[j, i]
                acc += J[k, j] * L[j, i]
            B[i, k] = acc
    # V holds the Cholesky factor R (lower) of A here; the Jacobi path overwrites it.
    trace = 0.0
    positive = True
    for a in range(m):
        for b in range(a + 1):
            acc = 0.0
            for i in range(n):
                acc += B[i, a] * B[i, b]
            if a == b:
                trace += acc
            for k in range(b):
                acc -= V[a, k] * V[b, k]
            if a == b:
                if not acc > 0.0:
                    positive = False
                    break
                V[a, a] = np.sqrt(acc)
            else:
                V[a, b] = acc / V[b, b]
        if not positive:
            break
    if positive:
        # ‖R⁻¹‖²_F column by column of R⁻¹ (forward substitution on the unit vectors).
        inv_norm = 0.0
        for c in range(m):
            for a in range(c, m):
                acc = 1.0 if a == c else 0.0
                for k in range(c, a):
                    acc -= V[a, k] * w[k]
                w[a] = acc / V[a, a]
                inv_norm += w[a] * w[a]
        if 1.0 >= rcond * rcond * inv_norm * trace:
            # y = A⁻¹ e by the two triangular solves, then h = B y.
            for a in range(m):
                acc = e[a]
                for k in range(a):
                    acc -= V[a, k] * w[k]
                w[a] = acc / V[a, a]
            for a in range(m - 1, -1, -1):
                acc = w[a]
                for k in range(a + 1, m):
                    acc -= V[k, a] * w[k]
                w[a] = acc / V[a, a]
            for i in range(n):
                acc = 0.0
                for k in range(m):
                    acc += B[i, k] * w[k]
                h[i] = acc
            _apply_cholesky(L, h)
            return 1.0 / np.sqrt(inv_norm * trace), False
    return _jacobi_solve(L, e, rcond, B, V, h)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _apply_cholesky(L, h):
    """``h ← L h`` (lower triangular, from the last row up so that ``h`` is read before written)."""
    for i in range(h.size - 1, -1, -1):
        acc = 0.0
        for j in range(i + 1):
            acc += L[i, j] * h[j]
        h[i] = acc


@numba.njit(cache=True, error_model="numpy")
def _jacobi_solve(L, e, rcond, B, V, h):
    """:func:`chain_solve` by the one-sided Jacobi SVD of ``B = (J L)ᵀ``: the exact singular rule.

    Rotations ``V`` (m × m) make the columns of ``B V`` orthogonal, with norms the
    singular values of ``J L`` to high relative accuracy; then
    ``(J L)⁺ = (B V) Σ⁻² Vᵀ``. ``B`` and ``V`` are overwritten.
    """
    n, m = B.shape
    for a in range(m):
        for b in range(m):
            V[a, b] = 1.0 if a == b else 0.0
    for _ in range(_JACOBI_SWEEPS):
        rotated = False
        for p in range(m - 1):
            for r in range(p + 1, m):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(n):
                    alpha += B[i, p] * B[i, p]
                    beta += B[i, r] * B[i, r]
                    gamma += B[i, p] * B[i, r]
                if abs(gamma) <= 1e-15 * np.sqrt(alpha * beta) or gamma == 0.0:
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                for i in range(n):
                    bp = B[i, p]
                    br = B[i, r]
                    B[i, p] = c * bp - s * br
                    B[i, r] = s * bp + c * br
                for i in range(m):
                    vp = V[i, p]
                    vr = V[i, r]
                    V[i, p] = c * vp - s * vr
                    V[i, r] = s * vp + c * vr
        if not rotated:
            break
    s_max = 0.0
    s_min = np.inf
    for k in range(m):
        norm = 0.0
        for i in range(n):
            norm += B[i, k] * B[i, k]
        norm = np.sqrt(norm)
        s_max = max(s_max, norm)
        s_min = min(s_min, norm)
    ratio = s_min / s_max if s_max > 0.0 else 0.0
    for i in range(n):
        h[i] = 0.0
    if not ratio >= rcond:
        return ratio, True
    for k in range(m):
        y = 0.0
        sigma2 = 0.0
        for a in range(m):
            y += V[a, k] * e[a]
        for i in range(n):
            sigma2 += B[i, k] * B[i, k]
        y /= sigma2
        for i in range(n):
            h[i] += B[i, k] * y
    _apply_cholesky(L, h)
    return ratio, False


@numba.njit(cache=True, error_model="numpy")
def small_det(M, k, work):
    """``det`` of the leading ``k × k`` block of ``M``: closed form to ``k = 3``, else LU.

    The closed forms are :func:`fttools.model.minors.signed_minor`'s (exact zeros stay 0);
    ``work`` (at least ``k × k``) holds the LU factors.
    """
    if k == 1:
        return M[0, 0]
    if k == 2:
        return M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    if k == 3:
        return (
            M[0, 0] * (M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1])
            - M[0, 1] * (M[1, 0] * M[2, 2] - M[1, 2] * M[2, 0])
            + M[0, 2] * (M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0])
        )
    for a in range(k):
        for b in range(k):
            work[a, b] = M[a, b]
    return gauss_eliminate(work, np.empty(0), k)


@numba.njit(cache=True, error_model="numpy")
def gauss_eliminate(A, F, k):
    """Gaussian elimination with partial pivoting of the ``k × k`` block of ``A`` in place.

    ``A`` becomes upper triangular, and ``F`` (``(k,)``, or empty) is carried along (the
    right-hand side of a solve; LAPACK's ``gesv`` eliminates the same way). Returns
    ``det A``, ``0`` at an exact zero pivot (the elimination then stops).
    """
    det = 1.0
    carry = F.size > 0
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0:
            return 0.0
        if p != c:
            det = -det
            for b in range(k):
                A[c, b], A[p, b] = A[p, b], A[c, b]
            if carry:
                F[c], F[p] = F[p], F[c]
        det *= A[c, c]
        for r in range(c + 1, k):
            f = A[r, c] / A[c, c]
            for b in range(c, k):
                A[r, b] -= f * A[c, b]
            if carry:
                F[r] -= f * F[c]
    return det
