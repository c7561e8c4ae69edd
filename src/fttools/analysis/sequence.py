r"""Tasks that are sequences of point-to-point moves: the paper's general task class (§V).

The paper states its scope as "a general class of tasks characterized by
sequences of point-to-point moves". A *task* here is a path
:math:`\mathbf{x}_0 \to \mathbf{x}_1 \to \dots \to \mathbf{x}_k`, each move
executed by the paper's controller (eqs. 5–7): the healthy arm starts in a
configuration of :math:`\mathbf{x}_0`, moves along the straight task-space line
to :math:`\mathbf{x}_1`, from where it arrived there on to :math:`\mathbf{x}_2`,
and so on. A joint may lock, undetected, at any point of any move; the task is
*completed* if the failed arm then reaches every remaining position in turn.

The guarantees, for a lock of joint :math:`i` at the angle :math:`\theta` during
move :math:`j` (the move toward :math:`\mathbf{x}_j`):

* **reachability** — :math:`\theta` lies in joint :math:`i`'s reachable range
  of :math:`B_{\mathbf{x}_m}` for every remaining target,
  :math:`m = j, \dots, k` (§III; each target's own box);
* **convergence** — reachability, and for every remaining target either
  :math:`\theta` lies outside joint :math:`i`'s sink range of
  :math:`\mathbf{x}_m` (then the failed arm converges to :math:`\mathbf{x}_m`
  from wherever it starts, §IV-C), or a brute-force simulation of the
  remaining moves — from the lock to :math:`\mathbf{x}_j`, then from where the
  failed arm came to rest there to :math:`\mathbf{x}_{j+1}`, … — reaches
  every one of them (as §V does for one move).

The measures follow §V with the whole task as the trajectory: for each initial
configuration of :math:`\mathbf{x}_0`, the guaranteed fraction of the task's
length (each move weighted by its share of the task's length; the points of a
move by :func:`~fttools.analysis.measures.trajectory_weights`)

.. math::

    f_R = \sum_{j=1}^{k} \frac{L_j}{L} \sum_p w_{jp}\, r_{jp}, \qquad
    f_F = \sum_{j=1}^{k} \frac{L_j}{L} \sum_p w_{jp}\, c_{jp},

with :math:`r_{jp}, c_{jp}` the reachability and convergence guarantees at
point :math:`p` of move :math:`j` and :math:`L_j` the move's length (task-space
or joint-space, ``settings.length``). Then :math:`R_{100}` is the percentage
of initial configurations with :math:`f_R = 1`, :math:`R_{avg}` the mean of
:math:`f_R` and :math:`R_{sens}` its spread (largest minus smallest), and
:math:`F_{100}, F_{avg}, F_{sens}` the same for :math:`f_F`, relative to the
reachable portion or to the whole task (``settings.convergence_base``), as in
§V (:func:`~fttools.analysis.measures.measures_from_fractions`). A task of one move gives
exactly the measures of the sweep (:func:`fttools.analysis.sweep.sweep`) at
:math:`\mathbf{x}_0` for :math:`\mathbf{x}_d = \mathbf{x}_1` (a test shows it).

``truth=True`` simulates every reachable lock through the remaining moves, not
only where a sink range asks for it: the truth :math:`T` of the task next to
its guarantee, as :mod:`fttools.analysis.truth` does for one move.
"""

from __future__ import annotations

import time

import numpy as np

from fttools.analysis.measures import MEASURES, case_measures, joint_labels, trajectory_weights
from fttools.analysis.memory import check_sequence_memory
from fttools.analysis.procedure import PointFlags, point_guarantees
from fttools.analysis.sequence_result import MOVE_COUNTS, SequenceResult, sequence_parameters
from fttools.analysis.settings import SweepSettings, sweep_settings
from fttools.analysis.target import TargetAnalysis, analyse_target
from fttools.model.arm import ONE_REDUNDANCY, PLANAR_CHAIN, PlanarArm
from fttools.theory.healthy import healthy_motion
from fttools.theory.manifolds import CRITICAL_MARGIN
from fttools.theory.motion import simulate_motion
from fttools.theory.outcomes import Outcome
from fttools.theory.sampling import self_motion_samples_many
from fttools.util import store
from fttools.util.circle import to_degrees
from fttools.util.deprecation import deprecated_alias
from fttools.util.validation import as_angles, as_float_array

__all__ = ["analyse_sequence", "task_path"]

#: Consecutive positions closer than this fraction of the reach are the same: a move
#: needs two different positions.
SAME_POSITION_TOL = 1e-9


