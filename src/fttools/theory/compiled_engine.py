"""The compiled engines of the failed-arm motions: the 3R arm, any planar chain (§II, §IV).

:class:`CompiledEngine` adapts :func:`fttools.engine.failed_kernel.planar_failed_motions`:
the numpy engine's method and stop test, compiled, one motion after another, each
to its own end, with the recurrence test (:attr:`Outcome.CYCLING`). The rows its
explicit budget leaves moving are integrated again by the implicit method of
:func:`fttools.theory.engine_base.continue_stiff_rows` with the kernel's own
field and stop test (:func:`~fttools.engine.failed_kernel.failed_rhs`,
:func:`~fttools.engine.failed_kernel.failed_check`) and the numpy engine's
certificate tries (:class:`~fttools.theory.engine_base.CertificateTries`).
It refuses other arms and ``record=True``. :class:`ChainEngine` does the same with
:func:`fttools.engine.chain_kernel.chain_failed_motions` for any planar chain of up
to seven joints and either task, without the certificate in its explicit integration.
"""

from __future__ import annotations

import numpy as np

from fttools.engine import ode
from fttools.model.arm import CLOSED_FORM_3R, PLANAR_CHAIN, PlanarArm
from fttools.model.certificate import (
    CERTIFY_EIGEN_GAP,
    CERTIFY_MAX_CONDITION,
    CERTIFY_NEWTON_STEPS,
    CERTIFY_RADIUS,
    CERTIFY_RETRY,
    jacobian_lipschitz,
)
from fttools.theory.engine_base import (
    CYCLE_MIN_SIZE,
    CYCLE_NEAR,
    CYCLE_PERIOD_RTOL,
    CYCLE_START_STEPS,
    CYCLE_TOL,
    REST_FD_STEP,
    REST_MAX_MOVE,
    REST_NEWTON_STEPS,
    REST_RCOND,
    REST_STABILITY_TOL,
    ArrivalWatch,
    CertificateTries,
    EngineRun,
    MotionEngine,
    MotionProblem,
    continue_stiff_rows,
)
from fttools.theory.options import MotionOptions
from fttools.theory.outcomes import Outcome

__all__ = ["ChainEngine", "CompiledEngine"]

#: The settings and status codes the compiled kernel takes, in its order.
_KERNEL_REST = (REST_NEWTON_STEPS, REST_FD_STEP, REST_RCOND, REST_MAX_MOVE, REST_STABILITY_TOL)
_KERNEL_CYCLE = (CYCLE_START_STEPS, CYCLE_NEAR, CYCLE_TOL, CYCLE_PERIOD_RTOL, CYCLE_MIN_SIZE)
_KERNEL_CODES = (ode.CONTINUE, Outcome.CORRECT, Outcome.ERRONEOUS, Outcome.SINGULAR,
                 Outcome.NOT_CONVERGED, Outcome.CYCLING)  # fmt: skip


class CompiledEngine(MotionEngine):
    """The compiled 3R kernel, row by row, with the recurrence test.

    Refuses arms other than the planar 3R arm in a position task and
    ``record=True``. Meets every item of the contract: its implicit continuation
    certifies (item 8) by the numpy engine's certificate tries.
    """

    name = "compiled"
    lacks = ()

    def refusal(self, arm: PlanarArm, options: MotionOptions) -> str | None:
        if CLOSED_FORM_3R not in arm.capabilities:
            return (
                f"an arm of {arm.n} joints in a {arm.m}-dimensional task"
                " (it runs only the planar 3R arm in a position task; 'chain' runs the others)"
            )
        if options.record:
            return "record=True (recording the paths)"
        return None

    def run(self, problem: MotionProblem) -> EngineRun:
        # numba: imported (and its kernels loaded) on first use
        from fttools.engine import failed_kernel

        arm, law, opts = problem.arm, problem.law, problem.options
        field = problem.field
        run = EngineRun.start(problem)
        kernel_certify = (
            float(opts.certify), jacobian_lipschitz(arm.links),
            1.0 if field.cholesky is None else float(np.linalg.norm(field.cholesky, 2)),
            problem.certify_from, CERTIFY_RADIUS, CERTIFY_EIGEN_GAP, CERTIFY_MAX_CONDITION,
            CERTIFY_NEWTON_STEPS, CERTIFY_RETRY,
        )  # fmt: skip
        max_speed = np.inf if law.max_speed is None else law.max_speed
        (run.q_final[:], run.status[:], run.steps[:], run.time[:], run.period[:],
         run.certified[:], run.arrival[:], run.error[:]) = failed_kernel.planar_failed_motions(
            arm.links, field.cholesky, problem.q0, problem.xd, problem.locked,
            gain=law.gain, max_speed=max_speed,
            rtol=opts.rtol, atol=opts.atol, xtol=opts.xtol, rest_tol=opts.rest_tol,
            max_steps=opts.max_steps, rcond=opts.rcond, field_rcond=opts.field_rcond,
            rest=_KERNEL_REST, cycle=_KERNEL_CYCLE, certify=kernel_certify,
            codes=_KERNEL_CODES, arrival_tol=opts.arrival_tol,
        )  # fmt: skip

        # The kernel's field and stop test, one configuration at a time.
        L = np.eye(3) if field.cholesky is None else field.cholesky
        rest, codes = np.array(_KERNEL_REST), np.array(_KERNEL_CODES)
        xds, locks = problem.xd, problem.locked
        _continue_in_kernel(
            problem,
            run,
            lambda q, i: failed_kernel.failed_rhs(
                arm.links, L, q, xds[i], locks[i], opts.field_rcond, law.gain, max_speed
            ),
            lambda q, i: failed_kernel.failed_check(
                arm.links,
                L,
                q,
                xds[i],
                locks[i],
                opts.rcond,
                opts.xtol,
                opts.rest_tol,
                rest,
                codes,
            ),
        )
        return run


