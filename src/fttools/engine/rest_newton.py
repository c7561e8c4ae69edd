"""Newton on Theorem 1's square system for a planar chain, compiled: the rest points of a lock.

The erroneous rest configurations of a failed arm with joint ``i`` locked at ``θ``
solve ``F(q_free, α) = [e(q) − α jᵢ(q); nᵢ(q)] = 0`` (Theorem 1, eqs. 11, 12 and 16;
:mod:`fttools.theory.rest_numeric` states the system and keeps its numpy Newton as the
reference). This kernel runs the same iteration row by row for a planar chain of
``n ≤ 7`` links with the position (``m = 2``) or the pose task (``m = 3``):

* ``f(q)`` and ``J`` by :func:`~fttools.engine.chain.chain_kinematics`; the planar
  ``∂J[:, c]/∂q_l = [−J[1, max(c, l)], J[0, max(c, l)], 0]`` (the orientation row is
  constant);
* ``nᵢ = (−1)ⁱ det(J without column i)`` and its gradient by Jacobi's formula, one
  column of the minor replaced by its derivative at a time (exact where ``nᵢ = 0``,
  unlike ``det · M⁻¹``);
* the step ``A⁻¹(−F)`` by Gaussian elimination with partial pivoting (LAPACK's
  ``gesv`` does the same), refused where ``|det A| ≤ 1e-300``, clipped a component;
* the stop rules of the reference: a step at round-off, a step in the round-off band
  no smaller than half the one before, a non-finite row, a refused step.

Each row is its own iteration in both, so they differ only by round-off (a test
compares them on the same starts).
"""

from __future__ import annotations

import numba
import numpy as np

from fttools.engine.chain import chain_kinematics, gauss_eliminate, small_det
from fttools.engine.torus import wrap

__all__ = ["erroneous_newton", "solve_in_place", "take_step"]


@numba.njit(cache=True, error_model="numpy")
def solve_in_place(A, F, k, step):
    """``step = A⁻¹ F`` of a ``k × k`` system in place (``A``, ``F`` overwritten); ``|det A|``."""
    det = gauss_eliminate(A, F, k)
    if det == 0.0:
        return 0.0
    for c in range(k - 1, -1, -1):
        s = F[c]
        for b in range(c + 1, k):
            s -= A[c, b] * step[b]
        step[c] = s / A[c, c]
    return abs(det)


@numba.njit(cache=True, error_model="numpy")
def take_step(z, row, step, size_z, max_move, step_done, round_off_band, previous):
    """Add the clipped ``step`` to ``z[row]``; its size, or ``-1`` where the row stops.

    The stop rules of :mod:`fttools.theory.rest_numeric`: a non-finite row, a step at
    round-off (``≤ step_done``), or one in the round-off band no smaller than half the one
    before (``previous``).
    """
    size = 0.0
    finite = True
    for a in range(size_z):
        s = min(max(step[a], -max_move), max_move)
        z[row, a] += s
        size = max(size, abs(s))
        finite = finite and np.isfinite(z[row, a])
    if not finite or size <= step_done:
        return -1.0
    if size < round_off_band and size > 0.5 * previous:
        return -1.0
    return size


@numba.njit(cache=True, error_model="numpy")
def erroneous_newton(
    links, m, i, theta, xd, z, steps, max_move, step_done, round_off_band
):  # fmt: skip
    """Newton on ``[e − α jᵢ; nᵢ] = 0`` from each row of ``z`` (``(k, m + 1)``), in place.

    ``z`` holds the free joints (in order, joint ``i`` left out) and ``α``; ``theta``
    (``(k,)``) the lock angle of each row; ``xd`` the target ``(m,)``. The stop rules
    and constants are those of :func:`fttools.theory.rest_numeric` (passed in).
    """
    n = links.size
    size_z = m + 1
    q = np.empty(n)
    x = np.empty(m)
    J = np.empty((m, n))
    M = np.empty((m, m))
    work = np.empty((m, m))
    A = np.empty((size_z, size_z))
    F = np.empty(size_z)
    step = np.empty(size_z)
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
            q[i] = theta[row]
            for a in range(m):
                q[free[a]] = z[row, a]
            alpha = z[row, m]
            chain_kinematics(links, q, m, x, J)
            for r in range(m):
                e = xd[r] - x[r]
                if r == 2:
                    e = wrap(e)
                F[r] = -(e - alpha * J[r, i])  # the step solves A s = −F
            for a in range(m):
                for r in range(m):
                    M[r, a] = J[r, free[a]]
            F[m] = -sign * small_det(M, m, work)
            for a in range(m):
                l = free[a]  # noqa: E741 — the joint of the derivative
                for r in range(m):
                    # −∂e/∂q_l − α ∂jᵢ/∂q_l, with ∂J[:, c]/∂q_l from column max(c, l).
                    top = i if i > l else l
                    if r == 0:
                        dji = -J[1, top]
                    elif r == 1:
                        dji = J[0, top]
                    else:
                        dji = 0.0
                    A[r, a] = -J[r, l] - alpha * dji
                # ∂nᵢ/∂q_l: Σ_b det(M with column b replaced by ∂M[:, b]/∂q_l).
                grad = 0.0
                saved2 = 0.0
                for b in range(m):
                    col = free[b]
                    top = col if col > l else l
                    saved0 = M[0, b]
                    saved1 = M[1, b]
                    M[0, b] = -J[1, top]
                    M[1, b] = J[0, top]
                    if m == 3:
                        saved2 = M[2, b]
                        M[2, b] = 0.0
                    grad += small_det(M, m, work)
                    M[0, b] = saved0
                    M[1, b] = saved1
                    if m == 3:
                        M[2, b] = saved2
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
