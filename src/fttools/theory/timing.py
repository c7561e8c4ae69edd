"""How long a failed arm takes to reach ``x_d``: the time to converge, predicted (§IV).

The paper's convergence guarantee says that the failed arm reaches ``x_d``
*eventually*. Near a post-failure solution the motion is the linearised one
(eq. 17): the task error decays like ``exp(λ t)``, with ``λ`` the slowest
eigenvalue at the solution (:func:`fttools.theory.convergence.slowest_eigenvalues`), so the
arm needs about

    ``T ≈ ln(‖e₀‖ / tol) / |λ|``

to come within ``tol`` of ``x_d`` from the error ``‖e₀‖`` at the lock. Where
the post-failure solution is nearly singular, ``|λ|`` is tiny and ``T`` long:
the arm converges, but too late for a task. The prediction ignores the
nonlinear start of the motion and the path to the solution: on the arm it was
calibrated on it lies within the factors of :data:`PREDICTION_RANGE` of the
simulated times, but on other arms the path can make it far too short — on the
unit arm a failed arm creeps along the folded line ``q₃ = 180°`` (with
``l₂ = l₃`` the free columns' Jacobian is rank-deficient there while ``J`` is
regular) for 6 578 s where 39.6–75.2 s are predicted, and a lock near
``q₃ = 0`` can end singular; and where the motion approaches the solution with
its slow mode barely excited it arrives far sooner than predicted (0.35 times,
a lock of the tapered arm). The time-budgeted measures therefore simulate every
lock (:func:`fttools.analysis.procedure.budget_decisions`): the prediction
explains where the slow locks are (Chapter 9), it decides nothing.

A speed limit ``v_max`` caps ``‖ẋ_c‖`` while ``‖e‖ > v_max/K_e``: the
prediction adds the time the capped part takes, ``(‖e₀‖ − v_max/K_e)/(v_max ρ)``
with ``ρ = |λ|/K_e`` the slowest rate per unit gain.
"""

from __future__ import annotations

import warnings

import numpy as np

from fttools.model.arm import CLOSED_FORM_3R, PlanarArm
from fttools.model.checked import CheckedTarget, target_position
from fttools.model.field import SINGULAR_RCOND, locked_mask
from fttools.model.ik3r import two_link_ik
from fttools.model.law import ControlLaw, as_control_law
from fttools.theory.convergence import slowest_eigenvalues
from fttools.util.deprecation import keyword_only
from fttools.util.validation import as_batch, as_positive_scalar

__all__ = ["post_failure_solutions", "predicted_time_to_converge"]

#: Simulated time to converge over predicted time (the smallest and the largest over
#: the attracting solutions) on random locks: measured 0.49 … 1.50 over 4 × 3000 random
#: locks of the tapered arm (links 1, 0.7, 0.4; x_d = [0.735, 0.735]; pseudoinverse, a
#: speed cap of 0.3, W = diag(1, 2, 3)), 0.80 … 1.05 for 90 % of them, widened by a fifth;
#: 0.54 … 1.56 over the 560 correct motions of the LSODA sample (four arms, twelve laws;
#: tests/test_lsoda_reference.py). A description of typical locks, not a bound: single
#: locks fall far outside on both sides (tests/test_timing.py: 87 times longer along the
#: fold of the unit arm, 0.35 times where the slow mode is barely excited), so no
#: decision rests on it. Under a tight speed cap the capped part is predicted far less
#: well (measured 0.11 … 2.4 at ``v_max = 0.02``).
PREDICTION_RANGE = (0.4, 1.8)


def _require_3r(arm: PlanarArm) -> None:
    arm.require(CLOSED_FORM_3R, "the closed-form post-failure solutions")