def _continue_in_kernel(problem: MotionProblem, run: EngineRun, rhs, check) -> None:
    """Item 8 for a compiled engine: the rows its explicit budget left moving, implicitly.

    :func:`~fttools.theory.engine_base.continue_stiff_rows` with the kernel's own field
    ``rhs(q, i)`` and stop test ``check(q, i) -> (code, q_reported)`` (one configuration
    of row ``i``), and the numpy engine's certificate tries
    (:class:`~fttools.theory.engine_base.CertificateTries`) as its continuation's.
    """
    tries = CertificateTries(problem)
    xds = problem.xd

    def row_rhs(q, rows):
        return rhs(q[0], rows[0])[None]

    def row_check(q, f, rows):
        code, q_star = check(q[0], rows[0])
        distance = problem.arm.task_distance(xds[rows], q)
        return tries(q, rows, np.array([code]), distance, q_star[None])

    continue_stiff_rows(
        problem, run, ArrivalWatch(problem, run), row_rhs, row_check, on_restart=tries.restart
    )


class ChainEngine(MotionEngine):
    """The compiled kernel of any planar chain, row by row, with the recurrence test.

    :func:`fttools.engine.chain_kernel.chain_failed_motions`: the numpy engine's
    method and stop test for ``n ≤`` :data:`~fttools.engine.chain.MAX_JOINTS`
    joints and the position or pose task. It does not try the attraction certificate
    in its explicit integration (item 6: a row the numpy engine would certify runs on
    to ``xtol``, the same outcome); its implicit continuation certifies by the numpy
    engine's certificate tries. Refuses ``record=True``.
    """

    name = "chain"
    lacks = ("the certificate in the explicit integration (item 6)",)

    def refusal(self, arm: PlanarArm, options: MotionOptions) -> str | None:
        from fttools.engine.chain import MAX_JOINTS

        if PLANAR_CHAIN not in arm.capabilities:
            return f"a spatial arm, {arm!r} (it runs planar chains; 'numpy' runs any arm)"
        if arm.n > MAX_JOINTS:
            return f"an arm of {arm.n} joints (it runs at most {MAX_JOINTS})"
        if options.record:
            return "record=True (recording the paths)"
        return None

    def run(self, problem: MotionProblem) -> EngineRun:
        # numba: imported (and its kernels loaded) on first use
        from fttools.engine import chain_kernel

        arm, law, opts = problem.arm, problem.law, problem.options
        field = problem.field
        run = EngineRun.start(problem)
        max_speed = np.inf if law.max_speed is None else law.max_speed
        scale = arm.task_scale
        (run.q_final[:], run.status[:], run.steps[:], run.time[:], run.period[:],
         run.certified[:], run.arrival[:], run.error[:]) = chain_kernel.chain_failed_motions(
            arm.links, field.cholesky, scale, problem.q0, problem.xd, problem.locked,
            gain=law.gain, max_speed=max_speed,
            rtol=opts.rtol, atol=opts.atol, xtol=opts.xtol, rest_tol=opts.rest_tol,
            max_steps=opts.max_steps, rcond=opts.rcond, field_rcond=opts.field_rcond,
            rest=_KERNEL_REST, cycle=_KERNEL_CYCLE, codes=_KERNEL_CODES,
            arrival_tol=opts.arrival_tol,
        )  # fmt: skip

        L = np.eye(arm.n) if field.cholesky is None else field.cholesky
        rest, codes = np.array(_KERNEL_REST), np.array(_KERNEL_CODES)
        xds, locks = problem.xd, problem.locked
        _continue_in_kernel(
            problem,
            run,
            lambda q, i: chain_kernel.chain_rhs(
                arm.links, L, scale, q, xds[i], locks[i], opts.field_rcond, law.gain, max_speed
            ),
            lambda q, i: chain_kernel.chain_check(
                arm.links,
                L,
                scale,
                q,
                xds[i],
                locks[i],
                opts.rcond,
                opts.xtol,
                opts.rest_tol,
                rest,
                codes,
            ),
        )
        return run
