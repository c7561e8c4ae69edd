"""How conservative are the guarantees? The truth by brute force (beyond the paper).

The measures of §V are guarantees built from conditions on the locked
joint's angle: a lock of joint ``i`` leaves ``x_d`` *reachable* where ``qᵢ``
lies in the range of ``B_xd`` (a necessary condition for reaching ``x_d``),
and the failed arm *converges* to it where, in addition, ``qᵢ`` lies outside
every sink range (a sufficient condition, §IV-C); where it lies inside, the
procedure simulates. The truth asks no condition: at every sample point of
every nominal trajectory of every initial position, and for every joint, it
locks the joint there, simulates the failed arm to rest
(:func:`~fttools.theory.motion.simulate_motion`, batched) and records whether it
reached ``x_d``.

Per point and joint there are four flags, and per sample four families of
measures built from them with the same definitions (:mod:`fttools.analysis.measures`):

========  ==============================================================
family    a point counts where
========  ==============================================================
``R``     ``x_d`` stays reachable (the sweep's R measures)
``G``     the guarantee alone: reachable and outside every sink range
``F``     the §V procedure: ``G``, or inside a sink range and simulated to ``x_d``
``T``     the truth: simulated to ``x_d``
========  ==============================================================

``G100, Gavg, Gsens`` and ``T100, Tavg, Tsens`` are computed like ``F100,
Favg, Fsens`` — with the same ``convergence_base`` — from their flags.
If the theory holds, ``G ≤ F = T ≤ R`` point by point. Two kinds of point
contradict it and are kept as *findings* with their configuration and
simulated outcome: a **false claim** (the procedure ``F`` says the failed arm
converges but the simulation misses ``x_d``) and a **false unreachable** (R
says ``x_d`` is unreachable but the simulation reaches it).

A false claim compares ``F`` with ``T``, like with like. Without a time budget
that is the guarantee ``G`` contradicted: where ``F`` goes beyond ``G`` it has
simulated, and the truth reuses that very simulation. With a time budget
(``settings.time_budget``) both ``F`` and ``T`` count a lock only if the arm
reaches ``x_d`` within it, so a false claim is a lock ``F`` counts as arriving
within the budget that in truth does not; a lock that arrives late, and that ``F``
did not count either, is no claim at all. The other way round, a lock ``T``
counts that ``F`` does not is *missed* (``counts["missed"]``). ``F`` simulates
every guaranteed lock under a budget
(:func:`~fttools.analysis.procedure.budget_decisions`), so a miss, like a false
claim, is a simulation that decided wrongly; without a budget there is none.
``G`` ignores the budget, and is not compared with a truth that has one.

References
----------
Goel, Maciejewski & Balakrishnan, §IV-C (sink ranges) and §V (procedure).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from fttools import paper
from fttools.analysis.chunked import RunOptions
from fttools.analysis.grid import WorkspaceGrid
from fttools.analysis.measures import MEASURES, case_measures
from fttools.analysis.procedure import NOT_SIMULATED, PointFlags, procedure_flags
from fttools.analysis.results import GridResult
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import analyse_positions
from fttools.analysis.target import TargetAnalysis
from fttools.model.arm import PlanarArm
from fttools.theory.motion import simulate_motion
from fttools.theory.outcomes import Outcome
from fttools.util.circle import to_degrees

__all__ = ["TruthResult", "evaluate_truth", "truth_sweep", "truth_work"]

#: Measure families: reachability, guarantee alone, §V procedure, truth.
FAMILIES = ("R", "G", "F", "T")
#: Every measure of a truth sweep: R100 … Rsens, G100 …, F100 …, T100 … Tsens.
TRUTH_MEASURES = tuple(
    f"{family}{suffix}" for family in FAMILIES for suffix in ("100", "avg", "sens")
)
#: Per-sample, per-joint point counts of a truth sweep.
COUNTS = (
    "points",
    "reachable",
    "guaranteed",
    "succeeded",
    "false_claims",
    "false_unreachable",
    "missed",
)
#: Initial positions per task of a truth sweep: a chunk is already tens of
#: thousands of simulations.
TRUTH_CHUNK_SIZE = 32
#: Kinds of finding.
FALSE_CLAIM, FALSE_UNREACHABLE = 0, 1


def truth_work(arm, settings) -> float:
    """The work of one initial position of a truth sweep, in nominal trajectories of the sweep.

    Its trajectories, and a lock of each of the ``n`` joints at each of their points
    simulated until the failed arm stops: measured, a lock costs about what a
    nominal trajectory does (1.2 times, configs 4, points 6, against the sweep's).
    For ``workers="auto"`` (:func:`fttools.analysis.chunked.choose_workers`).

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.analysis.settings import SweepSettings
    >>> from fttools.analysis.truth import truth_work
    >>> truth_work(PlanarArm(), SweepSettings(configs=4, n_points=6))
    76
    """
    return settings.configs * (1 + arm.n * settings.n_points)


def _simulated_outcomes(arm, xd, flags: PointFlags, law, timed=False, arrival_tol=None):
    """Outcome of a lock of every joint at every point (reusing the procedure's checks).

    ``arrival_tol`` is the radius of the time to converge (absolute), the same as
    the procedure's (``settings.arrival_tol × reach``): T and F time to one ball.

    Returns the outcomes (M, k, n), the final configurations (M, k, n, n) and the
    times to converge (M, k, n; NaN where the arm did not reach ``x_d``).
    Where the procedure had already simulated, the final configuration is not
    kept and stays the lock configuration: no finding can lie there (those
    points are neither guaranteed nor unreachable).
    """
    outcome = flags.outcome.copy()
    time = flags.time.copy() if flags.time is not None else np.full(outcome.shape, np.nan)
    q = flags.q
    q_final = np.repeat(q[..., None, :], arm.n, axis=-2)  # (M, k, n joints, n)
    for i in range(arm.n):
        where = np.nonzero(outcome[..., i] == NOT_SIMULATED)
        if where[0].size == 0:
            continue
        # With a time budget every motion is followed to the end, for its time.
        res = simulate_motion(
            arm, q[where], xd, failed=i + 1, law=law, unreachable="stop", certify=not timed,
            arrival_tol=arrival_tol,
        )  # fmt: skip
        outcome[where[0], where[1], i] = res.outcome
        q_final[where[0], where[1], i] = res.q_final
        time[where[0], where[1], i] = res.time_to_converge
    return outcome, q_final, time


def evaluate_truth(
    arm: PlanarArm, xd, x, target: TargetAnalysis, settings: SweepSettings, *, validate=True
) -> dict[str, np.ndarray]:
    """The guarantees and the truth for some initial positions, all in one batch.

    Takes the arguments of :func:`~fttools.analysis.sweep.evaluate_samples` (``x`` the
    initial positions, shape ``(N, 2)``; ``target`` the analysis of ``x_d``;
    ``validate=False`` for inputs checked already).

    Returns
    -------
    dict of numpy.ndarray
        Each of :data:`TRUTH_MEASURES`, shape ``(N, n + 1)`` (any joint, joint
        1, …); ``"configurations"`` and ``"valid"``, shape ``(N,)``; each of
        :data:`COUNTS` (points per joint), shape ``(N, n)``; ``"brute_force"``
        and ``"time_checks"`` (the procedure's simulations, as the sweep counts
        them), shape ``(N, n)``; ``"outcomes"``,
        shape ``(N, n, 4)``, simulated :class:`~fttools.theory.outcomes.Outcome`
        counts; ``"records_*"``: one row per finding.
    """
    flags = procedure_flags(arm, xd, x, target, settings, validate=validate)
    budget = settings.time_budget
    outcome, q_final, time = _simulated_outcomes(
        arm, np.asarray(xd, float), flags, settings.law, timed=budget is not None,
        arrival_tol=settings.arrival_tol * arm.reach,
    )  # fmt: skip
    reach, check = flags.reach, flags.check
    guaranteed = reach & ~check
    success = outcome == Outcome.CORRECT
    if budget is not None:
        # Beyond the paper's eventual convergence: reaching x_d counts within the budget.
        success &= time <= budget
    out = {}
    for family, achieve in (("G", guaranteed), ("F", flags.converge), ("T", success)):
        m = case_measures(flags, reach, achieve, settings)
        if family == "G":
            out.update({name: m[name] for name in MEASURES[:3]})
        out.update({family + name[1:]: m[name] for name in MEASURES[3:]})
    # F, not G: with a time budget G still claims eventual convergence, which a truth
    # within the budget cannot contradict; without one, F & ~T is G & ~T (module doc).
    false_claim = flags.converge & ~success
    false_unreachable = ~reach & success
    # T beyond F: never without a budget (F simulates wherever it goes beyond G and
    # claims the rest); with one, a budget decision that was wrong.
    missed = reach & success & ~flags.converge
    out["configurations"] = flags.configurations
    out["valid"] = flags.valid
    # The procedure's own simulations, counted as the sweep counts them: the same run
    # behind both, the same counts in both documents.
    out["brute_force"] = flags.per_sample(flags.check)
    checks = flags.time_check
    out["time_checks"] = flags.per_sample(np.zeros_like(flags.check) if checks is None else checks)
    for name, mask in (
        ("points", np.ones_like(reach)),
        ("reachable", reach),
        ("guaranteed", guaranteed),
        ("succeeded", success),
        ("false_claims", false_claim),
        ("false_unreachable", false_unreachable),
        ("missed", missed),
    ):
        out[name] = flags.per_sample(mask)
    out["outcomes"] = np.stack([flags.per_sample(outcome == code) for code in Outcome], axis=-1)
    traj, point, joint = np.nonzero(false_claim | false_unreachable)
    x = np.asarray(x, dtype=np.float64).reshape(-1, arm.m)
    out["records_x"] = x[flags.owner[traj]].reshape(-1, arm.m)
    out["records_q"] = flags.q[traj, point].reshape(-1, arm.n)
    out["records_joint"] = joint + 1
    out["records_point"] = point
    out["records_kind"] = np.where(false_claim[traj, point, joint], FALSE_CLAIM, FALSE_UNREACHABLE)
    out["records_outcome"] = outcome[traj, point, joint]
    out["records_q_final"] = q_final[traj, point, joint].reshape(-1, arm.n)
    return out


class TruthResult(GridResult):
    """Guarantees and brute-force truth over the workspace for one ``x_d``.

    A :class:`~fttools.analysis.results.GridResult` (``measure``, ``image``, ``means``,
    ``summary``, ``save``, ``load``) with the measures :data:`TRUTH_MEASURES`.

    Attributes
    ----------
    counts : dict
        Per-sample point counts (:data:`COUNTS`, shape ``(N, n)``),
        ``"configurations"`` and ``"valid"`` (shape ``(N,)``), the sweep's
        ``"brute_force"`` and ``"time_checks"`` (shape ``(N, n)``) and
        ``"outcomes"`` (shape ``(N, n, len(Outcome))``, by
        :class:`~fttools.theory.outcomes.Outcome`).
    records : dict
        The findings, one row each: ``x`` (its initial position), ``q`` (the
        configuration at the lock), ``joint`` (from 1), ``point`` (index on the
        nominal trajectory, 0 at ``x``; :meth:`findings` counts from 1), ``kind``
        (:data:`FALSE_CLAIM` or :data:`FALSE_UNREACHABLE`), ``outcome`` and ``q_final`` (where the
        failed arm stopped); in the files of ``make truth`` also
        ``reference_reaches``, the verdict of the reference's independent LSODA
        integration (:func:`fttools.reference.reference_reaches`).
        ``counts["outcomes"]`` has one column per :class:`~fttools.theory.outcomes.Outcome`.

    The other attributes are those of :class:`~fttools.analysis.results.GridResult`.
    """

    KIND = "fttools.truth"
    MEASURE_NAMES = TRUTH_MEASURES
    COUNT_NAMES = (*COUNTS, "configurations", "valid", "outcomes", "brute_force", "time_checks")
    #: A file saved before the truth kept the sweep's counts has no time checks: zeros, as
    #: for a sweep's file (exact without a time budget; with one, they were not counted).
    ADDED_COUNTS: ClassVar[dict[str, str]] = {"time_checks": "points", "missed": "points"}

    @classmethod
    def count_from(cls, arrays: dict, name: str) -> np.ndarray:
        """Count ``name`` of a file's arrays; the sweep's counts also from files without them."""
        if name == "brute_force" and name not in arrays:
            # The procedure simulates the reachable points inside a sink range: exactly
            # the reachable ones the guarantee alone leaves out.
            return arrays["reachable"] - arrays["guaranteed"]
        return super().count_from(arrays, name)

    @property
    def simulations(self) -> int:
        """Failed-arm simulations behind the truth: one per point and joint."""
        return int(self.counts["points"].sum())

    def findings(self, kind: int | None = None) -> list[dict]:
        """The findings as JSON-ready rows, as a user reads them.

        Joints and trajectory points count from 1 (point 1 is the trajectory's
        first, at ``x``); angles are degrees in ``(-180, 180]``. :attr:`records`
        keeps the indices from 0 and the angles continuous, in radians.

        Parameters
        ----------
        kind : int, optional
            :data:`FALSE_CLAIM` or :data:`FALSE_UNREACHABLE`; default both.

        Returns
        -------
        list of dict
        """
        rows = []
        for k in range(len(self.records["joint"])):
            if kind is not None and self.records["kind"][k] != kind:
                continue
            rows.append(
                {
                    "kind": "false claim"
                    if self.records["kind"][k] == FALSE_CLAIM
                    else "false unreachable",
                    "x": self.records["x"][k].tolist(),
                    "joint": int(self.records["joint"][k]),
                    "point": int(self.records["point"][k]) + 1,
                    "q_deg": to_degrees(self.records["q"][k]).tolist(),
                    "outcome": Outcome(int(self.records["outcome"][k])).name.lower(),
                    "q_final_deg": to_degrees(self.records["q_final"][k]).tolist(),
                }
            )
        return rows

    def to_dict(self) -> dict:
        """JSON-ready: the sweep's layout (every key of it), the point counts and the findings."""
        out = super().to_dict()
        out["counts"] = {k: np.asarray(v).tolist() for k, v in self.counts.items()}
        out["findings"] = self.findings()
        return out


def truth_sweep(
    arm: PlanarArm,
    xd,
    *,
    grid: int | WorkspaceGrid = paper.GRID_SIZE,
    settings: SweepSettings | None = None,
    target: TargetAnalysis | None = None,
    run: RunOptions | None = None,
    **options,
) -> TruthResult:
    """The guarantees of §V and the brute-force truth at every initial position of a grid.

    Runs like :func:`~fttools.analysis.sweep.sweep` (same arguments, executors,
    cache and resume: the grid driver), but also simulates a lock of every
    joint at every sample point of every nominal trajectory: ``n × points``
    simulations per configuration, so expect it to take roughly ``n × points``
    times longer than the sweep where the sweep needs no brute force.

    Parameters
    ----------
    arm, xd, grid, settings, target
        As for :func:`~fttools.analysis.sweep.sweep`.
    run : RunOptions, optional
        As for :func:`~fttools.analysis.sweep.sweep`, but chunks of
        :data:`TRUTH_CHUNK_SIZE` initial positions unless it gives a chunk size
        (a chunk is already tens of thousands of simulations).
    **options
        The fields of ``settings`` and of ``run`` as keywords, as for
        :func:`~fttools.analysis.sweep.sweep`.

    Returns
    -------
    TruthResult

    Raises
    ------
    ValueError
        As :func:`~fttools.analysis.sweep.sweep`.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.analysis.grid import workspace_grid
    >>> arm = PlanarArm()
    >>> grid = workspace_grid(arm, 26).subset([100, 300])
    >>> truth = truth_sweep(arm, paper.XD, grid=grid, configs=3, n_points=5)
    >>> truth.simulations == int(truth.counts["valid"].sum()) * 5 * 3
    True
    >>> int(truth.counts["false_unreachable"].sum())
    0

    Already these few points hold a finding: a lock of joint 3 that the
    guarantee says converges runs the failed arm into a singularity.

    >>> [(f["kind"], f["joint"], f["outcome"]) for f in truth.findings()]
    [('false claim', 3, 'singular')]
    """
    return analyse_positions(
        evaluate_truth,
        TruthResult,
        arm,
        xd,
        analysis="truth",
        default_chunk_size=TRUTH_CHUNK_SIZE,
        work_per_sample=truth_work,
        grid=grid,
        settings=settings,
        target=target,
        run=run,
        caller=truth_sweep,
        **options,
    )
