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
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fttools.analysis.measures import MEASURES, case_measures, joint_labels, trajectory_weights
from fttools.analysis.memory import check_sequence_memory
from fttools.analysis.procedure import PointFlags, point_guarantees
from fttools.analysis.settings import SweepSettings, sweep_settings
from fttools.analysis.target import TargetAnalysis, analyse_target
from fttools.model.arm import CLOSED_FORM_3R, PlanarArm
from fttools.theory.healthy import healthy_motion
from fttools.theory.manifolds import CRITICAL_MARGIN
from fttools.theory.motion import simulate_motion
from fttools.theory.outcomes import Outcome
from fttools.theory.sampling import self_motion_samples_many
from fttools.util import store
from fttools.util.circle import to_degrees, to_radians
from fttools.util.deprecation import deprecated_alias
from fttools.util.report import MarkdownTable, markdown_table
from fttools.util.store import array_from_json
from fttools.util.validation import as_angles, as_float_array

__all__ = ["SequenceResult", "analyse_sequence", "sequence_parameters", "task_path"]

#: Consecutive positions closer than this fraction of the reach are the same: a move
#: needs two different positions.
SAME_POSITION_TOL = 1e-9
#: The per-move counts of :attr:`SequenceResult.moves`, per joint.
MOVE_COUNTS = ("locks", "unreachable", "simulated", "failed")


