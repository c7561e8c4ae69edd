"""A certificate that a failed arm reaches ``x_d``: accepted inside the region of attraction (§IV).

A failed arm that has come close to ``x_d`` would take many more steps to
creep the last digits of the way. Where the arm is *provably* inside the
region of attraction of the rest point at ``x_d``, the motion can be accepted
there: its outcome is decided, and the configuration it tends to is the unique
solution of ``f(q) = x_d`` nearby, found by Newton's method.

The proof, at a configuration ``q`` with the task error ``e = x_d − f(q)``.
With the joints ``L`` locked and ``G`` the control law's inverse of the full
Jacobian (``J G = I``), the error moves by (eqs. 3, 5–7)

    ``ė = −σ J P G e = −σ (I − J_L G_L) e``,

where ``J_L`` are the locked columns of ``J`` and ``G_L`` the locked rows of
``G``. Hence ``d‖e‖/dt ≤ −σ (1 − κ) ‖e‖`` wherever ``κ = ‖J_L G_L‖ < 1``, and
the path is short: ``‖q̇‖ = σ ‖P G e‖ ≤ σ ‖G‖ ‖e‖``, so its whole length is at
most ``‖e‖ ‖G‖ / (1 − κ)``, whatever the gain or speed cap ``σ > 0``. The
certificate bounds ``κ``, ``‖G‖`` and the singular-value ratio of ``J`` over a
ball ``B(q, ρ)`` from their values at ``q`` and a Lipschitz constant of ``J``
(:func:`jacobian_lipschitz`; the perturbation bound of the pseudoinverse of a
matrix of full row rank, ``‖B⁺ − A⁺‖ ≤ ‖B − A‖ ‖A⁺‖ (‖A⁺‖ + ‖B⁺‖)``). If, on the
ball, ``κ < 1``, ``J`` stays clear of the singular rule and the length bound is
below ``ρ``, the motion never leaves the ball (at the first time it would,
the bound would already hold), ``‖e‖`` decays exponentially, and the arm
reaches ``x_d``. With as many free joints as task coordinates the free columns
``J_F`` of ``J`` stay invertible on the ball (``‖J_F(q') − J_F(q)‖ < σ_min(J_F(q))``),
so ``f(q') = x_d`` has one solution there: the motion's limit, which Newton's
method finds.

:func:`attraction_certificate` is the batched numpy form; the compiled 3R
kernel (:func:`fttools.engine.failed_kernel.planar_failed_motions`) computes the same
bounds with the constants here (:data:`CERTIFY_FROM`, :data:`CERTIFY_RADIUS`,
:data:`CERTIFY_NEWTON_STEPS`).
"""

from __future__ import annotations

import numpy as np

from fttools.model.arm import PLANAR_CHAIN, PlanarArm
from fttools.model.field import SINGULAR_RCOND, locked_mask
from fttools.model.law import ControlLaw, as_control_law
from fttools.util.deprecation import keyword_only
from fttools.util.validation import as_batch, as_positive_scalar

__all__ = ["attraction_certificate", "jacobian_lipschitz"]

#: The certificate is tried once ``‖x_d − x‖`` is below this fraction of the reach
#: (farther away the bounds over the ball are too loose to close; measured on the
#: sweep's failures, it first holds near ``‖e‖ ≈ 1e-3`` of the reach).
CERTIFY_FROM = 1e-2
#: The ball's radius as a multiple of the path-length bound at ``q`` (the bounds
#: over the ball must still leave the length below the radius).
CERTIFY_RADIUS = 2.0
#: The error is measured in the eigenvector coordinates of ``C = J_L G_L`` (there
#: its decay rate is ``1 −`` the largest eigenvalue, the best a norm can show; in
#: plain coordinates ``C``, not symmetric, can have norm above 1 while the arm
#: converges) where the eigenvalues are real and apart by this ...
CERTIFY_EIGEN_GAP = 1e-9
#: ... and the eigenvectors' condition number is at most this (it multiplies every
#: bound over the ball); otherwise in plain coordinates.
CERTIFY_MAX_CONDITION = 1e3
#: Newton steps for the motion's limit (quadratic convergence from ``‖e‖ ≤ 1e-2``
#: of the reach reaches round-off in four or five).
CERTIFY_NEWTON_STEPS = 8
#: After a failed try the certificate waits until ``‖x_d − x‖`` has shrunk by this
#: factor (each try costs about a step; the bounds tighten with the error).
CERTIFY_RETRY = 0.5


