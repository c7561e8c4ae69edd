"""The result of a task of point-to-point moves (§V): its measures, breaks and findings.

:func:`~fttools.analysis.sequence.analyse_sequence` computes it; here it is held,
summarised, keyed (:func:`sequence_parameters`), written to and read from files,
and drawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fttools.analysis.measures import MEASURES, joint_labels
from fttools.analysis.settings import SweepSettings
from fttools.analysis.target import TargetAnalysis
from fttools.model.arm import PlanarArm
from fttools.model.spatial import arm_from_dict
from fttools.util import store
from fttools.util.circle import to_degrees, to_radians
from fttools.util.report import MarkdownTable, markdown_table
from fttools.util.store import array_from_json

__all__ = ["SequenceResult", "sequence_parameters"]

#: The per-move counts of :attr:`SequenceResult.moves`, per joint.
MOVE_COUNTS = ("locks", "unreachable", "simulated", "failed")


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
            "q0_deg": None if self.q0 is None else to_degrees(self.q0).tolist(),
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
        arm = arm_from_dict(data["arm"])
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
            "arm": arm_from_dict(data["arm"]),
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
