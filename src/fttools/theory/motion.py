"""Motion of an arm with locked joints, to rest: the dispatcher (paper §II eqs. 3, 5–7, §IV).

:func:`simulate_motion` checks its input once — configurations and targets
(:func:`fttools.theory.velocities.broadcast_inputs`), the locked joints, the
options (:class:`~fttools.theory.options.MotionOptions`, or the same as flat
keywords) and the engine (:func:`fttools.theory.engines.choose_engine`) — decides
which rows can still reach ``x_d`` (:mod:`fttools.theory.reachable`), hands the rows
to simulate to the engine, and computes what every engine's rows share: the slowest
eigenvalue at the rest point and the time to converge
(:mod:`fttools.theory.convergence`). The engines and their contract are in
:mod:`fttools.theory.engines`; the velocities of eqs. 5–7 in
:mod:`fttools.theory.velocities`; the healthy arm's nominal trajectories in
:mod:`fttools.theory.healthy`; outcomes and results in :mod:`fttools.theory.outcomes`.

**Gain invariance.** ``K_e`` and the speed limit multiply the velocity field
by a positive scalar ``σ(q) = min(K_e, v_max/‖x_d − x‖)``. That changes how
fast the arm moves along its path, never the path or where it ends; the rest
tests are made on the field divided by ``σ``, so outcomes do not depend on the
gain either. The tests check this on integrations, not by assumption.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fttools.model.arm import PlanarArm
from fttools.model.checked import CheckedTarget
from fttools.model.field import locked_mask
from fttools.model.law import ControlLaw, as_control_law
from fttools.theory.convergence import converge_times, slowest_eigenvalues
from fttools.theory.engine_base import MotionProblem
from fttools.theory.engines import choose_engine
from fttools.theory.options import MotionOptions
from fttools.theory.outcomes import MotionResult, Outcome
from fttools.theory.reachable import reachable_rows
from fttools.theory.stationary_manifolds import require_off_base
from fttools.theory.velocities import broadcast_inputs
from fttools.util.deprecation import renamed_keywords

__all__ = ["simulate_motion"]

#: The rest test's speed of a motion followed on to the arrival ball: never reached by
#: an arm still moving toward ``x_d`` before it is inside the ball (whose entry stops it).
FOLLOW_REST_TOL = 1e-300
#: The integration tolerances of a motion followed on to the arrival ball. At the
#: defaults (rtol 1e-8, atol 1e-10 on angles of order 1) the path's own error, ~3e-8
#: in ``x`` near rest, is as large as the default ball (1e-8 × reach): the error chatters
#: there and may never enter (seen: 95 s by LSODA, 1 011 s at the defaults). Four
#: decades tighter puts the path's error far inside the ball: against LSODA on 560
#: motions the worst time is 1.0e-4 relative (1.4e-4 at three decades), and a motion
#: whose slow mode is barely excited 8.2e-4 (1.7e-3 at three; tests/test_lsoda_reference.py).
FOLLOW_RTOL, FOLLOW_ATOL = 1e-12, 1e-14


@renamed_keywords(singular_rcond="rcond")
def simulate_motion(
    arm: PlanarArm,
    q0,
    xd,
    *,
    failed=(),
    law: ControlLaw | None = None,
    options: MotionOptions | None = None,
    engine: str = "auto",
    **flat,
) -> MotionResult:
    """Simulate many arms with locked joints under the control law until they come to rest.

    Integrates ``q̇ = P G(q) ẋ_c(q)`` in time, where ``P`` zeroes the locked
    joints' rates (eqs. 3, 5–7), for every start configuration at once, each
    with its own adaptive Dormand–Prince 5(4) step. The locked joints keep
    their angles from ``q0``: the failure happens at the start configuration.

    A motion stops, per configuration, at the first of (the engine contract of
    :mod:`fttools.theory.engines`, item 5):

    * ``σ_min/σ_max`` of ``J`` below ``rcond`` → :attr:`Outcome.SINGULAR`;
    * ``‖x_d − x‖ ≤ xtol`` → :attr:`Outcome.CORRECT`;
    * the gain-free speed ``‖q̇‖/σ`` below ``rest_tol`` and Newton's method
      finds, within 0.01 rad, an attracting equilibrium of the failed arm →
      the arm is at rest there (the polished equilibrium is reported) and
      the outcome is :attr:`Outcome.CORRECT` if it lies at ``x_d``, else
      :attr:`Outcome.ERRONEOUS`. Near-rest passages close to a saddle do
      not stop the motion;
    * with ``certify=True``, the motion provably inside the region of
      attraction of ``x_d`` → :attr:`Outcome.CORRECT` (``certified``);
    * the motion found periodic by the recurrence test
      (:data:`~fttools.theory.engine_base.CYCLE_START_STEPS`; both engines,
      during the explicit integration) → :attr:`Outcome.CYCLING`, with its period;
    * ``max_steps`` accepted steps: the motion is integrated again from its
      start by an implicit method (LSODA with the field's analytic Jacobian,
      the same stop tests but the recurrence test; :attr:`MotionResult.stiff`) for up to
      ``stiff_steps`` steps (not with ``record=True``), then →
      :attr:`Outcome.NOT_CONVERGED`.

    Before simulating, each row's ``x_d`` is checked against what the arm
    reaches with its locked angles (:attr:`MotionResult.target_reachable`). An
    arm that cannot reach ``x_d`` may still come to rest elsewhere or move
    forever; ``unreachable="stop"`` skips simulating it
    (:attr:`Outcome.UNREACHABLE`), where only "reaches ``x_d`` or not" matters
    (the sweep's brute force, the truth).

    Parameters
    ----------
    arm : PlanarArm
    q0 : array_like, shape (n,) or (..., n)
        Configurations at the moment of failure (radians).
    xd : array_like, shape (m,) or (..., m)
        Desired task position(s); broadcast against ``q0``.
    failed : int, sequence of int, or bool array, optional
        Locked joints, numbered from 1, or a mask per configuration (see
        :func:`~fttools.model.field.locked_mask`). Default: none (the healthy arm).
    law : ControlLaw, optional
        Gain, speed limit and weighting; default ``K_e = 1``, no cap, ``W = I``.
    options : MotionOptions, optional
        Tolerances, budgets, singular rules, certificate, ``unreachable``,
        ``record`` (see :class:`~fttools.theory.options.MotionOptions`).
    engine : {"auto", "numpy", "compiled"}, optional
        Which engine of :data:`~fttools.theory.engines.ENGINES` integrates:
        ``"auto"`` (default) the compiled one for the planar 3R arm when not
        recording, the numpy one otherwise.
    **flat
        The fields of :class:`~fttools.theory.options.MotionOptions` as keywords
        (``rtol=1e-9, certify=True``), a convenience; each may set only a field
        that ``options`` leaves at its default.

    Returns
    -------
    MotionResult

    Raises
    ------
    ValueError
        For an option out of range, an option given twice, an unknown engine, or
        an engine asked for what it does not do (``engine="compiled"`` with
        ``record=True`` or on another arm); for a position task, a target at the
        base of the arm (:func:`~fttools.theory.stationary_manifolds.require_off_base`).

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §II eqs. (3)–(7), §IV.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper, simulate_motion
    >>> arm = PlanarArm()
    >>> res = simulate_motion(arm, np.radians([0.0, 90.0, 45.0]), paper.XD, failed=3)
    >>> res.outcome.item() == 0, bool(res.distance < 1e-7)
    (True, True)
    >>> float(np.degrees(res.q_final[2]))  # joint 3 stayed locked
    45.0
    >>> from fttools.theory.options import MotionOptions
    >>> again = simulate_motion(arm, np.radians([0.0, 90.0, 45.0]), paper.XD, failed=3,
    ...                         options=MotionOptions(certify=True), engine="numpy")
    >>> bool(again.certified), again.outcome.item() == res.outcome.item()
    (True, True)
    """
    law = as_control_law(law)
    q0, xd, batch = broadcast_inputs(arm, q0, xd)
    if arm.task == "position":
        # At the base joint 1 is free on every self-motion manifold, so the failed arm's
        # rest points are not isolated: refused here as by every analysis and subcommand.
        # (For the pose task a turn of joint 1 turns the end effector: nothing is free.)
        require_off_base(arm, CheckedTarget(arm, xd))
    locked = locked_mask(failed, arm.n, batch)
    options = MotionOptions.merged(options, flat).resolve(arm.reach)
    chosen = choose_engine(engine, arm, options)
    N = int(np.prod(batch, dtype=np.int64))
    y0 = q0.reshape(N, arm.n)
    xdf = xd.reshape(N, arm.m)
    lockf = locked.reshape(N, arm.n)

    reachable = reachable_rows(arm, y0, xdf, lockf)
    q_final = y0.copy()
    status = np.full(N, int(Outcome.UNREACHABLE), dtype=np.int64)
    t = np.zeros(N)
    steps = np.zeros(N, dtype=np.int64)
    period = np.full(N, np.nan)
    certified = np.zeros(N, dtype=bool)
    stiff = np.zeros(N, dtype=bool)
    # When ‖x_d − x‖ last entered the ball of radius arrival_tol (NaN while outside), and
    # the error at the last accepted step: the arrival time of every row.
    arrival = np.full(N, np.nan)
    last_error = np.full(N, np.inf)
    rows = np.arange(N) if options.unreachable == "simulate" else np.flatnonzero(reachable)
    paths = [(np.zeros(1), y0[i][None].copy()) for i in range(N)] if options.record else None
    if rows.size:
        problem = MotionProblem(arm, law, y0[rows], xdf[rows], lockf[rows], options)
        run = chosen.run(problem)
        q_final[rows], status[rows], t[rows], steps[rows] = (
            run.q_final, run.status, run.time, run.steps,
        )  # fmt: skip
        period[rows], certified[rows], stiff[rows] = run.period, run.certified, run.stiff
        arrival[rows], last_error[rows] = run.arrival, run.error
        if paths is not None:
            for k, i in enumerate(rows):
                paths[i] = run.paths[k]
    if rows.size and options.follow and not options.certify:
        _follow_to_ball(chosen, arm, law, options, y0, xdf, lockf, status, arrival)
    slowest = np.full(N, np.nan)
    at_rest = np.flatnonzero((status == Outcome.CORRECT) | (status == Outcome.ERRONEOUS))
    if at_rest.size:
        # x_d was checked on the way in: passed on as checked.
        slowest[at_rest] = slowest_eigenvalues(
            arm,
            q_final[at_rest],
            CheckedTarget(arm, xdf[at_rest]),
            lockf[at_rest],
            law=law,
            rcond=options.rcond,
        )
    converged = converge_times(
        status == Outcome.CORRECT, t, arrival, last_error, slowest, options.arrival_tol
    )
    q_final = q_final.reshape((*batch, arm.n))
    return MotionResult(
        arm=arm,
        law=law,
        xd=np.array(xd),
        locked=locked,
        q0=np.array(q0),
        q_final=q_final,
        x_final=arm.fkine(q_final),
        outcome=status.reshape(batch),
        time=t.reshape(batch),
        steps=steps.reshape(batch),
        period=period.reshape(batch),
        target_reachable=reachable.reshape(batch),
        stiff=stiff.reshape(batch),
        certified=certified.reshape(batch),
        time_to_converge=converged.reshape(batch),
        time_extrapolated=((status == Outcome.CORRECT) & np.isnan(arrival)).reshape(batch),
        slowest_eigenvalue=slowest.reshape(batch),
        _paths=paths,
    )


def _follow_to_ball(engine, arm, law, options, y0, xdf, lockf, status, arrival) -> None:
    """Measure when the rows found at rest at ``x_d`` outside the arrival ball enter it.

    The rest test stops a motion once it barely moves (``rest_tol``), usually
    before ``‖x_d − x‖`` is within ``arrival_tol``: extrapolating from there along
    the slowest eigenvalue overstates the time where faster modes are still
    present (up to +29 % seen, where the slow mode is barely excited). These
    rows are integrated again from their start, by the same engine, at the
    tighter :data:`FOLLOW_RTOL` and :data:`FOLLOW_ATOL` and without the rest
    test, until they enter the ball (the ``xtol`` stop at ``min(xtol,
    arrival_tol)``). ``arrival`` is filled in place where they did within the
    step budget; elsewhere the extrapolation stays.
    """
    late = np.flatnonzero((status == Outcome.CORRECT) & np.isnan(arrival))
    if late.size == 0:
        return
    follow = dataclasses.replace(
        options,
        rest_tol=FOLLOW_REST_TOL,
        rtol=min(options.rtol, FOLLOW_RTOL),
        atol=min(options.atol, FOLLOW_ATOL),
        xtol=min(options.xtol, options.arrival_tol),
        unreachable="simulate",
        record=False,
    )
    problem = MotionProblem(arm, law, y0[late], xdf[late], lockf[late], follow)
    run = engine.run(problem)
    entered = (run.status == Outcome.CORRECT) & np.isfinite(run.arrival)
    arrival[late[entered]] = run.arrival[entered]