def task_path(arm: PlanarArm, path) -> np.ndarray:
    """The positions of a task as an array ``(k + 1, 2)``, or ``ValueError`` naming the problem.

    At least two positions, each reachable and away from the base (where the
    sink analysis is not defined), no two consecutive ones equal.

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
    if path.ndim != 2 or path.shape[-1] != 2:
        raise ValueError(f"a path is a sequence of positions (x, y), got shape {path.shape}")
    if len(path) < 2:
        raise ValueError(f"a task needs at least two positions, got {len(path)}")
    for m, x in enumerate(path):
        arm.check_reachable(x, f"x_{m}")
        if np.linalg.norm(x) < CRITICAL_MARGIN * arm.reach:
            raise ValueError(
                f"x_{m} = {x.tolist()} is at the base of the arm, where the stationary manifolds "
                "are degenerate; choose positions away from the base"
            )
    for m in range(1, len(path)):
        if np.linalg.norm(path[m] - path[m - 1]) <= SAME_POSITION_TOL * arm.reach:
            raise ValueError(
                f"positions x_{m - 1} and x_{m} of the path are the same, {path[m].tolist()}: "
                "a move needs two different positions"
            )
    return path


@dataclass(frozen=True, eq=False)
class SequenceResult:
    """The guarantees of a task of point-to-point moves, and where failures break it.

    Attributes
    ----------
    arm : PlanarArm
    path : numpy.ndarray, shape (k + 1, 2)
        The positions ``x_0 … x_k``.
    settings : SweepSettings
    q0 : numpy.ndarray or None
        The one start configuration, or ``None`` for every configuration of ``x_0``.
    measures : dict
        ``measures[name][case]``, the six measures of the task in percent (NaN
        where undefined); ``case`` ``"any"``, ``"1"``, … .
    truth : dict or None
        With ``truth=True``: the same measures with every reachable lock
        simulated (``T`` for ``F``), keyed ``"T100"``, ``"Tavg"``, ``"Tsens"``.
    moves : dict
        Per move (rows, move 1 first) and joint (columns): ``locks`` (lock
        points), ``unreachable`` (some remaining target out of reach),
        ``simulated`` (brute-force chains) and ``failed`` (chains that missed a
        remaining target); with ``truth``, ``truth_failed`` (every reachable
        lock simulated, those that missed).
    breaks : numpy.ndarray, shape (k, points, n + 1)
        Per move and point: the fraction of the initial configurations at which
        a lock there breaks the task's convergence guarantee (columns an
        arbitrary joint, then joints 1 … n).
    configurations, valid : int
        Initial configurations, and those whose every move is free of singularities.
    targets : tuple of TargetAnalysis
        The analyses of ``x_1 … x_k``.
    findings : list of dict
        With ``truth``: the false claims, locks the convergence guarantee covers
        whose simulation missed a remaining target — the move, joint and point
        of the lock (each from 1; point 1 is the move's first), the lock
        configuration, the move that failed, the configuration it started from,
        how it ended and where (angles in degrees, in ``(-180, 180]``): rows
        as a user reads them.
    elapsed : float
        Seconds.
    version : str or None
        The fttools version that computed it (``None``: a result saved before
        results said it).
    key : str or None
        The key of its parameters (:func:`sequence_parameters`), as a sweep's.
    """

    arm: PlanarArm
    path: np.ndarray
    settings: SweepSettings
    q0: np.ndarray | None
    measures: dict
    truth: dict | None
    moves: dict
    breaks: np.ndarray
    configurations: int
    valid: int
    targets: tuple = field(repr=False)
    findings: list = field(default_factory=list, repr=False)
    elapsed: float = 0.0
    version: str | None = None
    key: str | None = field(default=None, repr=False)

    @property
    def cases(self) -> tuple[str, ...]:
        return joint_labels(self.arm.n)

    @property
    def n_moves(self) -> int:
        return len(self.path) - 1

    def measure(self, name: str, joint="any") -> float:
        """One measure of the task (percent) for a failure of ``joint`` or of ``"any"`` joint."""
        table = self.measures if name in self.measures else (self.truth or {})
        if name not in table:
            known = [*self.measures, *(self.truth or {})]
            raise ValueError(f"unknown measure {name!r}; choose from {', '.join(known)}")
        case = str(joint)
        if case not in self.cases:
            raise ValueError(
                f"joint must be 'any' or a joint number 1..{self.arm.n}, got {joint!r}"
            )
        return float(table[name][case])

    def summary(self, *, digits: int = 2) -> MarkdownTable:
        """The measures as a table: one row per failure case (and T with ``truth``)."""
        names = [*MEASURES, *(self.truth or {})]
        rows = [
            ["arbitrary" if case == "any" else f"joint {case}",
             *(self.measure(name, case) for name in names)]
            for case in self.cases
        ]  # fmt: skip
        return markdown_table(["failure", *names], rows, ["{}"] + [f"{{:.{digits}f}}"] * len(names))

    def moves_table(self) -> MarkdownTable:
        """Per move and joint, which failures break the task: out of reach, or a target missed."""
        rows = []
        for j in range(self.n_moves):
            for i in range(self.arm.n):
                locks = self.moves["locks"][j, i]
                row = [
                    f"{j + 1}: {_point(self.path[j])} → {_point(self.path[j + 1])}",
                    i + 1,
                    100.0 * self.moves["unreachable"][j, i] / max(locks, 1),
                    int(self.moves["simulated"][j, i]),
                    int(self.moves["failed"][j, i]),
                ]
                if "truth_failed" in self.moves:
                    row.append(int(self.moves["truth_failed"][j, i]))
                rows.append(row)
        head = ["move", "joint", "out of reach (% of locks)", "simulated", "missed a target"]
        formats = ["{}", "{}", "{:.2f}", "{:,}", "{:,}"]
        if "truth_failed" in self.moves:
            head.append("missed (every lock simulated)")
            formats.append("{:,}")
        return markdown_table(head, rows, formats)

    def to_dict(self) -> dict:
        """JSON-ready: the path, the measures per case, the moves' counts, the profile of breaks."""

        def listed(table):
            return {
                name: {c: (None if not np.isfinite(v) else float(v)) for c, v in per.items()}
                for name, per in table.items()
            }

        return {
            "path": self.path.tolist(),
            "links": self.arm.links.tolist(),
            "q0_deg": None if self.q0 is None else np.degrees(self.q0).tolist(),
            "settings": self.settings.to_dict(),
            "configurations": self.configurations,
            "valid_configurations": self.valid,
            "measures": listed(self.measures),
            "truth": None if self.truth is None else listed(self.truth),
            "moves": [
                {
                    "from": self.path[j].tolist(),
                    "to": self.path[j + 1].tolist(),
                    **{
                        name: {str(i + 1): int(v[j, i]) for i in range(self.arm.n)}
                        for name, v in self.moves.items()
                    },
                }
                for j in range(self.n_moves)
            ],
            "breaks": {case: self.breaks[..., c].tolist() for c, case in enumerate(self.cases)},
            "targets": [t.to_dict() for t in self.targets],
            "findings": self.findings,
            "elapsed": self.elapsed,
            "fttools_version": self.version,
            "key": self.key,
            "arm": self.arm.to_dict(),
            "q0": None if self.q0 is None else self.q0.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> SequenceResult:
        """The result of :meth:`to_dict`."""
        arm = PlanarArm.from_dict(data["arm"])
        rows = data["moves"]
        names = [k for k in rows[0] if k not in ("from", "to")]
        moves = {
            name: np.array(
                [[row[name][str(i + 1)] for i in range(arm.n)] for row in rows], dtype=np.int64
            )
            for name in names
        }
        breaks = [array_from_json(data["breaks"][c]) for c in joint_labels(arm.n)]
        return cls(
            **cls._described(data),
            path=array_from_json(data["path"]),
            q0=None if data["q0"] is None else array_from_json(data["q0"]),
            moves=moves,
            breaks=np.stack(breaks, axis=-1),
        )

    @classmethod
    def _described(cls, data: dict) -> dict:
        """The fields other than the arrays, from :meth:`to_dict` or a file's metadata."""

        def table(d):
            return {
                name: {c: float(array_from_json(v)) for c, v in per.items()}
                for name, per in d.items()
            }

        findings = list(data["findings"])
        if "fttools_version" not in data:
            findings = [_as_read(f) for f in findings]
        return {
            "arm": PlanarArm.from_dict(data["arm"]),
            "settings": SweepSettings.from_dict(data["settings"]),
            "measures": table(data["measures"]),
            "truth": None if data["truth"] is None else table(data["truth"]),
            "configurations": int(data["configurations"]),
            "valid": int(data["valid_configurations"]),
            "targets": tuple(TargetAnalysis.from_dict(t) for t in data["targets"]),
            "findings": findings,
            "elapsed": float(data["elapsed"]),
            "version": data.get("fttools_version"),
            "key": data.get("key"),
        }

    # ----------------------------------------------------------------- files
    #: The kind of a task's file (:meth:`save`).
    KIND = "fttools.sequence"

    def save(self, path) -> Path:
        """Save to a compressed ``.npz`` file (atomically, :mod:`fttools.util.store`).

        The path, the breaks, the per-move counts and ``q0`` as arrays; the rest
        as the metadata of :meth:`to_dict`.

        Examples
        --------
        >>> import tempfile
        >>> from pathlib import Path
        >>> import numpy as np
        >>> from fttools import PlanarArm
        >>> from fttools.analysis.sequence import SequenceResult, analyse_sequence
        >>> task = analyse_sequence(PlanarArm(), [[1.5, 1.5], [-0.5, 1.8]], configs=2, n_points=5)
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     again = SequenceResult.load(task.save(Path(tmp) / "task.npz"))
        >>> np.array_equal(again.breaks, task.breaks) and again.measures == task.measures
        True
        """
        path = Path(path)
        arrays = {"path": self.path, "breaks": self.breaks}
        arrays.update({f"moves_{k}": v for k, v in self.moves.items()})
        if self.q0 is not None:
            arrays["q0"] = self.q0
        meta = self.to_dict()
        for key in ("path", "breaks", "moves", "q0", "q0_deg"):
            meta.pop(key)
        meta["kind"] = self.KIND
        meta["moves"] = list(self.moves)  # their order
        store.save_arrays(path, store.content_key(arrays, meta), arrays, meta)
        return path

    @classmethod
    def load(cls, path) -> SequenceResult:
        """Load a result saved by :meth:`save`; ``ValueError`` if the file is not one."""
        _, meta, arrays = store.read_arrays(Path(path))
        if meta.get("kind") != cls.KIND:
            raise ValueError(f"{path} is not a sequence result")
        return cls(
            **cls._described(meta),
            path=arrays["path"],
            q0=arrays.get("q0"),
            moves={name: arrays[f"moves_{name}"] for name in meta["moves"]},
            breaks=arrays["breaks"],
        )

    def plot(self, **kwargs):
        """The task's path, and where along it a failure breaks the task.

        Delegates to :func:`fttools.plotting.plot_sequence`, with this result.

        Parameters
        ----------
        **kwargs
            ``figsize``: that of :func:`~fttools.plotting.plot_sequence`.

        Returns
        -------
        matplotlib.figure.Figure

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> from fttools.analysis.sequence import analyse_sequence
        >>> task = analyse_sequence(PlanarArm(), [[1.5, 1.5], [-0.5, 1.8]], configs=2, n_points=5)
        >>> [ax.get_title() for ax in task.plot().axes]
        ['the task', 'where a failure breaks the task']
        """
        from fttools.plotting import plot_sequence

        return plot_sequence(self, **kwargs)


def _point(x) -> str:
    return f"({x[0]:.3g}, {x[1]:.3g})"


#: The angles of a finding, in degrees.
FINDING_ANGLES = ("q_deg", "start_deg", "q_final_deg")


def _as_read(finding: dict) -> dict:
    """A finding of a document older than ``fttools_version`` in it, as findings are now.

    Those counted the lock's point from 0 and gave the angles unwrapped.
    """
    out = dict(finding)
    out["point"] = int(finding["point"]) + 1
    for name in FINDING_ANGLES:
        out[name] = to_degrees(to_radians(finding[name])).tolist()
    return out


def sequence_parameters(
    arm: PlanarArm,
    path,
    q0,
    settings: SweepSettings,
    truth: bool,
    targets: list[TargetAnalysis] | None = None,
) -> dict:
    """Everything that determines a task's result, JSON-ready: its :attr:`~SequenceResult.key`.

    As for a sweep (:func:`fttools.analysis.sweep.sweep_parameters`): the arm, the
    path, the start configuration, the settings, whether every lock is simulated,
    the analyses of the targets if passed in (by the digest of their summaries), the
    fttools version and the digest of its code.
    """
    from fttools import __version__

    return {
        "links": arm.links.tolist(),
        "task": arm.task,
        "path": np.asarray(path, dtype=np.float64).tolist(),
        "q0": None if q0 is None else np.asarray(q0, dtype=np.float64).tolist(),
        "settings": settings.to_dict(),
        "truth": bool(truth),
        "targets_digest": None
        if targets is None
        else store.parameters_key({"targets": [t.summary_dict() for t in targets]}),
        "analysis": "sequence",
        "fttools": __version__,
        "code": store.code_digest(),
    }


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
        A planar 3R arm with the position task.
    path : array_like, shape (k + 1, 2)
        The positions, ``k ≥ 1`` moves (:func:`task_path` checks them).
    q0 : array_like, shape (3,), optional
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
    settings = sweep_settings(settings, options, caller=analyse_sequence)
    if settings.time_budget is not None:
        raise ValueError("analyse_sequence has no time budget yet: leave time_budget None")
    arm.require(CLOSED_FORM_3R, "the analysis of a sequence of moves (§V)")
    path = task_path(arm, path)
    k, n, P = len(path) - 1, arm.n, settings.n_points
    if q0 is not None:
        q0 = as_angles(q0, "q0")
        if q0.shape != (n,):
            raise ValueError(f"q0 must be one configuration of {n} angles, got {q0.shape}")
        if np.linalg.norm(arm.fkine(q0) - path[0]) > 1e-9 * arm.reach:
            raise ValueError(
                f"q0 places the end effector at {np.round(arm.fkine(q0), 6).tolist()}, "
                f"not at x_0 = {path[0].tolist()}"
            )
    # Before anything is sampled: a discretisation too large for memory fails here, not
    # in numpy (with the truth every lock is counted as simulated). One sample per
    # manifold counts x_0's manifolds, so the estimate is not twice too large where x_0
    # has only one.
    configurations = (
        1
        if q0 is not None
        else len(self_motion_samples_many(arm, path[:1], 1)[0]) * settings.configs
    )
    check_sequence_memory(arm, k, settings, configurations=configurations, truth=truth)
    if q0 is not None:
        starts = q0[None]
    else:
        starts = self_motion_samples_many(arm, path[:1], settings.configs)[0]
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