def post_failure_solutions(arm: PlanarArm, q, xd, failed) -> tuple[np.ndarray, np.ndarray]:
    """The configurations at ``x_d`` with the locked joint's angle of ``q``: at most two per row.

    A planar 3R arm with one joint locked is a two-link arm — the locked joint
    welds two links into one, or (joint 1) fixes the base of the other two —
    solved in closed form.

    Parameters
    ----------
    arm : PlanarArm
        A planar 3R arm with the position task.
    q : array_like, shape (..., 3)
        Configurations at the lock (only the locked angle is used).
    xd : array_like, shape (2,) or (..., 2)
    failed : int, sequence of int, or bool array
        One locked joint per row.

    Returns
    -------
    solutions : numpy.ndarray, shape (..., 2, 3)
    ok : numpy.ndarray of bool, shape (..., 2)
        Which solutions exist.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.theory.timing import post_failure_solutions
    >>> arm = PlanarArm()
    >>> q = np.radians([10.0, 80.0, 30.0])
    >>> sols, ok = post_failure_solutions(arm, q, [1.2, 1.4], failed=3)
    >>> ok.tolist(), np.allclose(arm.fkine(sols), [1.2, 1.4]), np.allclose(sols[:, 2], q[2])
    ([True, True], True, True)
    """
    _require_3r(arm)
    q = as_batch(q, 3, "q")
    batch = q.shape[:-1]
    xd = np.broadcast_to(np.asarray(xd, dtype=np.float64), (*batch, 2))
    locked = locked_mask(failed, 3, batch)
    if not np.all(locked.sum(axis=-1) == 1):
        raise ValueError("post_failure_solutions needs exactly one locked joint per row")
    l1, l2, l3 = arm.links
    joint = np.argmax(locked, axis=-1)
    theta = np.take_along_axis(q, joint[..., None], axis=-1)[..., 0]
    out = np.zeros((*batch, 2, 3))
    ok = np.zeros((*batch, 2), dtype=bool)
    # A welded link of length 0 (an ill-posed two-link arm) divides by zero: masked below.
    with np.errstate(divide="ignore", invalid="ignore"):
        # Joint 1 locked: links 2 and 3 reach x_d from the end of link 1, in its frame.
        sel = joint == 0
        if np.any(sel):
            th = theta[sel]
            w = xd[sel] - l1 * np.stack([np.cos(th), np.sin(th)], axis=-1)
            a, b, good = two_link_ik(l2, l3, w)  # absolute angle of link 2, relative of link 3
            sol = np.stack([np.broadcast_to(th, a.shape), a - th, b], axis=-1)
            out[sel] = np.moveaxis(sol, 0, -2)
            ok[sel] = np.moveaxis(good, 0, -1)
        # Joint 2 locked: links 1 and 2 welded (the vector l1 + l2 e^{iθ}).
        sel = joint == 1
        if np.any(sel):
            th = theta[sel]
            v = np.stack([l1 + l2 * np.cos(th), l2 * np.sin(th)], axis=-1)
            r12, gamma = np.hypot(v[..., 0], v[..., 1]), np.arctan2(v[..., 1], v[..., 0])
            a, b, good = two_link_ik(r12, l3, xd[sel])
            sol = np.stack([a - gamma, np.broadcast_to(th, a.shape), b + gamma - th], axis=-1)
            out[sel] = np.moveaxis(sol, 0, -2)
            ok[sel] = np.moveaxis(good & (r12 > 1e-12), 0, -1)
        # Joint 3 locked: links 2 and 3 welded (the vector l2 + l3 e^{iθ}).
        sel = joint == 2
        if np.any(sel):
            th = theta[sel]
            v = np.stack([l2 + l3 * np.cos(th), l3 * np.sin(th)], axis=-1)
            r23, gamma = np.hypot(v[..., 0], v[..., 1]), np.arctan2(v[..., 1], v[..., 0])
            a, b, good = two_link_ik(l1, r23, xd[sel])
            sol = np.stack([a, b - gamma, np.broadcast_to(th, a.shape)], axis=-1)
            out[sel] = np.moveaxis(sol, 0, -2)
            ok[sel] = np.moveaxis(good & (r23 > 1e-12), 0, -1)
    return out, ok


def predicted_time_to_converge(
    arm: PlanarArm,
    q,
    xd,
    failed,
    *,
    law: ControlLaw | None = None,
    tol: float | None = None,
    rcond: float = SINGULAR_RCOND,
) -> tuple[np.ndarray, np.ndarray]:
    """The time the failed arm locked at ``q`` needs to come within ``tol`` of ``x_d``, predicted.

    ``ln(‖e₀‖/tol)/|λ|`` (plus the capped part under a speed limit) at each
    attracting post-failure solution (:func:`post_failure_solutions`, ``λ`` its
    slowest eigenvalue); the arm converges to one of them, which one only a
    simulation says, so the smallest and the largest are returned.

    Parameters
    ----------
    arm : PlanarArm
        A planar 3R arm with the position task.
    q : array_like, shape (..., 3)
        Configurations at the lock.
    xd : array_like, shape (2,) or (..., 2)
    failed : int, sequence of int, or bool array
        One locked joint per row.
    law : ControlLaw, optional
    tol : float, optional
        Default ``1e-8 × reach`` (the simulation's "at ``x_d``").
    rcond : float, optional
        Solutions at which ``J`` is singular are not attracting.

    Returns
    -------
    low, high : numpy.ndarray, shape (...)
        In seconds (times scale as ``1/K_e``); NaN where no post-failure
        solution attracts.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, simulate_motion
    >>> from fttools.theory.timing import predicted_time_to_converge
    >>> arm = PlanarArm()
    >>> q = np.radians([10.0, 80.0, 30.0])
    >>> low, high = predicted_time_to_converge(arm, q, [1.2, 1.4], failed=3)
    >>> t = simulate_motion(arm, q, [1.2, 1.4], failed=3).time_to_converge
    >>> bool(0.5 * low <= t <= 1.5 * high)
    True
    """
    law = as_control_law(law)
    _require_3r(arm)
    q = as_batch(q, 3, "q")
    batch = q.shape[:-1]
    xd = np.broadcast_to(np.asarray(target_position(arm, xd), dtype=np.float64), (*batch, 2))
    locked = locked_mask(failed, 3, batch)
    tol = 1e-8 * arm.reach if tol is None else as_positive_scalar(tol, "tol")
    solutions, ok = post_failure_solutions(arm, q, xd, locked)
    lam = np.full(ok.shape, np.nan)
    pairs = np.broadcast_to(locked[..., None, :], (*batch, 2, 3))
    targets = np.broadcast_to(xd[..., None, :], (*batch, 2, 2))
    lam[ok] = slowest_eigenvalues(
        arm, solutions[ok], CheckedTarget(arm, targets[ok]), pairs[ok], law=law, rcond=rcond
    )
    rate = np.where(lam < 0, -lam, np.nan)  # an attracting solution only
    error = np.linalg.norm(xd - arm.fkine(q), axis=-1)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        if law.max_speed is None:
            t = np.log(np.maximum(error, tol) / tol) / rate
        else:
            knee = law.max_speed / law.gain
            capped = np.maximum(error - knee, 0.0) / (law.max_speed * rate / law.gain)
            t = capped + np.log(np.maximum(np.minimum(error, knee), tol) / tol) / rate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # rows without an attracting solution
        return np.nanmin(t, axis=-1), np.nanmax(t, axis=-1)


# Wrapped here rather than decorated: mutmut (`make mutation`) leaves decorated
# functions unmutated.
predicted_time_to_converge = keyword_only("law")(predicted_time_to_converge)