def task_path(arm: PlanarArm, path) -> np.ndarray:
    """The positions of a task as an array ``(k + 1, m)``, or ``ValueError`` naming the problem.

    At least two positions (for the pose task poses ``(x, y, φ)``, ``φ`` in radians),
    each reachable and — a position — away from the base (where the sink analysis of
    the 3R arm is not defined), no two consecutive ones equal (a pose's orientation
    compared the short way round).

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.analysis.sequence import task_path
    >>> task_path(PlanarArm(), [[1.5, 1.5], [0.5, -1.0]]).shape
    (2, 2)
    >>> task_path(PlanarArm(), [[1.5, 1.5], [1.5, 1.5]])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: positions x_0 and x_1 of the path are the same, [1.5, 1.5]: a move needs two ...
    """
    path = as_float_array(path, "path")
    if path.ndim != 2 or path.shape[-1] != arm.m:
        what = "positions (x, y)" if arm.m == 2 else "poses (x, y, phi)"
        raise ValueError(f"a path is a sequence of {what}, got shape {path.shape}")
    if len(path) < 2:
        raise ValueError(f"a task needs at least two positions, got {len(path)}")
    for m, x in enumerate(path):
        arm.check_reachable(x, f"x_{m}")
        if arm.m == 2 and np.linalg.norm(x) < CRITICAL_MARGIN * arm.reach:
            raise ValueError(
                f"x_{m} = {x.tolist()} is at the base of the arm, where the stationary manifolds "
                "are degenerate; choose positions away from the base"
            )
    for m in range(1, len(path)):
        if (
            np.linalg.norm(arm.task_difference(path[m], path[m - 1]))
            <= SAME_POSITION_TOL * arm.reach
        ):
            raise ValueError(
                f"positions x_{m - 1} and x_{m} of the path are the same, {path[m].tolist()}: "
                "a move needs two different positions"
            )
    return path


def _chains(arm, path, q_lock, joint, first_move, law):
    """Simulate locks through their remaining moves: where the arm reaches every target.

    Row ``r`` locks joint ``joint[r]`` (index from 0) at ``q_lock[r]`` during move
    ``first_move[r]`` (from 1); each move starts where the failed arm came to rest
    at the previous target. Returns ``ok`` and, for the rows that missed a target,
    the move that failed (0 for none), the configuration it started from, its
    :class:`~fttools.theory.outcomes.Outcome` and where it stopped.
    """
    n = len(q_lock)
    ok = np.ones(n, dtype=bool)
    q = q_lock.copy()
    failed_move = np.zeros(n, dtype=np.int64)
    start = np.full_like(q, np.nan)
    outcome = np.full(n, -1, dtype=np.int64)
    end = np.full_like(q, np.nan)
    locked = np.zeros((n, arm.n), dtype=bool)
    locked[np.arange(n), joint] = True
    for m in range(1, len(path)):
        rows = np.flatnonzero(ok & (first_move <= m))
        if rows.size == 0:
            continue
        res = simulate_motion(
            arm, q[rows], path[m], failed=locked[rows], law=law, unreachable="stop", certify=True
        )
        reached = res.outcome == Outcome.CORRECT
        missed = rows[~reached]
        ok[missed] = False
        failed_move[missed] = m
        start[missed] = q[missed]
        outcome[missed] = res.outcome[~reached]
        end[missed] = res.q_final[~reached]
        q[rows[reached]] = res.q_final[reached]
    return ok, failed_move, start, outcome, end


