"""One base for results over a grid of initial positions: measures per case, files, tables.

The sweep of §V (:class:`~fttools.analysis.sweep.SweepResult`) and the truth
(:class:`~fttools.analysis.truth.TruthResult`) both hold, for one arm, one ``x_d``, one
grid and one set of settings: measures per sample and failure case, per-sample
counts, and possibly rows of findings. :class:`GridResult` gives them one way
to read a measure (:meth:`~GridResult.measure`, :meth:`~GridResult.image`),
one summary (:meth:`~GridResult.means`, :meth:`~GridResult.summary`), one JSON
layout (:meth:`~GridResult.to_dict`) and one file format
(:meth:`~GridResult.save`, :meth:`~GridResult.load`): a compressed NumPy
archive with the key of its parameters inside (:mod:`fttools.util.store`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import ClassVar

import numpy as np

from fttools.analysis.chunked import RunRecord
from fttools.analysis.grid import WorkspaceGrid
from fttools.analysis.measures import MEASURES, joint_labels, measure_label
from fttools.analysis.settings import SweepSettings
from fttools.analysis.target import TargetAnalysis
from fttools.model.arm import PlanarArm
from fttools.util import store
from fttools.util.report import MarkdownTable, markdown_table

__all__ = ["GridResult"]

RECORDS_PREFIX = store.RECORDS_PREFIX


def _short(values) -> list:
    """Numbers to six significant digits, for a repr."""
    return [float(f"{v:.6g}") for v in np.ravel(values)]


def _same(a, b) -> bool:
    """Equal, with NaN equal to itself (the default empty value)."""
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return True
    return a == b


def _listed(values) -> list:
    """JSON-ready floats, ``None`` where undefined."""
    return [None if not np.isfinite(v) else float(v) for v in values]


@dataclass(frozen=True, eq=False)
class GridResult:
    """Measures over a grid of initial positions for one desired position.

    Subclasses name their file kind (:attr:`KIND`), their measures
    (:attr:`MEASURE_NAMES`) and their per-sample counts (:attr:`COUNT_NAMES`).

    Attributes
    ----------
    arm : PlanarArm
    xd : numpy.ndarray, shape (2,)
    grid : WorkspaceGrid
        The initial positions; ``grid.x[k]`` is sample ``k``.
    settings : SweepSettings
    measures : dict
        ``measures[name][case]``: array of shape ``(N,)`` in percent, NaN where
        undefined; ``case`` in ``"any"``, ``"1"``, … (joints from 1).
    counts : dict
        Per-sample counts (:attr:`COUNT_NAMES`), first axis the samples.
    records : dict
        Rows of findings (empty for a sweep).
    target : TargetAnalysis or dict
        The analysis of ``x_d`` (boxes, sink ranges); a dict where the result
        summarises other analyses (the candidates of an initial sweep), and for a
        file saved before fttools kept the analysis (its ``summary_dict()``, in
        degrees: the manifolds it was built from were not saved, so it cannot be
        rebuilt exactly).
    key : str
        The parameters' key.
    elapsed : float
        Wall time of the computation that produced it, in seconds (for a result
        reused from a file: of the original computation; chunks reused from an
        interrupted run are not counted).
    version : str
        The fttools version that computed it.
    parameters : dict
        Everything that determines the result (arm, ``x_d``, grid and samples,
        settings, the analysis of ``x_d`` if one was passed, fttools version).
    run : RunRecord or None
        What the call that returned this result did — computed it, resumed it
        from saved chunks or loaded it from the cache — and its wall time in
        this process (:class:`~fttools.analysis.chunked.RunRecord`); ``None`` for a
        result read with :meth:`load` or built by hand. Not saved: it describes
        a call, not the result.
    """

    KIND: ClassVar[str] = ""
    MEASURE_NAMES: ClassVar[tuple[str, ...]] = MEASURES
    #: Among them always ``configurations``, ``valid``, ``brute_force`` and ``time_checks``:
    #: the counts of the JSON layout all grid results share (:meth:`to_dict`).
    COUNT_NAMES: ClassVar[tuple[str, ...]] = ()
    #: The name of :attr:`fixed_position` in the repr.
    FIXED_NAME: ClassVar[str] = "x_d"
    #: The JSON key of :attr:`target`: what the analysis it holds is of.
    ANALYSIS_KEY: ClassVar[str] = "xd_analysis"

    arm: PlanarArm
    xd: np.ndarray
    grid: WorkspaceGrid
    settings: SweepSettings
    measures: dict
    counts: dict
    target: TargetAnalysis | dict
    key: str
    elapsed: float
    version: str
    parameters: dict = field(default_factory=dict, repr=False)
    records: dict = field(default_factory=dict, repr=False)
    run: RunRecord | None = field(default=None, repr=False)

    @property
    def x(self) -> np.ndarray:
        """The initial positions, shape ``(N, 2)``."""
        return self.grid.x

    @property
    def fixed_position(self) -> tuple[np.ndarray, str]:
        """The position all samples share, and its symbol (LaTeX): here ``x_d``."""
        return self.xd, r"$\mathbf{x}_d$"

    @property
    def cases(self) -> tuple[str, ...]:
        """The failure cases: ``"any"``, then ``"1"`` … ``"n"``."""
        return joint_labels(self.arm.n)

    def __len__(self) -> int:
        return len(self.grid)

    def __repr__(self) -> str:
        """One line of what the result is: never its arrays, so as long at any grid size.

        The arm's links, the fixed position, the grid, the settings (``configs``
        and ``n_points``, the others where they differ from the defaults) and the
        means of the measures for a failure of any joint.

        Examples
        --------
        >>> from fttools import PlanarArm, paper
        >>> from fttools.analysis.grid import workspace_grid
        >>> from fttools.analysis.sweep import sweep
        >>> arm = PlanarArm(paper.LINKS)
        >>> grid = workspace_grid(arm, 12).subset([10, 20])
        >>> sweep(arm, paper.XD, grid=grid, configs=2, n_points=5)  # doctest: +ELLIPSIS
        <SweepResult links=[1.0, 1.0, 1.0] x_d=[1.5, 1.5] grid=12x12 (2 samples) configs=2 ...>
        """
        settings, default = self.settings, SweepSettings()
        changed = [
            f"{f.name}={getattr(settings, f.name)!r}"
            for f in fields(SweepSettings)
            if f.name not in ("configs", "n_points")
            and not _same(getattr(settings, f.name), getattr(default, f.name))
        ]
        means = " ".join(f"{k}={v:.3g}" for k, v in self.means()["any"].items())
        return (
            f"<{type(self).__name__} links={_short(self.arm.links)}"
            f" {self.FIXED_NAME}={_short(self.fixed_position[0])}"
            f" grid={self.grid.size}x{self.grid.size} ({len(self)} samples)"
            f" configs={settings.configs} n_points={settings.n_points}"
            + "".join(f" {c}" for c in changed)
            + f"; means (any joint): {means}>"
        )

    def measure(self, name: str, joint="any") -> np.ndarray:
        """One measure per sample for a failure of ``joint`` (from 1) or of ``"any"`` joint.

        Returns
        -------
        numpy.ndarray, shape (N,)
            In percent; NaN where undefined.
        """
        if name not in self.MEASURE_NAMES:
            raise ValueError(
                f"unknown measure {name!r}; choose from {', '.join(self.MEASURE_NAMES)}"
            )
        case = str(joint)
        if case not in self.cases:
            raise ValueError(
                f"joint must be 'any' or a joint number 1..{self.arm.n}, got {joint!r}"
            )
        return self.measures[name][case]

    def image(self, name: str, joint="any") -> np.ndarray:
        """A measure as a ``size × size`` image over the grid (NaN off the samples)."""
        return self.grid.image(self.measure(name, joint))

    def means(self, names=None) -> dict[str, dict[str, float]]:
        """Mean of each measure over the samples where it is defined, per case.

        Returns ``{case: {name: mean}}``; NaN for a measure defined nowhere.
        """
        names = self.MEASURE_NAMES if names is None else tuple(names)
        out = {}
        for case in self.cases:
            row = {}
            for name in names:
                values = self.measure(name, case)
                finite = values[np.isfinite(values)]
                row[name] = float(finite.mean()) if finite.size else float("nan")
            out[case] = row
        return out

    def summary(self, names=None, *, digits: int = 2, latex: bool = False) -> MarkdownTable:
        """The means of :meth:`means` as a table: one row per failure case.

        The columns carry :func:`~fttools.analysis.measures.measure_label`: a convergence
        measure over the whole trajectory is marked ``^w`` (``latex=True``: the book's
        symbols, e.g. ``$\\mathcal{F}^{w}_{avg}$``).

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm, paper
        >>> from fttools.analysis.grid import workspace_grid
        >>> from fttools.analysis.sweep import sweep
        >>> arm = PlanarArm(paper.LINKS)
        >>> grid = workspace_grid(arm, 12).subset([10, 20])
        >>> result = sweep(arm, paper.XD, grid=grid, configs=2, n_points=5)
        >>> print(result.summary(["Ravg"]).to_markdown().splitlines()[0])
        | failure | Ravg |
        """
        names = self.MEASURE_NAMES if names is None else tuple(names)
        means = self.means(names)
        rows = [
            ["arbitrary" if case == "any" else f"joint {case}", *(means[case][m] for m in names)]
            for case in self.cases
        ]
        # A convergence measure over the whole trajectory is marked (measure_label).
        base = self.settings.convergence_base
        header = ["failure", *(measure_label(m, base, latex=latex) for m in names)]
        return markdown_table(header, rows, ["{}"] + [f"{{:.{digits}f}}"] * len(names))

    def to_dict(self) -> dict:
        """JSON-ready, the layout of ``fttools sweep --json`` that every grid result shares.

        The grid, the settings, every measure per case (NaN → ``None``), the counts
        behind them per sample (``configurations``, ``valid_configurations``, and per
        joint from 1 ``brute_force_checks`` and ``time_checks``), the analysis of the
        fixed position under :attr:`ANALYSIS_KEY`, the fttools version and the key.
        """
        per_joint = {
            name: {str(j + 1): self.counts[count][:, j].tolist() for j in range(self.arm.n)}
            for name, count in (("brute_force_checks", "brute_force"),
                                ("time_checks", "time_checks"))
        }  # fmt: skip
        return {
            "xd": self.xd.tolist(),
            "links": self.arm.links.tolist(),
            "task": self.arm.task,
            "samples": len(self),
            "x": self.x.tolist(),
            "grid": self.grid.to_dict(),
            "settings": self.settings.to_dict(),
            "measures": {
                name: {case: _listed(self.measures[name][case]) for case in self.cases}
                for name in self.MEASURE_NAMES
            },
            "configurations": np.asarray(self.counts["configurations"]).tolist(),
            "valid_configurations": np.asarray(self.counts["valid"]).tolist(),
            **per_joint,
            self.ANALYSIS_KEY: self.target.summary_dict()
            if isinstance(self.target, TargetAnalysis)
            else self.target,
            "fttools_version": self.version,
            "key": self.key,
        }

    # ----------------------------------------------------------------- files
    def save(self, path) -> Path:
        """Save to a compressed ``.npz`` file (atomically), parameters and version inside."""
        path = Path(path)
        arrays = {
            "x": self.grid.x,
            "index": self.grid.index,
            "measures": np.stack(
                [
                    np.stack([self.measures[m][c] for c in self.cases], -1)
                    for m in self.MEASURE_NAMES
                ],
                0,
            ),
            **{k: self.counts[k] for k in self.COUNT_NAMES},
            **{f"{RECORDS_PREFIX}{k}": v for k, v in self.records.items()},
        }
        meta = {
            "kind": self.KIND,
            "parameters": self.parameters,
            "grid": {**self.grid.to_dict(), "excluded": self.grid.excluded},
            "target": self.target.to_dict()
            if isinstance(self.target, TargetAnalysis)
            else self.target,
            "elapsed": self.elapsed,
            "version": self.version,
        }
        store.save_arrays(path, self.key, arrays, meta)
        return path

    @classmethod
    def load(cls, path):
        """Load a result saved by :meth:`save`; ``ValueError`` if the file is not one."""
        key, meta, arrays = store.read_arrays(Path(path))
        if meta.get("kind") != cls.KIND:
            raise ValueError(f"{path} is not an {cls.KIND.replace('.', ' ')} result")
        return cls.from_file(key, meta, arrays)

    @classmethod
    def from_file(cls, key: str, meta: dict, arrays: dict, run: RunRecord | None = None):
        """The result a file holds, from its key, metadata and arrays (``store.read_arrays``).

        ``run`` is the :class:`~fttools.analysis.chunked.RunRecord` of the call that loaded it.
        """
        p = json.loads(json.dumps(meta["parameters"]))  # a copy, never shared with meta
        grid = WorkspaceGrid.from_dict(meta["grid"], arrays["x"], arrays["index"])
        return cls(
            arm=PlanarArm(
                p["links"],
                task=p.get("task", "position"),
                orientation_scale=p.get("orientation_scale", 1.0),
            ),
            **cls.positions_from(p, grid),
            grid=grid,
            settings=SweepSettings.from_dict(p["settings"]),
            measures=cls.measures_from(arrays["measures"], len(p["links"])),
            counts={k: cls.count_from(arrays, k) for k in cls.COUNT_NAMES},
            records={
                k[len(RECORDS_PREFIX) :]: v
                for k, v in arrays.items()
                if k.startswith(RECORDS_PREFIX)
            },
            target=cls.target_from(meta["target"]),
            key=key,
            elapsed=float(meta["elapsed"]),
            version=str(meta["version"]),
            parameters=meta["parameters"],
            run=run,
        )

    @staticmethod
    def target_from(data: dict) -> TargetAnalysis | dict:
        """The ``target`` a file holds: the analysis of ``x_d``, rebuilt where the file has it.

        A file saved before the analysis was kept holds its summary (degrees), which
        stays a dict; so does the summary of an initial sweep's candidates.
        """
        if all(k in data for k in TargetAnalysis.EXACT_KEYS):
            return TargetAnalysis.from_dict(data)
        return data

    #: Counts added to the file format later, and the count whose shape they take when a
    #: file saved before them is loaded (as zeros: nothing of theirs was computed then).
    ADDED_COUNTS: ClassVar[dict[str, str]] = {"time_checks": "brute_force"}

    @classmethod
    def count_from(cls, arrays: dict, name: str) -> np.ndarray:
        """Count ``name`` of a file's arrays (zeros for a count the file predates)."""
        if name not in arrays and name in cls.ADDED_COUNTS:
            return np.zeros_like(arrays[cls.ADDED_COUNTS[name]])
        return arrays[name]

    @classmethod
    def positions_from(cls, parameters: dict, grid: WorkspaceGrid) -> dict:
        """The result's fields that name its fixed position, from its saved parameters."""
        return {"xd": np.array(parameters["xd"])}

    @staticmethod
    def records_from(arrays: dict) -> dict:
        """The findings among ``arrays``: those named ``records_*``, without the prefix."""
        n = len(RECORDS_PREFIX)
        return {k[n:]: v for k, v in arrays.items() if k.startswith(RECORDS_PREFIX)}

    @classmethod
    def measures_from(cls, stacked, n_joints: int) -> dict:
        """``measures[name][case]`` from arrays of shape ``(N, n + 1)`` per name.

        ``stacked`` is either the file's array of shape ``(names, N, n + 1)`` or a
        dict ``{name: (N, n + 1)}`` as the chunks return it.
        """
        cases = joint_labels(n_joints)
        if isinstance(stacked, dict):
            stacked = [stacked[m] for m in cls.MEASURE_NAMES]
        return {
            m: {c: stacked[k][:, j] for j, c in enumerate(cases)}
            for k, m in enumerate(cls.MEASURE_NAMES)
        }

    def plot(self, *args, **kwargs):
        """Panels of workspace maps of the measures, by default the paper's Fig. 4 (§V).

        Delegates to :func:`fttools.plotting.plot_workspace_measures`, with this result.

        Parameters
        ----------
        *args, **kwargs
            ``names`` (default R100, F100, Ravg, Rsens), ``joint`` (default ``"any"``),
            ``ncols``, ``figsize``: those of
            :func:`~fttools.plotting.plot_workspace_measures`.

        Returns
        -------
        matplotlib.figure.Figure

        Examples
        --------
        >>> from fttools import PlanarArm, paper
        >>> from fttools.analysis.grid import workspace_grid
        >>> from fttools.analysis.sweep import sweep
        >>> arm = PlanarArm(paper.LINKS)
        >>> grid = workspace_grid(arm, 12).subset([10, 20])
        >>> fig = sweep(arm, paper.XD, grid=grid, configs=2, n_points=5).plot(["Ravg", "Favg"])
        >>> len(fig.axes)  # two maps and their shared colour bar
        3
        """
        from fttools.plotting import plot_workspace_measures

        return plot_workspace_measures(self, *args, **kwargs)
