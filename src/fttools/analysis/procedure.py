"""The procedure of §V at the points of the nominal trajectories, and the six measures per case.

For some initial positions (:func:`procedure_flags`):

1. their self-motion manifolds, discretised into configurations
   (:func:`~fttools.theory.sampling.self_motion_samples_many`);
2. from each, the nominal trajectory of the healthy arm to ``x_d``
   (:func:`~fttools.theory.healthy.healthy_motion`), sampled evenly along the
   task-space line;
3. at every sample point and for every joint, the *reachability guarantee*:
   a lock there leaves ``x_d`` reachable (:func:`point_guarantees`: the
   joint's angle lies in the range of ``B_xd``);
4. where the joint's angle also lies in its sink range, the brute-force check
   of §V: the failed arm is simulated to rest from that point
   (:func:`~fttools.theory.motion.simulate_motion`, batched over all such points)
   and the point keeps its *convergence guarantee* only if it reaches
   ``x_d``; elsewhere reachability implies convergence (§IV-C).

The result is a :class:`PointFlags`: per point and joint, typed arrays of what
holds there. :func:`case_measures` turns any pair of point flags (one for R,
one for F) into the six measures of :mod:`fttools.analysis.measures` per failure case
(an arbitrary joint, then each joint). :class:`SweepSettings` holds the
discretisation and the readings of the paper's definitions.

References
----------
Goel, Maciejewski & Balakrishnan, §V (procedure, pseudocode, measures).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from fttools.analysis.measures import (
    CONVERGENCE_BASES,
    LENGTHS,
    configuration_fractions,
    measures_from_fractions,
    trajectory_weights,
)
from fttools.analysis.target import TargetAnalysis
from fttools.model.arm import PlanarArm
from fttools.model.law import ControlLaw, as_control_law
from fttools.theory.healthy import healthy_motion
from fttools.theory.motion import simulate_motion
from fttools.theory.outcomes import Outcome
from fttools.theory.sampling import self_motion_samples_many
from fttools.theory.sinks import DEFAULT_ZERO_BAND
from fttools.theory.timing import PREDICTION_RANGE, predicted_time_to_converge
from fttools.util.circle import wrap
from fttools.util.validation import as_choice, as_float_array, as_int, as_real, as_unit_fraction

__all__ = [
    "NOT_SIMULATED",
    "RANGE_TOL",
    "REACHABILITY_TESTS",
    "PointFlags",
    "SweepSettings",
    "case_measures",
    "point_guarantees",
    "procedure_flags",
    "sample_measures",
    "trajectory_flags",
]

#: The two readings of the reachability guarantee (see :class:`SweepSettings`).
REACHABILITY_TESTS = ("joint", "box")
#: Angles within this distance (radians) of a range count as inside: the
#: nominal trajectory ends on x_d's own manifold, at its box's edge when a
#: joint ends at an extreme, and round-off must not push it out.
RANGE_TOL = 1e-9
#: The outcome code of a point that was not simulated.
NOT_SIMULATED = -1


@dataclass(frozen=True, eq=False)
class SweepSettings:
    """The discretisation and the interpretations of a sweep (see :mod:`fttools.analysis.measures`).

    Attributes
    ----------
    configs : int
        Configurations per self-motion manifold of an initial position (default
        48: doubling it changes no measure by one percentage point on average over
        the paper's workspace; Chapter 5 measures it).
    points : int
        Sample points per nominal trajectory (default 51).
    reachability : {"joint", "box"}
        ``"joint"`` (default): a lock of joint ``i`` is guaranteed to leave
        ``x_d`` reachable where ``qᵢ`` lies in the range of ``B_xd`` for joint
        ``i`` — the exact condition. ``"box"``: the paper's pseudocode read
        literally — only on ``T_in``, the portion of the trajectory inside
        ``B_xd`` in all joints, for every joint. For a target with one
        self-motion manifold both give the same arbitrary-joint measures.
    length : {"task", "joint"}
        How the percentage length of a trajectory is measured.
    convergence_base : {"reachable", "trajectory"}
        What the F measures are a percentage of: the reachable portion of the
        trajectory (default) or the whole trajectory (then ``F ≤ R``).
    empty_value : float
        Measures of a sample without a valid configuration (default NaN).
    zero_band : float
        Zero band of the sink test (§IV-C).
    law : ControlLaw
        Gain, speed limit and weight. The guarantees do not depend on the
        gain or the speed limit (unless ``time_budget`` is set); the weight
        changes the paths.
    time_budget : float or None
        ``None`` (default): the paper's eventual convergence. A time ``T`` in
        seconds (times scale as ``1/K_e``, so with a budget the gain and the
        speed limit change the F measures): a lock counts as converging only if
        the failed arm comes within ``1e-8 × reach`` of ``x_d`` within ``T`` —
        decided by the predicted time where it is clear (:mod:`fttools.theory.timing`;
        a lock whose move starts under the speed cap is always simulated),
        else by simulation (the ``time_checks`` count).
    """

    configs: int = 48
    points: int = 51
    reachability: str = "joint"
    length: str = "task"
    convergence_base: str = "reachable"
    empty_value: float = float("nan")
    zero_band: float = DEFAULT_ZERO_BAND
    law: ControlLaw = field(default_factory=ControlLaw)
    time_budget: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "configs", as_int(self.configs, "configs", minimum=1))
        object.__setattr__(self, "points", as_int(self.points, "points", minimum=2))
        for name, allowed in (
            ("reachability", REACHABILITY_TESTS),
            ("length", LENGTHS),
            ("convergence_base", CONVERGENCE_BASES),
        ):
            as_choice(getattr(self, name), name, allowed)
        try:
            empty = as_real(self.empty_value, "empty_value")
        except ValueError:
            raise ValueError(
                f"empty_value must be a number or NaN, got {self.empty_value!r}"
            ) from None
        object.__setattr__(self, "empty_value", empty)
        band = as_unit_fraction(self.zero_band, "zero_band")
        object.__setattr__(self, "zero_band", band)
        object.__setattr__(self, "law", as_control_law(self.law))
        if self.time_budget is not None:
            budget = as_real(self.time_budget, "time_budget")
            if not budget > 0:
                raise ValueError(f"time_budget must be a positive time, got {self.time_budget!r}")
            object.__setattr__(self, "time_budget", budget)

    def __eq__(self, other) -> bool:
        # NaN (the default empty value) must equal itself for settings to compare by value.
        if not isinstance(other, SweepSettings):
            return NotImplemented
        return self.to_dict() == other.to_dict() and self.law == other.law

    def __hash__(self) -> int:
        return hash(json.dumps(self.to_dict(), sort_keys=True))

    def to_dict(self) -> dict:
        return {
            "configs": self.configs,
            "points": self.points,
            "reachability": self.reachability,
            "length": self.length,
            "convergence_base": self.convergence_base,
            "empty_value": None if np.isnan(self.empty_value) else self.empty_value,
            "zero_band": self.zero_band,
            "law": self.law.to_dict(),
            "time_budget": self.time_budget,
        }

    @classmethod
    def from_dict(cls, data: dict) -> SweepSettings:
        """The settings of :meth:`to_dict` (``None`` as the empty value is NaN)."""
        data = dict(data)
        law = ControlLaw.from_dict(data.pop("law"))
        empty = data.pop("empty_value")
        return cls(**data, law=law, empty_value=float("nan") if empty is None else empty)


def point_guarantees(target: TargetAnalysis, q, reachability: str = "joint"):
    """Per point and joint: is ``x_d`` reachable after a lock there, and must it be simulated?

    Steps 3–4 of §V for configurations ``q`` of shape ``(..., n)``: a lock of
    joint ``i`` at ``q`` is *guaranteed reachable* where ``qᵢ`` lies in the
    range of ``B_xd`` for joint ``i`` (``reachability="joint"``), or where ``q``
    lies in ``B_xd`` in every joint (``"box"``, the pseudocode read literally);
    it *needs the brute-force check* where it is reachable and ``qᵢ`` also lies
    in joint ``i``'s sink range. Elsewhere reachability implies convergence
    (§IV-C). Angles within :data:`RANGE_TOL` of a range count as inside.

    Parameters
    ----------
    target : TargetAnalysis
    q : array_like, shape (..., n)
    reachability : {"joint", "box"}, optional

    Returns
    -------
    reach, check : numpy.ndarray of bool, shape (..., n)
        Column ``i − 1`` is joint ``i``.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.analysis.procedure import point_guarantees
    >>> from fttools.analysis.target import analyse_target
    >>> target = analyse_target(PlanarArm(paper.LINKS), paper.XD)
    >>> reach, check = point_guarantees(target, np.radians([[0.0, 90.0, 0.0], [150.0, 0.0, 0.0]]))
    >>> reach.tolist(), bool(check.any())
    ([[True, True, True], [False, True, True]], False)
    """
    as_choice(reachability, "reachability", REACHABILITY_TESTS)
    n = target.arm.n
    q = as_float_array(q, "q")
    if reachability == "box":
        inside = target.boxes.contains(q, RANGE_TOL)
        reach = np.repeat(inside[..., None], n, axis=-1)
    else:
        reach = np.empty(q.shape, dtype=bool)
    check = np.empty(q.shape, dtype=bool)
    for i in range(n):
        angle = wrap(q[..., i])  # once for both ranges of the joint
        if reachability != "box":
            reach[..., i] = target.reachable[i].contains(angle, RANGE_TOL, wrapped=True)
        check[..., i] = reach[..., i] & target.sink_ranges[i].contains(
            angle, RANGE_TOL, wrapped=True
        )
    return reach, check


def _brute_force(arm, q, xd, joint_index, law, timed=False):
    """Where the arm with ``joint_index`` locked at ``q`` rests at ``x_d`` (one per row).

    Returns ``(reached, outcome, time to converge)``. ``timed``: integrate every
    motion to the end, for its time (else a certified motion is not followed further).
    """
    if len(q) == 0:
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int64), np.zeros(0)
    locked = np.zeros(q.shape, dtype=bool)
    locked[np.arange(len(q)), joint_index] = True
    # Only "reaches x_d or not" counts here: an unreachable x_d is decided unsimulated,
    # and a motion provably inside the region of attraction of x_d is not followed further.
    result = simulate_motion(
        arm, q, xd, failed=locked, law=law, unreachable="stop", certify=not timed
    )
    return result.outcome == Outcome.CORRECT, result.outcome, result.time_to_converge


@dataclass(frozen=True, eq=False)
class PointFlags:
    """Steps 1–4 of §V for some initial positions: what holds at every point and joint.

    Attributes
    ----------
    q : numpy.ndarray, shape (M, k, n)
        The singularity-free nominal trajectories (``k`` points each).
    owner : numpy.ndarray of int, shape (M,)
        The initial position (index into the ``N`` given) each trajectory starts from.
    n_samples : int
        ``N``, the initial positions.
    configurations : numpy.ndarray of int, shape (N,)
        Configurations per initial position (singular trajectories included).
    reach, check, converge : numpy.ndarray of bool, shape (M, k, n)
        Per point and joint (column ``i − 1`` is joint ``i``): reachability
        guaranteed; in a sink range too, so simulated; the convergence
        guarantee after the brute-force check.
    outcome : numpy.ndarray of int, shape (M, k, n)
        The simulated :class:`~fttools.theory.outcomes.Outcome` where ``check``,
        :data:`NOT_SIMULATED` elsewhere.
    time : numpy.ndarray, shape (M, k, n), or None
        The simulated time to converge where a simulation reached ``x_d``
        (NaN elsewhere).
    time_check : numpy.ndarray of bool, shape (M, k, n), or None
        With a time budget: the points simulated because the predicted time did
        not decide (outside the sink ranges, where §V does not simulate).
    """

    q: np.ndarray
    owner: np.ndarray
    n_samples: int
    configurations: np.ndarray
    reach: np.ndarray
    check: np.ndarray
    converge: np.ndarray
    outcome: np.ndarray
    time: np.ndarray | None = None
    time_check: np.ndarray | None = None

    @property
    def valid(self) -> np.ndarray:
        """Singularity-free trajectories per initial position, shape ``(N,)``."""
        return np.bincount(self.owner, minlength=self.n_samples)

    def per_sample(self, mask) -> np.ndarray:
        """Count, per initial position and joint, the points where ``mask`` (M, k, n) holds."""
        n = mask.shape[-1]
        out = np.zeros((self.n_samples, n), dtype=np.int64)
        np.add.at(out, self.owner, mask.sum(axis=1))
        return out


def procedure_flags(arm: PlanarArm, xd, x, target: TargetAnalysis, settings) -> PointFlags:
    """Steps 1–4 of §V for initial positions ``x`` (N, 2), all in one batch.

    Parameters
    ----------
    arm : PlanarArm
    xd : array_like, shape (2,)
    x : array_like, shape (N, 2)
    target : TargetAnalysis
        From :func:`~fttools.analysis.target.analyse_target` for ``arm`` and ``xd``.
    settings : SweepSettings

    Returns
    -------
    PointFlags
    """
    xd = np.asarray(xd, dtype=np.float64)
    target.check_matches(arm, xd, zero_band=settings.zero_band, law=settings.law)
    x = as_float_array(x, "x").reshape(-1, 2)
    q0, owner = self_motion_samples_many(arm, x, settings.configs)
    return trajectory_flags(arm, q0, owner, np.broadcast_to(xd, x.shape), target, settings)


def trajectory_flags(arm: PlanarArm, q0, owner, xds, targets, settings) -> PointFlags:
    """Steps 2–4 of §V from given start configurations, each toward the target of its sample.

    The one procedure behind the sweep over initial positions for one ``x_d``
    (:func:`procedure_flags`) and the sweep over desired positions from one
    ``x_i`` (:mod:`fttools.analysis.initial`): a *sample* owns some start
    configurations and has one desired position and its analysis.

    Parameters
    ----------
    arm : PlanarArm
    q0 : array_like, shape (M, n)
        Start configurations.
    owner : array_like of int, shape (M,)
        The sample of each, in increasing order.
    xds : array_like, shape (N, 2)
        The desired position of each sample.
    targets : TargetAnalysis or sequence of TargetAnalysis
        The analysis of ``x_d`` for every sample (one for all, or one per sample,
        each matching its row of ``xds``).
    settings : SweepSettings

    Returns
    -------
    PointFlags
    """
    xds = as_float_array(xds, "xds").reshape(-1, 2)
    owner = np.asarray(owner, dtype=np.int64)
    if np.any(np.diff(owner) < 0):
        raise ValueError("owner must be in increasing order (the configurations sample by sample)")
    n = arm.n
    nominal = healthy_motion(arm, q0, xds[owner], n_points=settings.points, law=settings.law)
    valid = ~nominal.singular
    configurations = np.bincount(owner, minlength=len(xds))
    q, owner = nominal.q[valid], owner[valid]
    if isinstance(targets, TargetAnalysis):
        reach, check = point_guarantees(targets, q, settings.reachability)
    else:
        if len(targets) != len(xds):
            raise ValueError(f"{len(targets)} target analyses for {len(xds)} samples")
        reach = np.zeros(q.shape, dtype=bool)
        check = np.zeros(q.shape, dtype=bool)
        bounds = np.searchsorted(owner, np.arange(len(xds) + 1))
        for k, target in enumerate(targets):
            rows = slice(bounds[k], bounds[k + 1])
            if rows.start < rows.stop:
                reach[rows], check[rows] = point_guarantees(target, q[rows], settings.reachability)
    converge = reach.copy()
    outcome = np.full(reach.shape, NOT_SIMULATED, dtype=np.int64)
    time = np.full(reach.shape, np.nan)
    budget = settings.time_budget
    for i in range(n):
        where = np.nonzero(check[..., i])
        if where[0].size == 0:
            continue
        ok, codes, t = _brute_force(
            arm, q[where], xds[owner[where[0]]], i, settings.law, timed=budget is not None
        )
        converge[where[0], where[1], i] = ok
        outcome[where[0], where[1], i] = codes
        time[where[0], where[1], i] = t
    time_check = None
    if budget is not None:
        converge, time_check = _within_budget(arm, q, owner, xds, reach & ~check, converge,
                                              time, budget, settings.law)  # fmt: skip
    return PointFlags(
        q=q,
        owner=owner,
        n_samples=len(xds),
        configurations=configurations,
        reach=reach,
        check=check,
        converge=converge,
        outcome=outcome,
        time=time,
        time_check=time_check,
    )


def _within_budget(arm, q, owner, xds, eventual, converge, time, budget, law):
    """The convergence flags with a time budget, and the points it had to simulate.

    Simulated points count where their simulated time is within ``budget``; the
    points §IV-C guarantees (``eventual``) by the predicted time where it is clear
    (:data:`~fttools.theory.timing.PREDICTION_RANGE`), else by a simulation.
    """
    low_factor, high_factor = PREDICTION_RANGE
    within = converge & (time <= budget)  # the simulated points
    simulated = np.zeros(converge.shape, dtype=bool)
    for i in range(arm.n):
        where = np.nonzero(eventual[..., i])
        if where[0].size == 0:
            continue
        xd_rows = xds[owner[where[0]]]
        low, high = predicted_time_to_converge(arm, q[where], xd_rows, i + 1, law)
        sure = high * high_factor <= budget
        unsure = ~sure & ~(low * low_factor > budget)  # NaN (no prediction): unsure
        if law.max_speed is not None:
            # The capped part of a move is predicted far less well (the rate along it is
            # not the rate at the solution): a lock that starts capped is simulated.
            error = np.linalg.norm(xd_rows - arm.fkine(q[where]), axis=-1)
            capped = error > law.max_speed / law.gain
            sure &= ~capped
            unsure |= capped
        rows = np.flatnonzero(unsure)
        ok = sure.copy()
        if rows.size:
            reached, _, t = _brute_force(arm, q[where][rows], xd_rows[rows], i, law, timed=True)
            ok[rows] = reached & (t <= budget)
        within[where[0], where[1], i] = ok
        simulated[where[0][rows], where[1][rows], i] = True
    return within, simulated


def _with_any_joint(flags) -> np.ndarray:
    """``flags`` (M, k, n) with the arbitrary-joint case (all joints) in front: (M, k, n + 1)."""
    out = np.empty((*flags.shape[:-1], flags.shape[-1] + 1), dtype=bool)
    # Joint by joint: an AND over a short last axis is slow in numpy.
    every = out[..., 0]
    every[...] = flags[..., 0]
    for i in range(1, flags.shape[-1]):
        every &= flags[..., i]
    out[..., 1:] = flags
    return out


def case_measures(
    flags: PointFlags, reach, achieve, settings, weights=None
) -> dict[str, np.ndarray]:
    """The six measures per initial position with ``reach`` for R and ``achieve`` for F.

    Parameters
    ----------
    flags : PointFlags
        The trajectories and their owners.
    reach, achieve : numpy.ndarray of bool, shape (M, k, n)
        Point flags: where ``x_d`` counts as reachable, and as achieved (e.g.
        ``flags.reach`` and ``flags.converge`` for the measures of §V).
    settings : SweepSettings
    weights : numpy.ndarray, shape (M, k), optional
        The points' shares of their trajectory's length; default
        :func:`~fttools.analysis.measures.trajectory_weights` of ``flags.q`` with
        ``settings.length`` (a sequence of moves weighs each move by its share).

    Returns
    -------
    dict of numpy.ndarray
        Each of :data:`~fttools.analysis.measures.MEASURES`, shape ``(N, n + 1)``:
        columns an arbitrary joint, then joints 1 … n.
    """
    reach_cases, conv_cases = _with_any_joint(reach), _with_any_joint(achieve)
    w = trajectory_weights(flags.q, settings.length) if weights is None else weights
    r_frac, r_full = configuration_fractions(reach_cases, w)
    c_frac, c_full = configuration_fractions(conv_cases, w)
    return measures_from_fractions(
        flags.owner,
        flags.n_samples,
        r_frac,
        r_full,
        c_frac,
        c_full,
        convergence_base=settings.convergence_base,
        empty_value=settings.empty_value,
    )


def sample_measures(flags: PointFlags, settings) -> dict[str, np.ndarray]:
    """The six measures of §V per sample and case, and the sample's counts.

    Returns
    -------
    dict of numpy.ndarray
        ``"<measure>"`` of shape ``(N, n + 1)`` (columns: any joint, joint 1,
        …, joint n) for each of the six measures (:func:`case_measures` of the
        reachability and convergence guarantees); ``"configurations"`` and
        ``"valid"`` (configurations, and those whose nominal trajectory is free
        of singularities) of shape ``(N,)``; ``"brute_force"`` and
        ``"brute_force_failed"`` of shape ``(N, n)``: checks simulated per joint,
        and those that did not reach ``x_d`` (within the time budget, if any);
        ``"time_checks"``, shape ``(N, n)``: the simulations a time budget added.
    """
    out = case_measures(flags, flags.reach, flags.converge, settings)
    out["configurations"] = flags.configurations
    out["valid"] = flags.valid
    out["brute_force"] = flags.per_sample(flags.check)
    out["brute_force_failed"] = flags.per_sample(flags.check & ~flags.converge)
    checks = flags.time_check
    out["time_checks"] = flags.per_sample(np.zeros_like(flags.check) if checks is None else checks)
    return out