def analyse_sequence(
    arm: PlanarArm,
    path,
    *,
    q0=None,
    settings: SweepSettings | None = None,
    targets: list[TargetAnalysis] | None = None,
    truth: bool = False,
    **options,
) -> SequenceResult:
    """The guarantees of a task ``x_0 → x_1 → … → x_k`` and its six measures.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy (the planar 3R arm with the position
        task, the 4R arm with the pose task).
    path : array_like, shape (k + 1, m)
        The positions (or poses, ``φ`` in radians), ``k ≥ 1`` moves (:func:`task_path`
        checks them).
    q0 : array_like, shape (n,), optional
        One start configuration at ``x_0`` (radians); default: every
        configuration of ``x_0`` (``settings.configs`` per self-motion manifold).
    settings : SweepSettings, optional
        Discretisation and readings, as for the sweep (``**options`` its fields).
    targets : list of TargetAnalysis, optional
        The analyses of ``x_1 … x_k``, if computed already.
    truth : bool, optional
        Also simulate every reachable lock through the remaining moves (the
        task's truth ``T``; default False).

    Returns
    -------
    SequenceResult

    Raises
    ------
    MemoryLimitError
        A ``ValueError``: the configurations and points would need more than
        their share of this machine's memory
        (:func:`~fttools.analysis.memory.check_sequence_memory`, checked before
        the start configurations are sampled, and before the locks are simulated).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.analysis.sequence import analyse_sequence
    >>> arm = PlanarArm()
    >>> task = analyse_sequence(arm, [[1.5, 1.5], [-0.5, 1.8], [1.2, -0.6]], configs=4, n_points=11)
    >>> task.n_moves, task.moves["locks"].shape
    (2, (2, 3))
    >>> bool(task.measure("Favg", 3) <= 100.0)
    True
    """
    start = time.perf_counter()
    settings = sweep_settings(settings, options, caller=analyse_sequence, refused=("time_budget",))
    if settings.time_budget is not None:
        raise ValueError("analyse_sequence has no time budget yet: leave time_budget None")
    arm.require(ONE_REDUNDANCY, "the analysis of a sequence of moves (§V)")
    arm.require(PLANAR_CHAIN, "the analysis of a sequence of moves (§V)")
    path = task_path(arm, path)
    k, n, P = len(path) - 1, arm.n, settings.n_points
    if q0 is not None:
        q0 = as_angles(q0, "q0")
        if q0.shape != (n,):
            raise ValueError(f"q0 must be one configuration of {n} angles, got {q0.shape}")
        if arm.task_distance(path[0], q0) > 1e-9 * arm.reach:
            raise ValueError(
                f"q0 places the end effector at {np.round(arm.fkine(q0), 6).tolist()}, "
                f"not at x_0 = {path[0].tolist()}"
            )
    # Before anything is sampled: a discretisation too large for memory fails here, not
    # in numpy. The simulations are checked below, once the reachable locks are known
    # (counting every lock here would refuse a truth that fits). One sample per manifold
    # counts x_0's manifolds, so the estimate is not twice too large where x_0 has only one.
    configurations = (
        1
        if q0 is not None
        else len(self_motion_samples_many(arm, path[:1], 1)[0]) * settings.configs
    )
    check_sequence_memory(arm, k, settings, configurations=configurations)
    if q0 is not None:
        starts = q0[None]
    else:
        starts = self_motion_samples_many(
            arm, path[:1], settings.configs, phase=settings.sample_phase
        )[0]
    given = targets
    if targets is None:
        analysed = {}
        for x in path[1:]:
            key = tuple(x)
            if key not in analysed:
                analysed[key] = analyse_target(
                    arm, x, law=settings.law, zero_band=settings.zero_band
                )
        targets = [analysed[tuple(x)] for x in path[1:]]
    elif len(targets) != k:
        raise ValueError(f"{len(targets)} target analyses for {k} moves")
    for x, target in zip(path[1:], targets, strict=True):
        target.check_matches(arm, x, zero_band=settings.zero_band, law=settings.law)
    # Before the analyses computed here are filled in: those follow from the rest.
    parameters = sequence_parameters(arm, path, q0, settings, truth, given)

    # The healthy task: each move from where the previous one arrived.
    moves, valid = [], np.ones(len(starts), dtype=bool)
    q = starts
    for m in range(1, k + 1):
        nominal = healthy_motion(arm, q, path[m], n_points=P, law=settings.law)
        moves.append(nominal.q)
        valid &= ~nominal.singular
        q = nominal.q[:, -1, :]
    moves = [qm[valid] for qm in moves]
    C = int(valid.sum())

    # Per move: reachability of every remaining target, and whether a sink range asks
    # for a simulation.
    reach, need = [], []
    for j in range(1, k + 1):
        r = np.ones((C, P, n), dtype=bool)
        s = np.zeros((C, P, n), dtype=bool)
        for m in range(j, k + 1):
            rm, sm = point_guarantees(targets[m - 1], moves[j - 1], settings.reachability)
            r &= rm
            s |= sm
        reach.append(r)
        need.append(r & s)
    simulate = [r if truth else n for r, n in zip(reach, need, strict=True)]
    where = [np.nonzero(s) for s in simulate]
    # The locks to simulate are known now: they are simulated in one batch.
    check_sequence_memory(
        arm, k, settings, configurations=len(starts), simulated=sum(w[0].size for w in where)
    )
    q_lock = np.concatenate([moves[j][w[:2]] for j, w in enumerate(where)]).reshape(-1, n)
    point = np.concatenate([w[1] for w in where]).astype(np.int64)
    joint = np.concatenate([w[2] for w in where]).astype(np.int64)
    first = np.concatenate([np.full(w[0].size, j + 1) for j, w in enumerate(where)])
    ok, failed_move, failed_start, failed_outcome, failed_end = _chains(
        arm, path, q_lock, joint, first, settings.law
    )
    # With the truth: the locks the guarantee covers whose simulation missed a target.
    covered = ~np.concatenate([need[j][where[j]] for j in range(k)]).astype(bool)
    # As a user reads them: counted from 1, angles wrapped (SequenceResult.findings).
    findings = [
        {
            "move": int(first[r]),
            "joint": int(joint[r]) + 1,
            "point": int(point[r]) + 1,
            "q_deg": to_degrees(q_lock[r]).tolist(),
            "failed_move": int(failed_move[r]),
            "start_deg": to_degrees(failed_start[r]).tolist(),
            "outcome": Outcome(int(failed_outcome[r])).name.lower(),
            "q_final_deg": to_degrees(failed_end[r]).tolist(),
        }
        for r in np.flatnonzero(covered & ~ok)
    ]

    converge, actual = [], []
    offset = 0
    counts = {name: np.zeros((k, n), dtype=np.int64) for name in MOVE_COUNTS}
    if truth:
        counts["truth_failed"] = np.zeros((k, n), dtype=np.int64)
    for j in range(k):
        size = where[j][0].size
        chain = np.zeros((C, P, n), dtype=bool)
        chain[where[j]] = ok[offset : offset + size]
        offset += size
        converge.append(reach[j] & (~need[j] | chain))
        counts["locks"][j] = C * P
        counts["unreachable"][j] = (~reach[j]).sum(axis=(0, 1))
        counts["simulated"][j] = need[j].sum(axis=(0, 1))
        counts["failed"][j] = (need[j] & ~chain).sum(axis=(0, 1))
        if truth:
            actual.append(reach[j] & chain)
            counts["truth_failed"][j] = (reach[j] & ~chain).sum(axis=(0, 1))

    # The whole task as one trajectory: each move weighted by its share of the length.
    if settings.length == "task":
        lengths = np.linalg.norm(np.diff(path, axis=0), axis=-1)[None, :].repeat(C, axis=0)
    else:
        lengths = np.stack(
            [np.linalg.norm(np.diff(qm, axis=1), axis=-1).sum(axis=-1) for qm in moves], axis=-1
        )
    total = lengths.sum(axis=-1, keepdims=True)
    share = np.where(total > 0, lengths / np.where(total > 0, total, 1.0), 1.0 / k)
    weights = np.concatenate(
        [share[:, j : j + 1] * trajectory_weights(moves[j], settings.length) for j in range(k)],
        axis=-1,
    )
    flags = PointFlags(
        q=np.concatenate(moves, axis=1),
        owner=np.zeros(C, dtype=np.int64),
        n_samples=1,
        configurations=np.array([len(starts)]),
        reach=np.concatenate(reach, axis=1),
        check=np.concatenate(need, axis=1),
        converge=np.concatenate(converge, axis=1),
        outcome=np.zeros((C, k * P, n), dtype=np.int64),
    )
    cases = joint_labels(n)

    def per_case(table, names=MEASURES, rename=None):
        return {
            (rename or {}).get(name, name): {
                c: float(table[name][0, col]) for col, c in enumerate(cases)
            }
            for name in names
        }

    measures = per_case(case_measures(flags, flags.reach, flags.converge, settings, weights))
    truth_measures = None
    if truth:
        t = case_measures(flags, flags.reach, np.concatenate(actual, axis=1), settings, weights)
        truth_measures = per_case(t, ("F100", "Favg", "Fsens"),
                                  {"F100": "T100", "Favg": "Tavg", "Fsens": "Tsens"})  # fmt: skip

    breaks = np.zeros((k, P, n + 1))
    if C:
        for j in range(k):
            broken = ~converge[j]
            breaks[j, :, 0] = broken.any(axis=-1).mean(axis=0)
            breaks[j, :, 1:] = broken.mean(axis=0)
    return SequenceResult(
        arm=arm,
        path=path,
        settings=settings,
        q0=None if q0 is None else q0.copy(),
        measures=measures,
        truth=truth_measures,
        moves=counts,
        breaks=breaks,
        configurations=len(starts),
        valid=C,
        targets=tuple(targets),
        findings=findings,
        elapsed=time.perf_counter() - start,
        version=parameters["fttools"],
        key=store.parameters_key(parameters),
    )


#: The name of 0.1 (a noun for a computation), kept for one release.
sequence_analysis = deprecated_alias(analyse_sequence, "sequence_analysis")
