"""The numpy engine of the failed-arm motions: batched, for every arm (paper §II eqs. 3, 5–7, §IV).

All rows at once with the batched adaptive Dormand–Prince 5(4) method of
:func:`fttools.engine.ode.integrate` (one step size per row), the stop test of
the contract (:mod:`fttools.theory.engines`) in numpy after every accepted step,
the attraction certificate (:func:`fttools.model.certificate.attraction_certificate`,
one locked joint of the 3R arm) and the implicit continuation
(:func:`fttools.theory.engine_base.continue_stiff_rows`), whose stop test certifies
too, and the recurrence test (:class:`fttools.theory.recurrence.RecurrenceTest`,
the compiled kernel's algorithm over the rows still running) in the explicit
integration. It alone can record the paths (``record=True``; then no
continuation). It meets the whole contract.
"""

from __future__ import annotations

import numpy as np

from fttools.engine import ode
from fttools.theory.engine_base import (
    CERTIFIED,
    ArrivalWatch,
    CertificateTries,
    EngineRun,
    MotionEngine,
    MotionProblem,
    continue_stiff_rows,
    rest_point,
)
from fttools.theory.outcomes import Outcome
from fttools.theory.recurrence import RecurrenceTest

__all__ = ["NumpyEngine"]


class NumpyEngine(MotionEngine):
    """Batched numpy integration and stop test, for any arm; it alone records paths.

    Meets every item of the contract: a motion that never rests is found
    CYCLING by the recurrence test (item 7) during the explicit integration.
    """

    name = "numpy"
    lacks = ()

    def run(self, problem: MotionProblem) -> EngineRun:
        arm, opts = problem.arm, problem.options
        xds, locks = problem.xd, problem.locked
        xtol, rest_tol, rcond = opts.xtol, opts.rest_tol, opts.rcond
        run = EngineRun.start(problem)
        watch = ArrivalWatch(problem, run)
        tries = CertificateTries(problem)
        recurrence = RecurrenceTest(problem.size, arm.n)
        clock = np.zeros(problem.size)  # the time of each row's last observed state

        def observe(tt, q, rows):
            clock[rows] = tt
            watch(tt, q, rows)

        def check(q, f, rows, recurrent=True):
            h, error, ratio = problem.unit_gain_field(q, rows)
            # ‖S e‖: the length every arrival test measures (PlanarArm.task_distance).
            distance = np.linalg.norm(arm.task_scale * error, axis=-1)
            code = np.full(rows.size, ode.CONTINUE, dtype=np.int64)
            code = np.where(distance <= xtol, Outcome.CORRECT, code)
            code = np.where(ratio < rcond, Outcome.SINGULAR, code)
            q_out = q
            near_rest = (code == ode.CONTINUE) & (np.linalg.norm(h, axis=-1) <= rest_tol)
            if np.any(near_rest):
                idx = np.flatnonzero(near_rest)
                sub_rows = rows[idx]
                q_star, ok = rest_point(
                    lambda qq: problem.unit_gain_field(qq, sub_rows)[0],
                    q[idx],
                    locks[sub_rows],
                    rest_tol,
                )
                at_target = arm.task_distance(xds[sub_rows], q_star) <= xtol
                code[idx] = np.where(
                    ok, np.where(at_target, Outcome.CORRECT, Outcome.ERRONEOUS), code[idx]
                )
                q_out = q.copy()
                q_out[idx] = q_star
            code, q_out = tries(q, rows, code, distance, q_out)
            if recurrent:  # the explicit integration's steps (as the compiled kernel's)
                cycling = recurrence.step(clock[rows], q, f, rows, code == ode.CONTINUE)
                if np.any(cycling):  # reported where integrated (not a Newton try)
                    code[cycling] = Outcome.CYCLING
                    q_out = q_out.copy() if q_out is q else q_out
                    q_out[cycling] = q[cycling]
            return code, q_out

        sol = ode.integrate(
            problem.rhs,
            problem.q0,
            check,
            rtol=opts.rtol,
            atol=opts.atol,
            max_steps=opts.max_steps,
            max_steps_status=int(Outcome.NOT_CONVERGED),
            record=opts.record,
            observe=observe,
        )
        run.q_final[:], run.status[:], run.time[:], run.steps[:] = (
            sol.y, sol.status, sol.t, sol.steps,
        )  # fmt: skip
        run.certified[:] = sol.status == CERTIFIED
        run.status[run.certified] = Outcome.CORRECT
        cycled = sol.status == Outcome.CYCLING
        run.period[cycled] = recurrence.period[cycled]
        if opts.record:
            run.paths = list(sol.paths)

        continue_stiff_rows(
            problem,
            run,
            watch,
            problem.rhs,
            lambda q, f, k: check(q, f, k, recurrent=False),
            on_restart=tries.restart,
        )
        return run
