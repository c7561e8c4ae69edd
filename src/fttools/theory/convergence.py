"""How fast a failed arm's motion converges at its end (paper §IV-B, eq. 17).

The last stretch of a motion that comes to rest is the linearised one,
``d(Δq)/dt = J̄ Δq`` (eq. 17): its slowest eigenvalue (:func:`slowest_eigenvalues`)
sets the time constant, and :func:`converge_times` turns the time a motion
entered the ball around ``x_d`` — or, for a motion stopped outside it, the
linearised remainder — into :attr:`fttools.theory.outcomes.MotionResult.time_to_converge`.
"""

from __future__ import annotations

import numpy as np

from fttools.model.arm import PlanarArm
from fttools.model.checked import CheckedTarget, target_position
from fttools.model.field import SINGULAR_RCOND, field_jacobian, locked_mask
from fttools.model.inverse import gram_inverse
from fttools.model.law import ControlLaw, as_control_law
from fttools.util.deprecation import keyword_only
from fttools.util.validation import as_batch

__all__ = ["converge_times", "slowest_eigenvalues"]

#: ``field_jacobian`` is undefined below this singular-value ratio of ``J``.
SLOWEST_RCOND_FLOOR = 1e-9


@keyword_only("law")
def slowest_eigenvalues(
    arm: PlanarArm, q, xd, failed, *, law: ControlLaw | None = None, rcond=SINGULAR_RCOND
) -> np.ndarray:
    """Real part of the slowest eigenvalue of the failed arm's linearised motion at ``q`` (eq. 17).

    The eigenvalue with the largest real part of ``J̄ = ∂g/∂q``
    (:func:`fttools.model.field.field_jacobian`) restricted to the healthy joints;
    at a sink it is negative, and ``1/|λ|`` is the time constant of the last
    stretch of the motion. With more healthy joints than task coordinates the
    eigenvalues 0 of the self-motion are left out. NaN where ``J`` is singular
    (``rcond``, at least :data:`SLOWEST_RCOND_FLOOR`).

    Parameters
    ----------
    arm : PlanarArm
    q : array_like, shape (..., n)
    xd : array_like, shape (m,) or (..., m)
    failed : int, sequence of int, or bool array
    law : ControlLaw, optional

    Returns
    -------
    numpy.ndarray, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.theory.convergence import slowest_eigenvalues
    >>> arm = PlanarArm()
    >>> q = np.radians([10.0, 80.0, 30.0])
    >>> bool(slowest_eigenvalues(arm, q, arm.fkine(q), failed=3) < 0)
    True
    """
    law = as_control_law(law)
    q = as_batch(q, arm.n, "q")
    batch = q.shape[:-1]
    xd = np.broadcast_to(np.asarray(target_position(arm, xd), dtype=np.float64), (*batch, arm.m))
    locked = locked_mask(failed, arm.n, batch)
    # The singular rule of the field (the weighted J), and field_jacobian's own floor.
    _, ratio, _ = gram_inverse(arm.jacob(q), law.weight_inverse(arm.n))
    ok = ratio >= max(rcond, SLOWEST_RCOND_FLOOR)
    out = np.full(batch, np.nan)
    if not np.any(ok):
        return out
    A = field_jacobian(arm, q[ok], CheckedTarget(arm, xd[ok]), locked[ok], law=law)
    # The locked joints' zero rows and columns would add eigenvalues 0: push them far down.
    scale = 1.0 + np.abs(A).sum(axis=(-2, -1))
    A = A - np.eye(arm.n) * (locked[ok] * 1e6 * scale[:, None])[:, None, :]
    values = np.linalg.eigvals(A).real
    # With more healthy joints than task coordinates the rest points form a manifold
    # (self-motion): its directions add eigenvalues 0, which say nothing of the approach.
    extra = np.maximum((~locked[ok]).sum(axis=-1) - arm.m, 0)
    order = np.argsort(np.abs(values), axis=-1)
    rank = np.argsort(order, axis=-1)  # rank of each eigenvalue by |real part|
    values = np.where(rank < extra[:, None], -np.inf, values)
    slowest = values.max(axis=-1)
    out[ok] = np.where(np.isfinite(slowest), slowest, np.nan)
    return out


def converge_times(correct, t, arrival, last_error, slowest, arrival_tol) -> np.ndarray:
    """The time to converge of each motion, NaN where it did not end at ``x_d``.

    Parameters
    ----------
    correct : numpy.ndarray of bool, shape (N,)
        Rows that ended :attr:`~fttools.theory.outcomes.Outcome.CORRECT`.
    t : numpy.ndarray, shape (N,)
        When each motion was stopped.
    arrival : numpy.ndarray, shape (N,)
        When ``‖x_d − x‖`` last entered the ball of radius ``arrival_tol`` (NaN
        if it was outside at the stop).
    last_error : numpy.ndarray, shape (N,)
        ``‖x_d − x‖`` at the last accepted step.
    slowest : numpy.ndarray, shape (N,)
        :func:`slowest_eigenvalues` at the rest point.
    arrival_tol : float

    Returns
    -------
    numpy.ndarray, shape (N,)
        ``arrival`` where the motion entered the ball; for one stopped outside it
        (certified, or at rest at ``x_d`` while still creeping toward it) the
        stop time plus ``ln(‖e‖/arrival_tol)/|λ|``.
    """
    converged = np.zeros(len(correct))
    converged[:] = np.nan
    converged[correct] = arrival[correct]
    # A certified motion was accepted before it entered the ball: its last stretch is the
    # linearised one, ‖e‖ ∝ exp(λ t), from the error at the certificate.
    tail = correct & np.isnan(arrival) & np.isfinite(last_error) & (slowest < 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        converged[tail] = t[tail] + np.log(last_error[tail] / arrival_tol) / -slowest[tail]
    return converged
