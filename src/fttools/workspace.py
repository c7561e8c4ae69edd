"""The workspace analysis of §V: every initial position, every configuration, every joint.

For a desired position ``x_d`` the procedure of §V needs, once, the union
``B_xd`` of the bounding boxes of its self-motion manifolds (§III) and, for
every joint, the range of angles at which its stationary manifolds carry
erroneous sinks (§IV-C) — :func:`analyse_target`. Then, for every initial
position ``x_i`` of a grid over the workspace (:func:`workspace_grid`):

1. its self-motion manifolds, discretised into configurations
   (:func:`~fttools.selfmotion.self_motion_samples`);
2. from each, the nominal trajectory of the healthy arm to ``x_d``
   (:func:`~fttools.motion.healthy_motion`), sampled evenly along the
   task-space line;
3. at every sample point and for every joint, the *reachability guarantee*:
   a lock there leaves ``x_d`` reachable (the joint's angle lies in the
   range of ``B_xd``);
4. where the joint's angle also lies in its sink range, the brute-force check
   of §V: the failed arm is simulated to rest from that point
   (:func:`~fttools.motion.simulate_motion`, batched over all such points)
   and the point keeps its *convergence guarantee* only if it reaches
   ``x_d``; elsewhere reachability implies convergence (§IV-C);
5. the six measures (:mod:`fttools.measures`) per sample and failure case.

Everything from step 1 on works on whole chunks of samples at once and runs
on any ``concurrent.futures`` executor — local processes or a Dask cluster.
Finished chunks and whole sweeps are saved and reused (:func:`sweep`).

The paper samples the workspace of the 3R unit arm "on an equally spaced
square grid, using 2032 samples". :func:`workspace_grid` builds ``size ×
size`` equally spaced points over the square ``[−reach, reach]²``, kept
where the arm can reach them. For the unit arm ``size = 52`` (spacing 6/51)
gives exactly 2032 samples, the paper's count — our reading of an unstated
grid, and the default.

References
----------
Goel, Maciejewski & Balakrishnan, §V (procedure, pseudocode, measures, Fig. 4).
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import sys
import time
from concurrent.futures import BrokenExecutor, Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import store
from .arm import PlanarArm
from .circle import AngleSet
from .law import as_control_law as _law
from .measures import (
    CONVERGENCE_BASES,
    LENGTHS,
    MEASURES,
    configuration_fractions,
    joint_labels,
    measures_from_fractions,
    trajectory_weights,
)
from .motion import ControlLaw, Outcome, healthy_motion, simulate_motion
from .selfmotion import (
    CRITICAL_MARGIN,
    ReachabilityBoxes,
    bounding_boxes,
    critical_radii,
    self_motion_samples_many,
)
from .sinks import DEFAULT_ZERO_BAND, sink_analysis
from .store import StaleResultWarning
from .validation import as_float_array

__all__ = [
    "PAPER_GRID_SIZE",
    "StaleResultWarning",
    "SweepResult",
    "SweepSettings",
    "TargetAnalysis",
    "WorkspaceGrid",
    "analyse_target",
    "evaluate_samples",
    "sweep",
    "workspace_grid",
]

#: Grid size that gives the paper's 2032 samples for the 3R unit arm.
PAPER_GRID_SIZE = 52
REACHABILITY_TESTS = ("joint", "box")
#: Angles within this distance (radians) of a range count as inside: the
#: nominal trajectory ends on x_d's own manifold, at its box's edge when a
#: joint ends at an extreme, and round-off must not push it out.
RANGE_TOL = 1e-9


# --------------------------------------------------------------------------- the grid
@dataclass(frozen=True, eq=False)
class WorkspaceGrid:
    """Initial positions on a square grid over the workspace.

    Attributes
    ----------
    x : numpy.ndarray, shape (N, 2)
        The samples (reachable, away from critical radii).
    index : numpy.ndarray of int, shape (N, 2)
        Row (along x₁) and column (along x₂) of each sample in the ``size × size`` grid.
    size : int
    spacing : float
    extent : float
        The grid covers ``[−extent, extent]²``.
    excluded : int
        Grid points inside the workspace dropped for lying within the critical
        margin of a singular radius (none for the paper's grid).
    """

    x: np.ndarray
    index: np.ndarray
    size: int
    spacing: float
    extent: float
    excluded: int

    def __len__(self) -> int:
        return len(self.x)

    def subset(self, which) -> WorkspaceGrid:
        """The same grid restricted to some samples (an index array or boolean mask)."""
        which = np.arange(len(self))[np.asarray(which)]
        return replace(self, x=self.x[which], index=self.index[which])

    def image(self, values) -> np.ndarray:
        """Values per sample laid out as a ``size × size`` image, NaN off the samples.

        Row ``r`` of the image is the grid's ``x₂`` coordinate and column ``c``
        its ``x₁`` (``imshow(..., origin="lower")`` ready).
        """
        values = np.asarray(values, dtype=np.float64)
        if values.shape[0] != len(self):
            raise ValueError(f"need one value per sample ({len(self)}), got {values.shape[0]}")
        out = np.full((self.size, self.size, *values.shape[1:]), np.nan)
        out[self.index[:, 1], self.index[:, 0]] = values
        return out

    def to_dict(self) -> dict:
        return {"size": self.size, "spacing": self.spacing, "extent": self.extent}


def workspace_grid(arm: PlanarArm, size: int = PAPER_GRID_SIZE) -> WorkspaceGrid:
    """Equally spaced initial positions covering the workspace (§V).

    Parameters
    ----------
    arm : PlanarArm
        A planar arm with the position task.
    size : int, optional
        Points per side of the square ``[−reach, reach]²`` (default 52, which
        gives the paper's 2032 samples for the unit arm).

    Returns
    -------
    WorkspaceGrid

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.workspace import workspace_grid
    >>> len(workspace_grid(PlanarArm()))
    2032
    """
    if arm.task != "position":
        raise ValueError("the workspace grid is defined for the position task")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 2:
        raise ValueError(f"grid size must be an integer >= 2, got {size!r}")
    size = int(size)
    axis = np.linspace(-arm.reach, arm.reach, size)
    rows, cols = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    x = np.stack([axis[rows.ravel()], axis[cols.ravel()]], axis=-1)
    r = np.linalg.norm(x, axis=-1)
    margin = CRITICAL_MARGIN * arm.reach
    inside = (r < arm.reach - margin) & (r > arm.inner_radius + margin)
    near = np.any(np.abs(r[:, None] - critical_radii(arm)[None, :]) < margin, axis=-1)
    keep = inside & ~near
    return WorkspaceGrid(
        x=x[keep],
        index=np.stack([rows.ravel(), cols.ravel()], axis=-1)[keep],
        size=size,
        spacing=float(axis[1] - axis[0]),
        extent=float(arm.reach),
        excluded=int(np.count_nonzero(inside & near)),
    )


# --------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class SweepSettings:
    """The discretisation and the interpretations of a sweep (see :mod:`fttools.measures`).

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
        gain or the speed limit; the weight changes the paths.
    """

    configs: int = 48
    points: int = 51
    reachability: str = "joint"
    length: str = "task"
    convergence_base: str = "reachable"
    empty_value: float = float("nan")
    zero_band: float = DEFAULT_ZERO_BAND
    law: ControlLaw = field(default_factory=ControlLaw)

    def __post_init__(self):
        for name, low in (("configs", 1), ("points", 2)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
            object.__setattr__(self, name, int(value))
        for name, allowed in (
            ("reachability", REACHABILITY_TESTS),
            ("length", LENGTHS),
            ("convergence_base", CONVERGENCE_BASES),
        ):
            if getattr(self, name) not in allowed:
                raise ValueError(
                    f"{name} must be one of {', '.join(map(repr, allowed))}, "
                    f"got {getattr(self, name)!r}"
                )
        if not isinstance(self.empty_value, (int, float)) or isinstance(self.empty_value, bool):
            raise ValueError(f"empty_value must be a number or NaN, got {self.empty_value!r}")
        object.__setattr__(self, "empty_value", float(self.empty_value))
        band = self.zero_band
        if isinstance(band, bool) or not isinstance(band, (int, float)) or not 0 <= band < 1:
            raise ValueError(f"zero_band must be a number in [0, 1), got {band!r}")
        object.__setattr__(self, "zero_band", float(band))
        object.__setattr__(self, "law", _law(self.law))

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
        }


# --------------------------------------------------------------------------- the target
@dataclass(frozen=True, eq=False)
class TargetAnalysis:
    """What §V computes once for ``x_d``: the boxes and the sink range of every joint.

    Attributes
    ----------
    arm : PlanarArm
    xd : numpy.ndarray, shape (2,)
    boxes : ReachabilityBoxes
        ``B_xd``.
    reachable : tuple of AngleSet
        Per joint (index 0 is joint 1), the angles at which a lock leaves ``x_d`` reachable.
    sink_ranges : tuple of AngleSet
        Per joint, the angles at which the failed arm has an erroneous sink.
    zero_band : float
    law : ControlLaw
        The control law of the sink analysis (its weight shapes the sinks).
    """

    arm: PlanarArm
    xd: np.ndarray
    boxes: ReachabilityBoxes
    reachable: tuple[AngleSet, ...]
    sink_ranges: tuple[AngleSet, ...]
    zero_band: float
    law: ControlLaw = field(default_factory=ControlLaw)

    def overlap(self, joint: int) -> AngleSet:
        """Angles of ``joint`` (from 1) to check by brute force: reachable and in a sink range."""
        return self.reachable[joint - 1] & self.sink_ranges[joint - 1]

    def to_dict(self) -> dict:
        def arcs(s: AngleSet):
            return [list(a) for a in s.to_degrees()]

        return {
            "xd": self.xd.tolist(),
            "links": self.arm.links.tolist(),
            "boxes": self.boxes.to_dict()["manifolds"],
            "reachable_deg": {str(i + 1): arcs(s) for i, s in enumerate(self.reachable)},
            "sink_range_deg": {str(i + 1): arcs(s) for i, s in enumerate(self.sink_ranges)},
            "zero_band": self.zero_band,
        }


def _sink_range(arm, xd, joint, law, zero_band):
    return sink_analysis(arm, xd, joint, law=law, zero_band=zero_band).sink_range


def analyse_target(
    arm: PlanarArm,
    xd,
    *,
    law: ControlLaw | None = None,
    zero_band: float = DEFAULT_ZERO_BAND,
    executor: Executor | None = None,
) -> TargetAnalysis:
    """The boxes ``B_xd`` and the sink range of every joint for a desired position (§V, step 1).

    Parameters
    ----------
    arm : PlanarArm
    xd : array_like, shape (2,)
    law : ControlLaw, optional
    zero_band : float, optional
        Zero band of the sink test (§IV-C).
    executor : concurrent.futures.Executor, optional
        Analyse the joints in parallel on it.

    Returns
    -------
    TargetAnalysis

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.workspace import analyse_target
    >>> target = analyse_target(PlanarArm(), [1.5, 1.5])
    >>> np.round(np.degrees(target.reachable[0].intervals), 2).tolist()
    [[-24.3, 114.3]]
    >>> target.overlap(1).is_empty
    True
    """
    xd = arm.check_reachable(xd, "x_d")
    law = _law(law)
    boxes = bounding_boxes(arm, xd)
    joints = range(1, arm.n + 1)
    if executor is None:
        sinks = [_sink_range(arm, xd, j, law, zero_band) for j in joints]
    else:
        futures = [executor.submit(_sink_range, arm, xd, j, law, zero_band) for j in joints]
        sinks = [f.result() for f in futures]
    return TargetAnalysis(
        arm=arm,
        xd=np.array(xd, dtype=np.float64),
        boxes=boxes,
        reachable=tuple(boxes.reachable_angles(j) for j in joints),
        sink_ranges=tuple(sinks),
        zero_band=float(zero_band),
        law=law,
    )


# --------------------------------------------------------------------------- the engine
def _guarantees(target: TargetAnalysis, q, reachability: str):
    """Per point and joint: reachability guaranteed, and in need of the brute-force check."""
    n = target.arm.n
    if reachability == "box":
        inside = target.boxes.contains(q, RANGE_TOL)
        reach = np.repeat(inside[..., None], n, axis=-1)
    else:
        reach = np.stack(
            [target.reachable[i].contains(q[..., i], RANGE_TOL) for i in range(n)], axis=-1
        )
    in_sinks = np.stack(
        [target.sink_ranges[i].contains(q[..., i], RANGE_TOL) for i in range(n)], axis=-1
    )
    return reach, reach & in_sinks


def _check_target_matches(target, arm, xd, settings):
    if (
        not np.allclose(target.xd, xd, rtol=0, atol=1e-12)
        or not np.array_equal(target.arm.links, arm.links)
        or target.zero_band != settings.zero_band
        or target.law.to_dict()["weight"] != settings.law.to_dict()["weight"]
    ):
        raise ValueError("target was analysed for another arm, x_d, zero band or weight W")


def _brute_force(arm, q, xd, joint_index, law):
    """True where the arm with ``joint_index`` locked at ``q`` comes to rest at ``x_d``."""
    if len(q) == 0:
        return np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int64)
    locked = np.zeros(q.shape, dtype=bool)
    locked[np.arange(len(q)), joint_index] = True
    result = simulate_motion(arm, q, xd, failed=locked, law=law)
    return result.outcome == Outcome.CORRECT, result.outcome


def _procedure_flags(arm, xd, x, target, settings) -> dict:
    """Steps 1–4 of §V for some initial positions: the per-point flags.

    Returns a dict with the valid trajectories ``q`` (M, k, n) and the sample
    each belongs to (``owner``), the configurations per sample, and per point
    and joint (M, k, n): ``reach`` (reachability guaranteed), ``check``
    (also in a sink range: simulated) and ``converge`` (the convergence
    guarantee after the brute-force check); ``outcome`` holds the
    simulated outcome where ``check`` (−1 elsewhere).
    """
    xd = np.asarray(xd, dtype=np.float64)
    _check_target_matches(target, arm, xd, settings)
    x = as_float_array(x, "x").reshape(-1, 2)
    n = arm.n
    q0, owner = self_motion_samples_many(arm, x, settings.configs)
    nominal = healthy_motion(arm, q0, xd, n_points=settings.points, law=settings.law)
    valid = ~nominal.singular
    configurations = np.bincount(owner, minlength=len(x))
    q, owner = nominal.q[valid], owner[valid]
    reach, check = _guarantees(target, q, settings.reachability)
    converge = reach.copy()
    outcome = np.full(reach.shape, -1, dtype=np.int64)
    for i in range(n):
        where = np.nonzero(check[..., i])
        if where[0].size == 0:
            continue
        ok, codes = _brute_force(arm, q[where], xd, i, settings.law)
        converge[where[0], where[1], i] = ok
        outcome[where[0], where[1], i] = codes
    return {
        "q": q,
        "owner": owner,
        "n_samples": len(x),
        "configurations": configurations,
        "reach": reach,
        "check": check,
        "converge": converge,
        "outcome": outcome,
    }


def _case_measures(flags: dict, reach, achieve, settings) -> dict[str, np.ndarray]:
    """The six measures with ``reach`` for R and ``achieve`` for F (point flags, (M, k, n))."""
    reach_cases = np.concatenate([reach.all(axis=-1, keepdims=True), reach], axis=-1)
    conv_cases = np.concatenate([achieve.all(axis=-1, keepdims=True), achieve], axis=-1)
    w = trajectory_weights(flags["q"], settings.length)
    r_frac, r_full = configuration_fractions(reach_cases, w)
    c_frac, c_full = configuration_fractions(conv_cases, w)
    return measures_from_fractions(
        flags["owner"],
        flags["n_samples"],
        r_frac,
        r_full,
        c_frac,
        c_full,
        convergence_base=settings.convergence_base,
        empty_value=settings.empty_value,
    )


def _per_sample(flags: dict, point_mask) -> np.ndarray:
    """Count, per sample and joint, the points where ``point_mask`` (M, k, n) holds."""
    n = point_mask.shape[-1]
    out = np.zeros((flags["n_samples"], n), dtype=np.int64)
    np.add.at(out, flags["owner"], point_mask.sum(axis=1))
    return out


def evaluate_samples(
    arm: PlanarArm, xd, x, target: TargetAnalysis, settings: SweepSettings
) -> dict[str, np.ndarray]:
    """Run the §V procedure for some initial positions, all in one batch.

    Parameters
    ----------
    arm : PlanarArm
    xd : array_like, shape (2,)
    x : array_like, shape (N, 2)
        Initial positions.
    target : TargetAnalysis
        From :func:`analyse_target` for the same ``arm`` and ``xd``.
    settings : SweepSettings

    Returns
    -------
    dict of numpy.ndarray
        ``"<measure>"`` of shape ``(N, n + 1)`` (columns: any joint, joint 1,
        …, joint n) for each of the six measures; ``"configurations"`` and
        ``"valid"`` (configurations, and those whose nominal trajectory is
        free of singularities) of shape ``(N,)``; ``"brute_force"`` and
        ``"brute_force_failed"`` of shape ``(N, n)``: checks simulated per
        joint, and those that did not reach ``x_d``.
    """
    flags = _procedure_flags(arm, xd, x, target, settings)
    out = _case_measures(flags, flags["reach"], flags["converge"], settings)
    out["configurations"] = flags["configurations"]
    out["valid"] = np.bincount(flags["owner"], minlength=flags["n_samples"])
    out["brute_force"] = _per_sample(flags, flags["check"])
    out["brute_force_failed"] = _per_sample(flags, flags["check"] & ~flags["converge"])
    return out


# --------------------------------------------------------------------------- results
_COUNTS = ("configurations", "valid", "brute_force", "brute_force_failed")


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The six measures over the workspace for one desired position (§V, Fig. 4).

    Attributes
    ----------
    arm : PlanarArm
    xd : numpy.ndarray, shape (2,)
    grid : WorkspaceGrid
        The initial positions; ``grid.x[k]`` is sample ``k``.
    settings : SweepSettings
    measures : dict
        ``measures[name][case]``: array of shape ``(N,)`` in percent, NaN where
        undefined; ``name`` in ``MEASURES``, ``case`` in ``"any"``, ``"1"``, ….
    configurations, valid : numpy.ndarray of int, shape (N,)
        Configurations per sample, and those with a singularity-free nominal trajectory.
    brute_force, brute_force_failed : numpy.ndarray of int, shape (N, n)
        Brute-force simulations per sample and joint, and those that missed ``x_d``.
    target : dict
        ``TargetAnalysis.to_dict()`` of ``x_d`` (boxes, sink ranges).
    key : str
        The parameters' key (see :func:`sweep`).
    elapsed : float
        Wall time of the computation that produced it, in seconds (for a result
        reused from a file: of the original computation).
    version : str
        The fttools version that computed it.
    parameters : dict
        Everything that determines the result (arm, ``x_d``, grid and samples,
        settings, the analysis of ``x_d`` if one was passed, fttools version).
    """

    arm: PlanarArm
    xd: np.ndarray
    grid: WorkspaceGrid
    settings: SweepSettings
    measures: dict
    configurations: np.ndarray
    valid: np.ndarray
    brute_force: np.ndarray
    brute_force_failed: np.ndarray
    target: dict
    key: str
    elapsed: float
    version: str
    parameters: dict = field(default_factory=dict, repr=False)

    @property
    def x(self) -> np.ndarray:
        return self.grid.x

    @property
    def cases(self) -> tuple[str, ...]:
        return joint_labels(self.arm.n)

    def __len__(self) -> int:
        return len(self.grid)

    def measure(self, name: str, joint="any") -> np.ndarray:
        """One measure per sample for a failure of ``joint`` (from 1) or of ``"any"`` joint."""
        if name not in MEASURES:
            raise ValueError(f"unknown measure {name!r}; choose from {', '.join(MEASURES)}")
        case = str(joint)
        if case not in self.cases:
            raise ValueError(
                f"joint must be 'any' or a joint number 1..{self.arm.n}, got {joint!r}"
            )
        return self.measures[name][case]

    def image(self, name: str, joint="any") -> np.ndarray:
        """A measure as a ``size × size`` image over the grid (NaN off the samples)."""
        return self.grid.image(self.measure(name, joint))

    def to_dict(self) -> dict:
        """The JSON contract of ``fttools sweep --json`` (NaN → ``None``)."""

        def listed(a):
            return [None if not np.isfinite(v) else float(v) for v in a]

        return {
            "xd": self.xd.tolist(),
            "links": self.arm.links.tolist(),
            "samples": len(self),
            "x": self.x.tolist(),
            "grid": self.grid.to_dict(),
            "settings": self.settings.to_dict(),
            "measures": {
                name: {case: listed(self.measures[name][case]) for case in self.cases}
                for name in MEASURES
            },
            "configurations": self.configurations.tolist(),
            "valid_configurations": self.valid.tolist(),
            "brute_force_checks": {
                str(j + 1): self.brute_force[:, j].tolist() for j in range(self.arm.n)
            },
            "target": self.target,
            "fttools_version": self.version,
            "key": self.key,
        }

    # ----------------------------------------------------------------- files
    def _arrays(self) -> dict[str, np.ndarray]:
        arrays = _common_arrays(self, MEASURES)
        arrays.update({name: getattr(self, name) for name in _COUNTS})
        return arrays

    def _meta(self) -> dict:
        return _common_meta(self, "fttools.sweep")

    def save(self, path) -> Path:
        """Save to a compressed ``.npz`` file (atomically), parameters and version inside."""
        path = Path(path)
        store.save_arrays(path, self.key, self._arrays(), self._meta())
        return path

    @classmethod
    def load(cls, path) -> SweepResult:
        """Load a result saved by :meth:`save`; ``ValueError`` if the file is not one."""
        key, meta, arrays = store.read_arrays(Path(path))
        if meta.get("kind") != "fttools.sweep":
            raise ValueError(f"{path} is not an fttools sweep result")
        return _result_from_file(key, meta, arrays)


def _common_arrays(result, names) -> dict[str, np.ndarray]:
    """The grid and the measures ``names`` (stacked) of a sweep-like result, for its file."""
    return {
        "x": result.grid.x,
        "index": result.grid.index,
        "measures": np.stack(
            [np.stack([result.measures[m][c] for c in result.cases], -1) for m in names], 0
        ),
    }


def _common_meta(result, kind: str) -> dict:
    return {
        "kind": kind,
        "parameters": result.parameters,
        "grid": {**result.grid.to_dict(), "excluded": result.grid.excluded},
        "target": result.target,
        "elapsed": result.elapsed,
        "version": result.version,
    }


def _common_fields(key, meta, arrays, names) -> dict:
    """Arm, x_d, grid, settings, measures ``names`` and bookkeeping from a result file."""
    p = json.loads(json.dumps(meta["parameters"]))  # a copy: the settings are popped below
    arm = PlanarArm(p["links"])
    law = ControlLaw(**p["settings"].pop("law"))
    empty = p["settings"].pop("empty_value")
    settings = SweepSettings(
        **p["settings"], law=law, empty_value=float("nan") if empty is None else empty
    )
    g = meta["grid"]
    grid = WorkspaceGrid(
        x=arrays["x"],
        index=arrays["index"],
        size=int(g["size"]),
        spacing=float(g["spacing"]),
        extent=float(g["extent"]),
        excluded=int(g["excluded"]),
    )
    cases = joint_labels(arm.n)
    return {
        "arm": arm,
        "xd": np.array(p["xd"]),
        "grid": grid,
        "settings": settings,
        "measures": {
            m: {c: arrays["measures"][k][:, j] for j, c in enumerate(cases)}
            for k, m in enumerate(names)
        },
        "target": meta["target"],
        "key": key,
        "elapsed": float(meta["elapsed"]),
        "version": str(meta["version"]),
        "parameters": meta["parameters"],
    }


def _joined_measures(parts, names, n_cases, n_samples) -> dict:
    """Measures ``names`` per failure case from the chunks' outputs."""
    cases = joint_labels(n_cases)
    return {m: {c: _joined(parts, m, n_samples)[:, j] for j, c in enumerate(cases)} for m in names}


def _result_from_file(key, meta, arrays) -> SweepResult:
    return SweepResult(
        **_common_fields(key, meta, arrays, MEASURES),
        **{name: arrays[name] for name in _COUNTS},
    )


def _parameters(arm, xd, grid, settings, target=None) -> dict:
    from . import __version__

    return {
        "links": arm.links.tolist(),
        "task": arm.task,
        "xd": np.asarray(xd, dtype=np.float64).tolist(),
        "grid": {**grid.to_dict(), "samples": len(grid)},
        # Samples by value: a subset of a grid is another sweep.
        "samples_digest": store.parameters_key({"x": grid.x.tolist()}),
        "settings": settings.to_dict(),
        # A target passed in is part of the input (it is not recomputed); one computed
        # here follows from the other parameters.
        "target_digest": None if target is None else store.parameters_key(target.to_dict()),
        "fttools": __version__,
    }


def _cache_keys(parameters: dict) -> tuple[str, str]:
    """The key that names a result file (without the version) and the full key inside it.

    A file left by another fttools version is thus found under the same name and
    recognised as stale by its full key.
    """
    unversioned = {k: v for k, v in parameters.items() if k != "fttools"}
    return store.parameters_key(unversioned), store.parameters_key(parameters)


# --------------------------------------------------------------------------- the driver
@contextlib.contextmanager
def _executor_for(workers, scheduler, executor):
    if executor is not None:
        yield executor
        return
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - the extra is installed in CI
            raise ValueError(
                "a Dask scheduler needs dask.distributed: pip install 'fttools[dask]'"
            ) from exc
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from exc
        with client:
            yield client.get_executor()
        return
    if workers == 1:
        yield None
        return
    # 'spawn' starts clean interpreters: no fork of a process with threads (Jupyter, BLAS).
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield pool


def _chunk_path(directory: Path, index: int) -> Path:
    return directory / f"chunk-{index:05d}.npz"


def sweep(
    arm: PlanarArm,
    xd,
    *,
    grid: int | WorkspaceGrid = PAPER_GRID_SIZE,
    settings: SweepSettings | None = None,
    target: TargetAnalysis | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    executor: Executor | None = None,
    chunk_size: int = 128,
    cache: str | Path | None = None,
    progress: bool = False,
    **options,
) -> SweepResult:
    """The workspace analysis of §V: the six measures at every initial position of a grid.

    Parameters
    ----------
    arm : PlanarArm
        A planar 3R arm with the position task (any link lengths).
    xd : array_like, shape (2,)
        The desired position.
    grid : int or WorkspaceGrid, optional
        Points per side of the grid (default 52, the paper's 2032 samples for
        the unit arm), or a grid (e.g. ``workspace_grid(arm).subset(...)``).
    settings : SweepSettings, optional
        Discretisation and interpretations; ``**options`` are its fields as
        keywords (``configs=32``), an alternative to passing ``settings``.
    target : TargetAnalysis, optional
        The boxes and sink ranges of ``x_d``, if already computed (they do not
        depend on the grid or the discretisation of the trajectories).
    workers : int, optional
        Local processes (default 1: in this process).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``) to run on instead.
    executor : concurrent.futures.Executor, optional
        Any executor to run on instead (not shut down here).
    chunk_size : int, optional
        Initial positions per task (default 128).
    cache : str or Path, optional
        Directory for results. A finished sweep is saved there as
        ``sweep-<key>.npz`` and returned as it is when the same parameters
        are asked again; while it runs, every finished chunk is saved, so an
        interrupted sweep resumes where it stopped. Files are written
        atomically. A stale, foreign or corrupt file is recomputed with a
        :class:`StaleResultWarning`.
    progress : bool, optional
        Show a progress bar on stderr.

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        Bad parameters, an arm that is not a planar 3R arm with the position
        task, or an unreachable or singular ``x_d`` (``UnreachableTargetError``,
        ``SingularConfigurationError``).

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §V.

    Examples
    --------
    A few samples of the paper's grid, with a coarse discretisation; the
    analysis of ``x_d`` is done once and shared by two readings of F:

    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.workspace import analyse_target, sweep, workspace_grid
    >>> arm = PlanarArm()
    >>> target = analyse_target(arm, [1.5, 1.5])
    >>> grid = workspace_grid(arm).subset([0, 1000, 2000])
    >>> result = sweep(arm, [1.5, 1.5], grid=grid, configs=4, points=11, target=target)
    >>> result.measure("Ravg").shape
    (3,)
    >>> whole = sweep(arm, [1.5, 1.5], grid=grid, configs=4, points=11, target=target,
    ...               convergence_base="trajectory")
    >>> bool(np.all(whole.measure("Favg") <= whole.measure("Ravg")))
    True
    """
    settings, xd, grid = _checked_inputs(
        arm, xd, grid, settings, options, target, workers, scheduler, executor, chunk_size
    )
    parameters = _parameters(arm, xd, grid, settings, target)
    return _run_chunks(
        evaluate_samples,
        arm,
        xd,
        grid,
        settings,
        target,
        parameters,
        prefix="sweep",
        load=_result_from_file,
        build=_sweep_result,
        workers=workers,
        scheduler=scheduler,
        executor=executor,
        chunk_size=chunk_size,
        cache=cache,
        progress=progress,
    )


def _checked_inputs(
    arm, xd, grid, settings, options, target, workers, scheduler, executor, chunk_size
):
    """Validate the arguments shared by :func:`sweep` and the truth sweep."""
    if settings is None:
        settings = SweepSettings(**options)
    elif options:
        raise ValueError(f"pass either settings or its fields, not both ({', '.join(options)})")
    if arm.task != "position" or arm.n != 3:
        raise ValueError(
            f"the workspace sweep needs a planar 3R arm with the position task "
            f"(n = {arm.n}, task = {arm.task!r})"
        )
    xd = arm.check_reachable(xd, "x_d")
    if xd.shape != (2,):
        raise ValueError(f"x_d must be one position of shape (2,), got shape {xd.shape}")
    if not isinstance(grid, WorkspaceGrid):
        grid = workspace_grid(arm, grid)
    if len(grid) == 0:
        raise ValueError("the grid has no samples")
    for name, value in (("workers", workers), ("chunk_size", chunk_size)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    if sum(x is not None for x in (scheduler, executor)) + (workers > 1) > 1:
        raise ValueError("choose one of workers > 1, scheduler and executor")
    if target is not None:
        _check_target_matches(target, arm, xd, settings)
    return settings, xd, grid


def _joined(parts: list[dict], field_name: str, n_samples: int) -> np.ndarray:
    """One per-sample field of the chunks' outputs, concatenated in grid order."""
    out = np.concatenate([part[field_name] for part in parts], axis=0)
    if len(out) != n_samples:  # pragma: no cover - guarded by the chunk keys
        raise RuntimeError(f"{field_name}: {len(out)} rows for {n_samples} samples")
    return out


def _sweep_result(arm, xd, grid, settings, parts, target, key, elapsed, parameters):
    from . import __version__

    return SweepResult(
        arm=arm,
        xd=np.array(xd),
        grid=grid,
        settings=settings,
        measures=_joined_measures(parts, MEASURES, arm.n, len(grid)),
        **{name: _joined(parts, name, len(grid)) for name in _COUNTS},
        target=target.to_dict(),
        key=key,
        elapsed=elapsed,
        version=__version__,
        parameters=parameters,
    )


def _run_chunks(
    evaluate,
    arm,
    xd,
    grid,
    settings,
    target,
    parameters,
    *,
    prefix,
    load,
    build,
    workers,
    scheduler,
    executor,
    chunk_size,
    cache,
    progress,
):
    """Run ``evaluate(arm, xd, x, target, settings)`` over chunks of the grid, with the cache.

    ``load(key, meta, arrays)`` rebuilds a result from its file and
    ``build(arm, xd, grid, settings, parts, target, key, elapsed, parameters)``
    from the chunks' outputs (in grid order); the result has ``save(path)``.
    """
    name, key = _cache_keys(parameters)
    final = chunk_dir = None
    if cache is not None:
        cache = Path(cache)
        if cache.exists() and not cache.is_dir():
            raise ValueError(f"cache must be a directory, {cache} is a file")
        final = cache / f"{prefix}-{name[:16]}.npz"
        chunk_dir = cache / f"{prefix}-{name[:16]}.chunks"
        found = store.load_if_current(final, key)
        if found is not None:
            return load(key, *found)

    start = time.perf_counter()
    chunks = [np.arange(a, min(a + chunk_size, len(grid))) for a in range(0, len(grid), chunk_size)]
    parts: dict[int, dict] = {}

    def chunk_key(k):
        # The chunk size is in the key: chunk k of another chunking holds other samples.
        return f"{key}:{chunk_size}:{k}"

    if chunk_dir is not None:
        for k in range(len(chunks)):
            found = store.load_if_current(_chunk_path(chunk_dir, k), chunk_key(k))
            if found is not None and _fits(found[1], len(chunks[k])):
                parts[k] = found[1]

    def finished(k, part):
        parts[k] = part
        if chunk_dir is not None:
            store.save_arrays(_chunk_path(chunk_dir, k), chunk_key(k), part, {"chunk": k})

    from tqdm import tqdm

    bar = tqdm(
        total=len(chunks),
        initial=len(parts),
        desc=prefix,
        unit="chunk",
        disable=not progress,
        file=sys.stderr,
    )
    try:
        with _executor_for(int(workers), scheduler, executor) as ex:
            if target is None:
                target = analyse_target(
                    arm, xd, law=settings.law, zero_band=settings.zero_band, executor=ex
                )
            todo = [k for k in range(len(chunks)) if k not in parts]
            if ex is None:
                for k in todo:
                    finished(k, evaluate(arm, xd, grid.x[chunks[k]], target, settings))
                    bar.update()
            else:
                futures = {
                    ex.submit(evaluate, arm, xd, grid.x[chunks[k]], target, settings): k
                    for k in todo
                }
                try:
                    for future in as_completed(futures):
                        finished(futures[future], future.result())
                        bar.update()
                except BaseException as exc:
                    for future in futures:
                        future.cancel()
                    if isinstance(exc, BrokenExecutor):
                        exc.add_note(
                            "A worker process died (killed, out of memory, or - if this "
                            "happened at once - a script that runs a sweep with workers > 1 "
                            "without an `if __name__ == '__main__':` guard; workers are "
                            "spawned and import the main script)."
                        )
                    raise
    except BaseException as exc:
        if chunk_dir is not None:
            exc.add_note(
                f"{len(parts)} of {len(chunks)} chunks are finished and saved in "
                f"{chunk_dir}; run the same sweep again to resume."
            )
        raise
    finally:
        bar.close()

    result = build(
        arm,
        xd,
        grid,
        settings,
        [parts[k] for k in range(len(chunks))],
        target,
        key,
        time.perf_counter() - start,
        parameters,
    )
    if final is not None:
        result.save(final)
        for k in range(len(chunks)):
            _chunk_path(chunk_dir, k).unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            chunk_dir.rmdir()
    return result


def _fits(arrays: dict, n_samples: int) -> bool:
    """A saved chunk has one row per sample in every per-sample array."""
    return all(len(a) == n_samples for k, a in arrays.items() if not k.startswith("records_"))