def jacobian_lipschitz(links) -> float:
    """A Lipschitz constant of a planar arm's Jacobian: ``‖J(q') − J(q)‖_F ≤ c ‖q' − q‖``.

    Column ``k`` of ``J`` is ``Σ_{i≥k} l_i (−sin θ_i, cos θ_i)``; its derivative
    in ``q_j`` has length at most ``t_{max(j,k)}``, ``t_k = Σ_{i≥k} l_i``, so
    ``c = √(Σ_j Σ_k t_{max(j,k)}²)`` (the orientation row of the pose task is
    constant).

    Examples
    --------
    >>> from fttools.model.certificate import jacobian_lipschitz
    >>> round(jacobian_lipschitz([1.0, 1.0, 1.0]) ** 2, 12)
    26.0
    """
    links = np.asarray(links, dtype=np.float64)
    tails = np.cumsum(links[::-1])[::-1]
    n = links.size
    index = np.maximum.outer(np.arange(n), np.arange(n))
    return float(np.sqrt(np.sum(tails[index] ** 2)))


def _error_coordinates(C):
    """Coordinates ``u = T⁻¹ e`` in which ``C`` is diagonal, where that is well conditioned.

    The columns of ``T`` are unit eigenvectors of ``C`` if its eigenvalues are
    real and apart by :data:`CERTIFY_EIGEN_GAP` and ``T`` has condition number at
    most :data:`CERTIFY_MAX_CONDITION`; otherwise ``T = I``.
    """
    values, vectors = np.linalg.eig(C)
    real = np.all(np.isreal(values), axis=-1)
    values, vectors = values.real, vectors.real
    gap = np.abs(values[..., :, None] - values[..., None, :])
    gap = gap + np.diag(np.full(C.shape[-1], np.inf))
    if C.shape[-1] >= 3:
        # One lock makes C = j gᵀ of rank one: its eigenvalue 0 repeats m − 1 times, with
        # eigenvectors spanning g⊥ (well conditioned unless C is near defective, which the
        # condition test refuses). Those pairs need no gap; the rule for m = 2 (where two
        # zero eigenvalues mean a nilpotent C) stays the compiled 3R kernel's.
        zero = np.abs(values) <= CERTIFY_EIGEN_GAP
        gap = np.where(zero[..., :, None] & zero[..., None, :], np.inf, gap)
    T = vectors / np.linalg.norm(vectors, axis=-2, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        condition = np.linalg.cond(T)
    apart = gap.min(axis=(-2, -1)) > CERTIFY_EIGEN_GAP
    good = real & apart & (condition <= CERTIFY_MAX_CONDITION)
    return np.where(good[..., None, None], T, np.eye(C.shape[-1]))


def attraction_certificate(
    arm: PlanarArm,
    q,
    xd,
    failed,
    *,
    law: ControlLaw | None = None,
    rcond: float = SINGULAR_RCOND,
    xtol: float | None = None,
):
    """Whether each failed arm at ``q`` provably reaches ``x_d``, and the configuration it tends to.

    Parameters
    ----------
    arm : PlanarArm
    q : array_like, shape (n,) or (..., n)
        Configurations of the failed arms (radians).
    xd : array_like, shape (m,) or (..., m)
        Desired task positions; broadcast against ``q``.
    failed : int, sequence of int, or bool array
        Locked joints, numbered from 1, or a mask (see
        :func:`fttools.model.field.locked_mask`). Only arms with as many free joints as
        task coordinates can be certified, and only planar chains: the bound on the
        Jacobian's change (:func:`jacobian_lipschitz`) and the error's dynamics
        ``ė = −J q̇`` are theirs (a spatial pose's error, a rotation vector, moves by
        ``ė = −A(e) ω``). A spatial arm is never certified: its motions run on to the
        arrival test, the same outcome.
    law : ControlLaw, optional
        The control law (its weighting matters; gain and cap do not).
    rcond : float, optional
        The singular rule the motion stops on; the ball must stay clear of it.
    xtol : float, optional
        Newton's result must solve ``f(q) = x_d`` to this; default ``1e-8 × reach``.

    Returns
    -------
    certified : numpy.ndarray of bool, shape (...)
    q_limit : numpy.ndarray, shape (..., n)
        Where a certified motion tends to (``q`` itself where not certified).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.model.certificate import attraction_certificate
    >>> arm = PlanarArm()
    >>> q = np.array([0.1, 1.2, 0.4])
    >>> xd = arm.fkine(q) + [1e-4, -2e-4]
    >>> ok, q_limit = attraction_certificate(arm, q, xd, failed=3)
    >>> bool(ok), bool(np.linalg.norm(arm.fkine(q_limit) - xd) < 1e-12), float(q_limit[2])
    (True, True, 0.4)
    >>> bool(attraction_certificate(arm, q, arm.fkine(q) + [0.3, 0.0], failed=3)[0])
    False
    """
    law = as_control_law(law)
    q = as_batch(q, arm.n, "q")
    xd = as_batch(xd, arm.m, "x_d")
    batch = np.broadcast_shapes(q.shape[:-1], xd.shape[:-1])
    q = np.broadcast_to(q, (*batch, arm.n)).astype(np.float64)
    xd = np.broadcast_to(xd, (*batch, arm.m))
    locked = locked_mask(failed, arm.n, batch)
    rcond = as_positive_scalar(rcond, "rcond")
    xtol = 1e-8 * arm.reach if xtol is None else as_positive_scalar(xtol, "xtol")
    if PLANAR_CHAIN not in arm.capabilities:
        return np.zeros(batch, dtype=bool), q.copy()

    W_inv = law.weight_inverse(arm.n)
    L = np.eye(arm.n) if W_inv is None else np.linalg.cholesky(W_inv)
    L_norm = np.linalg.norm(L, 2)
    lip = jacobian_lipschitz(arm.links)

    J = arm.jacob(q)
    Jw = J @ L
    s = np.linalg.svd(Jw, compute_uv=False)
    s_min, s_max = s[..., -1], s[..., 0]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        G = L @ np.linalg.pinv(Jw)
        J_locked = J * locked[..., None, :]
        C = J_locked @ G
        T = _error_coordinates(C)
        T_inv = np.linalg.inv(T)
        t_norm = np.linalg.norm(T, 2, axis=(-2, -1))
        condition = t_norm * np.linalg.norm(T_inv, 2, axis=(-2, -1))
        kappa = np.linalg.norm(T_inv @ C @ T, 2, axis=(-2, -1))
        # The pose's orientation error wrapped: q with a joint turned once more is the same
        # configuration (PlanarArm.task_error), not one 2π away from x_d.
        e = arm.task_error(xd, q)
        error = np.linalg.norm(e, axis=-1)
        u = np.linalg.norm((T_inv @ e[..., None])[..., 0], axis=-1)
        rho = CERTIFY_RADIUS * L_norm / s_min * t_norm * u / (1.0 - kappa)
        dJ = lip * rho
        s_lo = s_min - dJ * L_norm
        s_hi = s_max + dJ * L_norm
        g_hi = L_norm / s_lo
        dG = L_norm * (dJ * L_norm) / s_min * (1.0 / s_min + 1.0 / s_lo)
        dC = dJ * g_hi + np.linalg.norm(J_locked, 2, axis=(-2, -1)) * dG
        kappa_hi = kappa + condition * dC
        length = g_hi * t_norm * u / (1.0 - kappa_hi)
        order = np.argsort(locked, axis=-1, kind="stable")[..., : arm.m]
        JF = np.take_along_axis(J, order[..., None, :], axis=-1)
        sF = np.linalg.svd(JF, compute_uv=False)[..., -1]
        ok = (
            ((~locked).sum(axis=-1) == arm.m)
            & (error <= CERTIFY_FROM * arm.reach)
            & (kappa < 1.0)
            & (s_lo > 0.0)
            & (s_lo >= rcond * s_hi)
            & (kappa_hi < 1.0)
            & (length < rho)
            & (dJ < sF)
        )
    q_limit = q.copy()
    rows = np.flatnonzero(ok.reshape(-1))
    if rows.size:
        qs = q.reshape(-1, arm.n)[rows].copy()
        cols = order.reshape(-1, arm.m)[rows]
        target = xd.reshape(-1, arm.m)[rows]
        for _ in range(CERTIFY_NEWTON_STEPS):
            JFs = np.take_along_axis(arm.jacob(qs), cols[:, None, :], axis=-1)
            step = np.linalg.solve(JFs, arm.task_error(target, qs)[..., None])[..., 0]
            np.put_along_axis(qs, cols, np.take_along_axis(qs, cols, axis=-1) + step, axis=-1)
        solved = (arm.task_distance(target, qs) <= xtol) & (
            np.linalg.norm(qs - q.reshape(-1, arm.n)[rows], axis=-1) <= rho.reshape(-1)[rows]
        )
        flat_ok = ok.reshape(-1).copy()
        flat_ok[rows] = solved
        ok = flat_ok.reshape(batch)
        q_limit.reshape(-1, arm.n)[rows[solved]] = qs[solved]
    return ok, q_limit


# Wrapped here rather than decorated: mutmut (`make mutation`) leaves decorated
# functions unmutated.
attraction_certificate = keyword_only("law")(attraction_certificate)
