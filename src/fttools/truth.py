"""How conservative are the guarantees? The truth by brute force (beyond the paper).

The measures of §V are guarantees built from conditions on the locked
joint's angle: a lock of joint ``i`` leaves ``x_d`` *reachable* where ``qᵢ``
lies in the range of ``B_xd`` (a necessary condition for reaching ``x_d``),
and the failed arm *converges* to it where, in addition, ``qᵢ`` lies outside
every sink range (a sufficient condition, §IV-C); where it lies inside, the
procedure simulates. The truth asks no condition: at every sample point of
every nominal trajectory of every initial position, and for every joint, it
locks the joint there, simulates the failed arm to rest
(:func:`~fttools.motion.simulate_motion`, batched) and records whether it
reached ``x_d``.

Per point and joint there are four flags, and per sample four families of
measures built from them with the same definitions (:mod:`fttools.measures`):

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
simulated outcome: a **false claim** (the guarantee ``G`` holds but the
simulation misses ``x_d``) and a **false unreachable** (R says ``x_d`` is
unreachable but the simulation reaches it).

References
----------
Goel, Maciejewski & Balakrishnan, §IV-C (sink ranges) and §V (procedure).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import store
from .arm import PlanarArm
from .measures import MEASURES, joint_labels
from .motion import Outcome, simulate_motion
from .workspace import (
    PAPER_GRID_SIZE,
    SweepSettings,
    TargetAnalysis,
    WorkspaceGrid,
    _case_measures,
    _checked_inputs,
    _common_arrays,
    _common_fields,
    _common_meta,
    _joined,
    _joined_measures,
    _parameters,
    _per_sample,
    _procedure_flags,
    _run_chunks,
)

__all__ = [
    "COUNTS",
    "FALSE_CLAIM",
    "FALSE_UNREACHABLE",
    "FAMILIES",
    "TRUTH_MEASURES",
    "TruthResult",
    "evaluate_truth",
    "truth_sweep",
]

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
)
#: Kinds of finding.
FALSE_CLAIM, FALSE_UNREACHABLE = 0, 1
_COUNT_FIELDS = (*COUNTS, "configurations", "valid", "outcomes")
_RECORDS = ("x", "q", "joint", "point", "kind", "outcome", "q_final")


def _simulated_outcomes(arm, xd, flags, law) -> tuple[np.ndarray, np.ndarray]:
    """Outcome of a lock of every joint at every point (reusing the procedure's checks).

    Returns the outcomes (M, k, n) and the final configurations (M, k, n, n).
    Where the procedure had already simulated, the final configuration is not
    kept and stays the lock configuration: no finding can lie there (those
    points are neither guaranteed nor unreachable).
    """
    outcome = flags["outcome"].copy()
    q = flags["q"]
    q_final = np.repeat(q[..., None, :], arm.n, axis=-2)  # (M, k, n joints, n)
    for i in range(arm.n):
        where = np.nonzero(outcome[..., i] < 0)
        if where[0].size == 0:
            continue
        res = simulate_motion(arm, q[where], xd, failed=i + 1, law=law)
        outcome[where[0], where[1], i] = res.outcome
        q_final[where[0], where[1], i] = res.q_final
    return outcome, q_final


def evaluate_truth(
    arm: PlanarArm, xd, x, target: TargetAnalysis, settings: SweepSettings
) -> dict[str, np.ndarray]:
    """The guarantees and the truth for some initial positions, all in one batch.

    Parameters
    ----------
    arm : PlanarArm
    xd : array_like, shape (2,)
    x : array_like, shape (N, 2)
        Initial positions.
    target : TargetAnalysis
        From :func:`~fttools.workspace.analyse_target` for ``arm`` and ``xd``.
    settings : SweepSettings

    Returns
    -------
    dict of numpy.ndarray
        Each of :data:`TRUTH_MEASURES`, shape ``(N, n + 1)`` (any joint, joint
        1, …); ``"configurations"`` and ``"valid"``, shape ``(N,)``; each of
        :data:`COUNTS` (points per joint), shape ``(N, n)``; ``"outcomes"``,
        shape ``(N, n, 4)``, simulated :class:`~fttools.motion.Outcome`
        counts; ``"records_*"``: one row per finding.
    """
    flags = _procedure_flags(arm, xd, x, target, settings)
    outcome, q_final = _simulated_outcomes(arm, np.asarray(xd, float), flags, settings.law)
    reach, check = flags["reach"], flags["check"]
    guaranteed = reach & ~check
    success = outcome == Outcome.CORRECT
    out = {}
    for family, achieve in (("G", guaranteed), ("F", flags["converge"]), ("T", success)):
        m = _case_measures(flags, reach, achieve, settings)
        if family == "G":
            out.update({name: m[name] for name in MEASURES[:3]})
        out.update({family + name[1:]: m[name] for name in MEASURES[3:]})
    false_claim = guaranteed & ~success
    false_unreachable = ~reach & success
    n_samples = flags["n_samples"]
    out["configurations"] = flags["configurations"]
    out["valid"] = np.bincount(flags["owner"], minlength=n_samples)
    for name, mask in (
        ("points", np.ones_like(reach)),
        ("reachable", reach),
        ("guaranteed", guaranteed),
        ("succeeded", success),
        ("false_claims", false_claim),
        ("false_unreachable", false_unreachable),
    ):
        out[name] = _per_sample(flags, mask)
    out["outcomes"] = np.stack([_per_sample(flags, outcome == code) for code in Outcome], axis=-1)
    traj, point, joint = np.nonzero(false_claim | false_unreachable)
    x = np.asarray(x, dtype=np.float64).reshape(-1, 2)
    out["records_x"] = x[flags["owner"][traj]].reshape(-1, 2)
    out["records_q"] = flags["q"][traj, point].reshape(-1, arm.n)
    out["records_joint"] = joint + 1
    out["records_point"] = point
    out["records_kind"] = np.where(false_claim[traj, point, joint], FALSE_CLAIM, FALSE_UNREACHABLE)
    out["records_outcome"] = outcome[traj, point, joint]
    out["records_q_final"] = q_final[traj, point, joint].reshape(-1, arm.n)
    return out


@dataclass(frozen=True, eq=False)
class TruthResult:
    """Guarantees and brute-force truth over the workspace for one ``x_d``.

    Attributes
    ----------
    arm : PlanarArm
    xd : numpy.ndarray, shape (2,)
    grid : WorkspaceGrid
    settings : SweepSettings
    measures : dict
        ``measures[name][case]``, shape ``(N,)``, for ``name`` in
        :data:`TRUTH_MEASURES` and ``case`` in ``"any"``, ``"1"``, ….
    counts : dict
        Per-sample point counts (:data:`COUNTS`, shape ``(N, n)``),
        ``"configurations"`` and ``"valid"`` (shape ``(N,)``) and
        ``"outcomes"`` (shape ``(N, n, 4)``, by :class:`~fttools.motion.Outcome`).
    records : dict
        The findings, one row each: ``x`` (its initial position), ``q`` (the
        configuration at the lock), ``joint`` (from 1), ``point`` (index on the
        nominal trajectory, 0 at ``x``), ``kind`` (:data:`FALSE_CLAIM` or
        :data:`FALSE_UNREACHABLE`), ``outcome`` and ``q_final`` (where the
        failed arm stopped).
    target : dict
    key : str
    elapsed : float
        Wall time of the run that finished the computation, in seconds
        (chunks reused from an interrupted run are not counted).
    version : str
    parameters : dict
    """

    arm: PlanarArm
    xd: np.ndarray
    grid: WorkspaceGrid
    settings: SweepSettings
    measures: dict
    counts: dict
    records: dict
    target: dict
    key: str
    elapsed: float
    version: str
    parameters: dict = field(default_factory=dict, repr=False)

    @property
    def cases(self) -> tuple[str, ...]:
        """The failure cases: ``"any"``, then ``"1"`` … ``"n"``."""
        return joint_labels(self.arm.n)

    @property
    def simulations(self) -> int:
        """Failed-arm simulations behind the truth: one per point and joint."""
        return int(self.counts["points"].sum())

    def __len__(self) -> int:
        return len(self.grid)

    def measure(self, name: str, joint="any") -> np.ndarray:
        """One measure per sample for a failure of ``joint`` (from 1) or ``"any"`` joint.

        Parameters
        ----------
        name : str
            One of :data:`TRUTH_MEASURES`.
        joint : "any" or int

        Returns
        -------
        numpy.ndarray, shape (N,)
            In percent; NaN where undefined.
        """
        if name not in TRUTH_MEASURES:
            raise ValueError(f"unknown measure {name!r}; choose from {', '.join(TRUTH_MEASURES)}")
        case = str(joint)
        if case not in self.cases:
            raise ValueError(
                f"joint must be 'any' or a joint number 1..{self.arm.n}, got {joint!r}"
            )
        return self.measures[name][case]

    def image(self, name: str, joint="any") -> np.ndarray:
        """A measure as a ``size × size`` image over the grid (NaN off the samples)."""
        return self.grid.image(self.measure(name, joint))

    def findings(self, kind: int | None = None) -> list[dict]:
        """The findings as JSON-ready rows (joints from 1, angles in degrees).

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
                    "point": int(self.records["point"][k]),
                    "q_deg": np.degrees(self.records["q"][k]).tolist(),
                    "outcome": Outcome(int(self.records["outcome"][k])).name.lower(),
                    "q_final_deg": np.degrees(self.records["q_final"][k]).tolist(),
                }
            )
        return rows

    # ----------------------------------------------------------------- files
    def save(self, path) -> Path:
        """Save to a compressed ``.npz`` file (atomically), parameters and version inside."""
        path = Path(path)
        arrays = {
            **_common_arrays(self, TRUTH_MEASURES),
            **self.counts,
            **{f"records_{k}": v for k, v in self.records.items()},
        }
        meta = _common_meta(self, "fttools.truth")
        store.save_arrays(path, self.key, arrays, meta)
        return path

    @classmethod
    def load(cls, path) -> TruthResult:
        """Load a result saved by :meth:`save`; ``ValueError`` if the file is not one."""
        key, meta, arrays = store.read_arrays(Path(path))
        if meta.get("kind") != "fttools.truth":
            raise ValueError(f"{path} is not an fttools truth result")
        return _from_file(key, meta, arrays)


