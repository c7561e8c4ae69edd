"""The one velocity field of the arm under the control law, healthy or failed (eqs. 3, 5–7).

With the joints of a mask ``P`` locked, the arm moves by

    ``q̇ = g(q) = σ(‖e‖) P G(q) e``,  ``e = x_d − f(q)``,

where ``G`` is the pseudoinverse or the ``W``-weighted inverse of the *full*
Jacobian (the controller does not know of the failure) and ``σ`` the gain, or
the capped gain (:meth:`~fttools.model.law.ControlLaw.speed_factor`). Everything that
evaluates this field — the healthy trajectories (:mod:`fttools.theory.healthy`), the
failed-arm engines (:mod:`fttools.theory.engines`), the linearisation
(:mod:`fttools.theory.stability`), the separatrices (:mod:`fttools.theory.basins`) and
the numerical rest points (:mod:`fttools.theory.stationary`) — evaluates it here, with
one rule for where it is undefined (:data:`SINGULAR_RCOND`), and polishes rest points
with one Newton solver (:func:`newton_rest`).

For planar arms with the position task the field is computed joint by joint in
closed form (:func:`planar_solve`), the hot loop of the sweep; other arms go
through :func:`~fttools.model.inverse.gram_inverse`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fttools.model.arm import PlanarArm
from fttools.model.checked import target_position
from fttools.model.inverse import gram_inverse
from fttools.model.law import ControlLaw, as_control_law
from fttools.util.deprecation import keyword_only
from fttools.util.validation import as_batch, joint_indices

__all__ = [
    "VelocityField",
    "field_jacobian",
    "finite_difference_jacobian",
    "is_attracting",
    "locked_mask",
    "newton_rest",
    "planar_solve",
    "planar_solve_links",
]

#: Where ``σ_min/σ_max`` of ``J`` drops below this the field is *singular*: it
#: is reported as zero and flagged, and integrations stop there. Closer to a
#: singularity the pseudoinverse rates grow like ``1/σ_min`` and the motion
#: becomes too stiff to follow (an arm drawn into a singular configuration
#: chatters there), so it is reported, not integrated. A generic trajectory
#: passes this close only with a tiny probability.
SINGULAR_RCOND = 1e-4


def locked_mask(failed, n: int, batch_shape: tuple[int, ...] = ()) -> np.ndarray:
    """Boolean mask of locked joints, shape ``batch_shape + (n,)``.

    Parameters
    ----------
    failed : int, sequence of int, or array of bool
        Joint numbers (from 1, as in the paper), or a boolean mask of shape
        ``(..., n)`` (True = locked) for a different set per configuration.
    n : int
        Number of joints.
    batch_shape : tuple of int
        Leading axes to broadcast to.

    Examples
    --------
    >>> from fttools.model.field import locked_mask
    >>> locked_mask(2, 3)
    array([False,  True, False])
    >>> locked_mask([1, 3], 3, (2,)).tolist()
    [[True, False, True], [True, False, True]]
    """
    arr = np.asarray(failed) if not isinstance(failed, (int, np.integer)) else None
    if arr is not None and arr.dtype == bool:
        if arr.ndim == 0 or arr.shape[-1] != n:
            raise ValueError(f"a locked-joint mask must have shape (..., {n}), got {arr.shape}")
        mask = arr
    else:
        try:
            idx = joint_indices(failed, n)
        except ValueError as exc:
            if (
                arr is not None
                and arr.ndim >= 1
                and arr.shape[-1] == n
                and set(np.unique(arr).tolist()) <= {0, 1}
            ):
                raise type(exc)(
                    f"{exc}; to give a mask per joint, pass a boolean array (dtype=bool)"
                ) from None
            raise
        mask = np.zeros(n, dtype=bool)
        mask[list(idx)] = True
    try:
        return np.broadcast_to(mask, (*tuple(batch_shape), n)).copy()
    except ValueError:
        raise ValueError(
            f"locked-joint mask of shape {mask.shape} does not match the batch shape {batch_shape}"
        ) from None


def planar_solve(links, L, q, d, rcond):
    """``G(q) d`` and the singular mask for planar arms with the position task, fast.

    The hot loop of the sweep, written joint by joint on 1-D arrays (faster
    than small trailing axes) with as few array operations as possible: the
    absolute link angles ``θ_k = q_1 + … + q_k``, their sines and cosines (most
    of the time), then :func:`planar_solve_links`. No input checks. ``q`` has
    shape ``(..., n)``, ``d`` ``(..., 2)``; ``L`` is the Cholesky factor of ``W⁻¹``
    or ``None``. Returns ``(v, ratio, singular)`` like
    :func:`~fttools.model.inverse.gram_inverse`: ``v = 0`` where singular.
    """
    n = q.shape[-1]
    theta = q[..., 0]
    angles = [theta]
    for k in range(1, n):
        theta = theta + q[..., k]
        angles.append(theta)
    cosines = [np.cos(t) for t in angles]
    sines = [np.sin(t) for t in angles]
    return planar_solve_links(links, L, cosines, sines, d, rcond)


def planar_solve_links(links, L, cosines, sines, d, rcond, out=None):
    """``G d`` from the cosines and sines of the absolute link angles: no trigonometry.

    The rows of the planar Jacobian are ``−Σ_{j≥k} l_j sin θ_j`` and
    ``Σ_{j≥k} l_j cos θ_j``; the minimum-norm solution goes through the 2×2 Gram
    matrix, its determinant by Cauchy–Binet (as :func:`~fttools.model.inverse.gram_inverse`,
    so the singular test resolves ``σ_min/σ_max`` to round-off). ``cosines`` and
    ``sines`` are sequences of ``n`` arrays (or arrays whose first axis is the
    link); ``out``, if given, receives ``v`` (shape ``(..., n)``).
    """
    n = len(cosines)
    a, b = [None] * n, [None] * n  # columns of the Jacobian's two rows
    for k in range(n - 1, -1, -1):
        sa = -links[k] * sines[k]
        sb = links[k] * cosines[k]
        if k < n - 1:
            sa += a[k + 1]
            sb += b[k + 1]
        a[k], b[k] = sa, sb
    if L is not None:
        # Columns of J L: the Gram matrix of J W⁻¹ Jᵀ = (J L)(J L)ᵀ, still 2×2.
        A, B = np.stack(a, axis=-1) @ L, np.stack(b, axis=-1) @ L
        a, b = [A[..., k] for k in range(n)], [B[..., k] for k in range(n)]
    aa, bb, ab = a[0] * a[0], b[0] * b[0], a[0] * b[0]
    for k in range(1, n):
        aa += a[k] * a[k]
        bb += b[k] * b[k]
        ab += a[k] * b[k]
    det = np.zeros_like(aa)
    for i in range(n - 1):
        for j in range(i + 1, n):
            minor = a[i] * b[j]
            minor -= a[j] * b[i]
            minor *= minor
            det += minor
    half_trace = 0.5 * (aa + bb)
    lam_max = half_trace * half_trace
    lam_max -= det
    np.maximum(lam_max, 0.0, out=lam_max)
    np.sqrt(lam_max, out=lam_max)
    lam_max += half_trace
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.sqrt(det) / lam_max
    ratio[~(lam_max > 0)] = 0.0
    bad = ratio < rcond
    det[bad] = 1.0
    d0, d1 = d[..., 0], d[..., 1]
    y0 = bb * d0
    y0 -= ab * d1
    y0 /= det
    y0[bad] = 0.0
    y1 = aa * d1
    y1 -= ab * d0
    y1 /= det
    y1[bad] = 0.0
    # Column-major, like the states of fttools.engine.ode: its stage sums then run over
    # contiguous memory, and so do the columns read here.
    v = np.empty((*np.shape(a[0]), n), order="F") if out is None or L is not None else out
    for k in range(n):
        vk = a[k] * y0
        vk += b[k] * y1
        v[..., k] = vk
    if L is not None:
        v = v @ L.T
        if out is not None:
            out[...] = v
            v = out
    return v, ratio, bad


class VelocityField:
    """The joint velocity ``σ P G(q) (x_d − f(q))`` of an arm under a control law.

    Built once per arm and law, then evaluated on batches: ``q`` of shape
    ``(..., n)``, ``xd`` of shape ``(..., m)`` and ``locked`` a boolean mask of
    shape ``(..., n)`` (True = locked; all False for the healthy arm), all
    broadcast together. No input checks: the public functions of
    :mod:`fttools.theory` (motion, healthy, stability) check and call this.

    Parameters
    ----------
    arm : PlanarArm
    law : ControlLaw, optional
        Gain, speed limit and weight ``W``; default ``K_e = 1``, no cap, ``W = I``.
    rcond : float, optional
        The singular rule: ``σ_min/σ_max`` of ``J`` (weighted by ``W^{-1/2}``)
        below it makes the field singular (zero, flagged). Default
        :data:`SINGULAR_RCOND`.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.model.field import VelocityField
    >>> g = VelocityField(PlanarArm())
    >>> v = g(np.array([0.1, 0.8, 0.3]), paper.XD, np.array([True, False, False]))
    >>> float(v[0])
    0.0
    """

    def __init__(self, arm: PlanarArm, law: ControlLaw | None = None, *, rcond=SINGULAR_RCOND):
        self.arm = arm
        self.law = as_control_law(law)
        self.rcond = rcond
        self.weight_inverse = self.law.weight_inverse(arm.n)
        # G d through the Cholesky factor of W⁻¹ keeps the planar path a 2×2 solve.
        self.cholesky = (
            None if self.weight_inverse is None else np.linalg.cholesky(self.weight_inverse)
        )

    def solve(self, q, d):
        """``G(q) d`` and the singular test: ``(v, ratio, singular)``, ``v = 0`` where singular."""
        if self.arm.m == 2:
            if q.ndim == 1:  # planar_solve works on batches (N, ..., n)
                v, ratio, bad = planar_solve(
                    self.arm.links, self.cholesky, q[None], np.asarray(d)[None], self.rcond
                )
                return v[0], ratio[0], bad[0]
            return planar_solve(self.arm.links, self.cholesky, q, d, self.rcond)
        G, ratio, bad = gram_inverse(self.arm.jacob(q), self.weight_inverse, rcond=self.rcond)
        return (G @ d[..., None])[..., 0], ratio, bad

    def singular(self, q):
        """``(ratio, singular)``: ``σ_min/σ_max`` of ``J`` (weighted) and the singular rule."""
        _, ratio, bad = self.solve(q, np.zeros((*np.shape(q)[:-1], self.arm.m)))
        return ratio, bad

    def gain_free(self, q, xd, locked):
        """``h = P G e`` with unit gain and no cap, ``e``, and the singular test.

        Returns ``(h, e, ratio, singular)``. The gain and the cap multiply ``h``
        by a positive scalar, so rest and convergence tests made on ``h`` do not
        depend on them.
        """
        error = self.arm.task_error(xd, q)
        h, ratio, bad = self.solve(q, error)
        return np.where(locked, 0.0, h), error, ratio, bad

    def __call__(self, q, xd, locked):
        """The velocity ``σ(‖e‖) h`` (eq. 7 in joint space)."""
        h, error, _, _ = self.gain_free(q, xd, locked)
        # The cap bounds the commanded task speed in the task's own (scaled) units.
        speed = np.linalg.norm(self.arm.task_scale * error, axis=-1)
        return self.law.speed_factor(speed)[..., None] * h


@keyword_only("law")
def field_jacobian(arm: PlanarArm, q, xd, failed, *, law: ControlLaw | None = None) -> np.ndarray:
    """Analytic ``J̄ = ∂g/∂q`` of the failed arm's velocity field (eq. 17), shape ``(..., n, n)``.

    With ``B = W⁻¹Jᵀ``, ``A = J W⁻¹ Jᵀ`` and ``λ = A⁻¹ e``, ``G e = B λ`` and
    ``∂(G e)/∂q_k = W⁻¹ H_kᵀ λ + B A⁻¹ (∂e/∂q_k − (H_k W⁻¹ Jᵀ + J W⁻¹ H_kᵀ) λ)``,
    ``H_k = ∂J/∂q_k``, ``∂e/∂q_k = −j_k`` (a spatial pose's orientation rows: the
    arm's :meth:`~fttools.model.spatial.SpatialArm.error_derivative`). Valid at any
    nonsingular configuration, not only at rest points; the speed cap's gradient is included.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.model.field import field_jacobian
    >>> field_jacobian(PlanarArm(), [0.1, 0.8, 0.3], paper.XD, failed=2).shape
    (3, 3)
    """
    law = as_control_law(law)
    q = as_batch(q, arm.n, "q")
    xd = target_position(arm, xd)
    mask = locked_mask(failed, arm.n, q.shape[:-1])
    W_inv = law.weight_inverse(arm.n)
    W_inv = np.eye(arm.n) if W_inv is None else W_inv
    J = arm.jacob(q)
    H = arm.jacob_derivative(q)  # (..., m, n, n), last axis k
    JT = np.swapaxes(J, -1, -2)
    B = W_inv @ JT
    A = J @ B
    if np.any(gram_inverse(J, W_inv)[2]):
        raise ValueError("the linearisation is undefined at a singular configuration of J")
    A_inv = np.linalg.inv(A)
    e = arm.task_error(xd, q)
    lam = (A_inv @ e[..., None])[..., 0]  # (..., m)
    Hk = np.moveaxis(H, -1, -3)  # (..., k, m, n)
    term1 = np.einsum("ij,...kaj,...a->...ik", W_inv, Hk, lam)
    dA_lam = np.einsum("...kaj,...jb,...b->...ka", Hk, B, lam) + np.einsum(
        "...aj,ji,...kbi,...b->...ka", J, W_inv, Hk, lam
    )
    D = arm.error_derivative(e, J)  # ∂e/∂q: −J, but for a spatial pose's orientation rows
    rhs = np.swapaxes(D, -1, -2) - dA_lam  # (..., k, m): ∂e/∂q_k − ∂A_k λ
    term2 = np.einsum("...ia,...ab,...kb->...ik", B, A_inv, rhs)
    Dh = term1 + term2
    h = (B @ lam[..., None])[..., 0]
    # The cap measures the error in the task's units, S e (the pose task's orientation scale).
    S = arm.task_scale
    r = np.linalg.norm(S * e, axis=-1)
    sigma = law.speed_factor(r)
    Dh = np.where(mask[..., :, None], 0.0, Dh)
    h = np.where(mask, 0.0, h)
    Jbar = sigma[..., None, None] * Dh
    if law.max_speed is not None:
        capped = law.gain * r > law.max_speed
        with np.errstate(divide="ignore", invalid="ignore"):
            grad = -law.max_speed * np.einsum("...a,...ak->...k", S * S * e, D) / r[..., None] ** 3
        grad = np.where(capped[..., None], grad, 0.0)
        Jbar = Jbar + h[..., :, None] * grad[..., None, :]
    return Jbar


def finite_difference_jacobian(
    field: Callable[[np.ndarray], np.ndarray], q, locked, step: float
) -> np.ndarray:
    """Central-difference ``∂field/∂q`` of shape ``(N, n, n)``, locked rows and columns zero."""
    n = q.shape[-1]
    eye = np.eye(n)
    cols = [(field(q + step * eye[k]) - field(q - step * eye[k])) / (2 * step) for k in range(n)]
    A = np.stack(cols, axis=-1)
    return np.where(locked[:, None, :] | locked[:, :, None], 0.0, A)


def newton_rest(
    field: Callable[[np.ndarray], np.ndarray],
    q,
    locked,
    *,
    tol: float,
    max_iter: int,
    step: float,
    rcond: float,
    max_move: float | None = None,
) -> np.ndarray:
    """Newton's method for rest points ``field(q) = 0`` in the healthy joints, batched.

    The field's derivative is taken by central differences (:func:`finite_difference_jacobian`)
    and each step solved in least squares (``pinv`` with ``rcond``), so curves of
    equilibria — more healthy joints than task coordinates — are handled: the step
    is the minimum-norm one. The iteration stops when every row's residual is at
    most ``tol`` or after ``max_iter`` steps; ``max_move`` (if given) caps the
    length of a step, which keeps Newton from jumping across the torus from a
    poor start.

    Parameters
    ----------
    field : callable
        ``field(q) -> (N, n)``: the velocity (any positive scaling), zero in the
        locked joints.
    q : numpy.ndarray, shape (N, n)
    locked : numpy.ndarray of bool, shape (N, n)
    tol, max_iter, step, rcond, max_move
        As above; ``step`` is the finite-difference step in radians.

    Returns
    -------
    numpy.ndarray, shape (N, n)
        The iterates after the last step (check the residual to see which converged).
    """
    for _ in range(max_iter):
        hq = field(q)
        if np.all(np.linalg.norm(hq, axis=-1) <= tol):
            break
        A = finite_difference_jacobian(field, q, locked, step)
        dq = -(np.linalg.pinv(A, rcond=rcond) @ hq[:, :, None])[:, :, 0]
        if max_move is not None:
            norm = np.linalg.norm(dq, axis=-1, keepdims=True)
            dq = np.where(norm > max_move, dq * max_move / np.maximum(norm, 1e-300), dq)
        q = q + np.where(locked, 0.0, dq)
    return q


def is_attracting(A, locked, *, tol: float) -> np.ndarray:
    """True where no eigenvalue of ``A`` restricted to the healthy joints has real part > ``tol``.

    ``A`` of shape ``(N, n, n)`` is the field's derivative with zero locked rows
    and columns (as :func:`finite_difference_jacobian` returns it).
    """
    n = A.shape[-1]
    # Locked joints contribute a zero row and column; give them a harmless −1 eigenvalue.
    A = A - np.where(locked, 1.0, 0.0)[:, :, None] * np.eye(n)
    return np.max(np.linalg.eigvals(A).real, axis=-1) <= tol