def _from_file(key, meta, arrays) -> TruthResult:
    return TruthResult(
        **_common_fields(key, meta, arrays, TRUTH_MEASURES),
        counts={k: arrays[k] for k in _COUNT_FIELDS},
        records={k: arrays[f"records_{k}"] for k in _RECORDS},
    )


def _build(arm, xd, grid, settings, parts, target, key, elapsed, parameters) -> TruthResult:
    from . import __version__

    return TruthResult(
        arm=arm,
        xd=np.array(xd),
        grid=grid,
        settings=settings,
        measures=_joined_measures(parts, TRUTH_MEASURES, arm.n, len(grid)),
        counts={k: _joined(parts, k, len(grid)) for k in _COUNT_FIELDS},
        records={
            k: np.concatenate([part[f"records_{k}"] for part in parts], axis=0) for k in _RECORDS
        },
        target=target.to_dict(),
        key=key,
        elapsed=elapsed,
        version=__version__,
        parameters=parameters,
    )


def truth_sweep(
    arm: PlanarArm,
    xd,
    *,
    grid: int | WorkspaceGrid = PAPER_GRID_SIZE,
    settings: SweepSettings | None = None,
    target: TargetAnalysis | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    executor=None,
    chunk_size: int = 32,
    cache: str | Path | None = None,
    progress: bool = False,
    **options,
) -> TruthResult:
    """The guarantees of §V and the brute-force truth at every initial position of a grid.

    Runs like :func:`~fttools.workspace.sweep` (same arguments, executors,
    cache and resume), but also simulates a lock of every joint at every
    sample point of every nominal trajectory: ``n × points`` simulations
    per configuration, so expect it to take roughly ``n × points`` times
    longer than the sweep where the sweep needs no brute force.

    Parameters
    ----------
    arm, xd, grid, settings, target, workers, scheduler, executor, cache, progress, **options
        As for :func:`~fttools.workspace.sweep`.
    chunk_size : int, optional
        Initial positions per task (default 32: a chunk is already tens of
        thousands of simulations).

    Returns
    -------
    TruthResult

    Raises
    ------
    ValueError
        As :func:`~fttools.workspace.sweep`.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.workspace import workspace_grid
    >>> arm = PlanarArm()
    >>> grid = workspace_grid(arm, 26).subset([100, 300])
    >>> truth = truth_sweep(arm, [1.5, 1.5], grid=grid, configs=3, points=5)
    >>> truth.simulations == int(truth.counts["valid"].sum()) * 5 * 3
    True
    >>> int(truth.counts["false_unreachable"].sum())
    0

    Already these few points hold a finding: a lock of joint 3 that the
    guarantee says converges runs the failed arm into a singularity.

    >>> [(f["kind"], f["joint"], f["outcome"]) for f in truth.findings()]
    [('false claim', 3, 'singular')]
    """
    settings, xd, grid = _checked_inputs(
        arm, xd, grid, settings, options, target, workers, scheduler, executor, chunk_size
    )
    parameters = {**_parameters(arm, xd, grid, settings, target), "analysis": "truth"}
    return _run_chunks(
        evaluate_truth,
        arm,
        xd,
        grid,
        settings,
        target,
        parameters,
        prefix="truth",
        load=_from_file,
        build=_build,
        workers=workers,
        scheduler=scheduler,
        executor=executor,
        chunk_size=chunk_size,
        cache=cache,
        progress=progress,
    )
