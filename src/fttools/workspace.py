"""The workspace analysis of §V: every initial position, every configuration, every joint.

For a desired position ``x_d`` the analysis needs, once, the boxes ``B_xd`` and
the sink range of every joint (:func:`~fttools.target.analyse_target`). Then,
for every initial position ``x_i`` of a grid over the workspace
(:func:`~fttools.grid.workspace_grid`), the procedure of §V at every point of
its nominal trajectories (:mod:`fttools.procedure`) gives the six measures
(:mod:`fttools.measures`) per sample and failure case: :func:`evaluate_samples`
for some samples in one batch, :func:`sweep` for a whole grid — in chunks, on any
executor (local processes or a Dask cluster), saved and resumed
(:mod:`fttools.chunked`) — returning a :class:`SweepResult`.

:func:`analyse_grid` is the driver both :func:`sweep` and the truth
(:func:`fttools.truth.truth_sweep`) run on: it checks the inputs, keys the
result by everything that determines it and runs the chunks.

This module also offers, for convenience, the names of the modules it builds
on: :class:`~fttools.grid.WorkspaceGrid`, :func:`~fttools.grid.workspace_grid`,
:class:`~fttools.target.TargetAnalysis`, :func:`~fttools.target.analyse_target`,
:class:`~fttools.procedure.SweepSettings` and :data:`~fttools.procedure.RANGE_TOL`.

References
----------
Goel, Maciejewski & Balakrishnan, §V (procedure, pseudocode, measures, Fig. 4).
"""

from __future__ import annotations

from concurrent.futures import Executor
from pathlib import Path

import numpy as np

from . import paper, store
from .arm import PlanarArm
from .chunked import DEFAULT_CHUNK_SIZE, RunOptions, run_chunks
from .grid import WorkspaceGrid, workspace_grid
from .procedure import RANGE_TOL, SweepSettings, case_measures, procedure_flags
from .results import GridResult
from .store import StaleResultWarning
from .target import TargetAnalysis, analyse_target

__all__ = [
    "PAPER_GRID_SIZE",
    "RANGE_TOL",
    "StaleResultWarning",
    "SweepResult",
    "SweepSettings",
    "TargetAnalysis",
    "WorkspaceGrid",
    "analyse_grid",
    "analyse_target",
    "evaluate_samples",
    "grid_parameters",
    "sweep",
    "workspace_grid",
]

#: Grid size that gives the paper's 2032 samples for the unit arm (``fttools.paper.GRID_SIZE``).
PAPER_GRID_SIZE = paper.GRID_SIZE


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
        From :func:`~fttools.target.analyse_target` for the same ``arm`` and ``xd``.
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
    flags = procedure_flags(arm, xd, x, target, settings)
    out = case_measures(flags, flags.reach, flags.converge, settings)
    out["configurations"] = flags.configurations
    out["valid"] = flags.valid
    out["brute_force"] = flags.per_sample(flags.check)
    out["brute_force_failed"] = flags.per_sample(flags.check & ~flags.converge)
    return out


class SweepResult(GridResult):
    """The six measures over the workspace for one desired position (§V, Fig. 4).

    A :class:`~fttools.results.GridResult` (``measure``, ``image``, ``means``,
    ``summary``, ``save``, ``load``) whose counts are
    ``configurations`` and ``valid`` (shape ``(N,)``: configurations per
    sample, and those with a singularity-free nominal trajectory) and
    ``brute_force`` and ``brute_force_failed`` (shape ``(N, n)``: brute-force
    simulations per sample and joint, and those that missed ``x_d``), also
    offered as attributes.
    """

    KIND = "fttools.sweep"
    COUNT_NAMES = ("configurations", "valid", "brute_force", "brute_force_failed")

    @property
    def configurations(self) -> np.ndarray:
        return self.counts["configurations"]

    @property
    def valid(self) -> np.ndarray:
        return self.counts["valid"]

    @property
    def brute_force(self) -> np.ndarray:
        return self.counts["brute_force"]

    @property
    def brute_force_failed(self) -> np.ndarray:
        return self.counts["brute_force_failed"]

    def to_dict(self) -> dict:
        """The JSON contract of ``fttools sweep --json`` (NaN → ``None``)."""
        out = super().to_dict()
        target = out.pop("target")
        version, key = out.pop("fttools_version"), out.pop("key")
        out["configurations"] = self.configurations.tolist()
        out["valid_configurations"] = self.valid.tolist()
        out["brute_force_checks"] = {
            str(j + 1): self.brute_force[:, j].tolist() for j in range(self.arm.n)
        }
        out.update(target=target, fttools_version=version, key=key)
        return out


def sweep(
    arm: PlanarArm,
    xd,
    *,
    grid: int | WorkspaceGrid = paper.GRID_SIZE,
    settings: SweepSettings | None = None,
    target: TargetAnalysis | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    executor: Executor | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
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
    >>> from fttools import PlanarArm, paper
    >>> from fttools.workspace import analyse_target, sweep, workspace_grid
    >>> arm = PlanarArm(paper.LINKS)
    >>> target = analyse_target(arm, paper.XD)
    >>> grid = workspace_grid(arm).subset([0, 1000, 2000])
    >>> result = sweep(arm, paper.XD, grid=grid, configs=4, points=11, target=target)
    >>> result.measure("Ravg").shape
    (3,)
    >>> whole = sweep(arm, paper.XD, grid=grid, configs=4, points=11, target=target,
    ...               convergence_base="trajectory")
    >>> bool(np.all(whole.measure("Favg") <= whole.measure("Ravg")))
    True
    """
    return analyse_grid(
        evaluate_samples,
        SweepResult,
        arm,
        xd,
        run=RunOptions(workers, scheduler, executor, chunk_size, cache, progress),
        grid=grid,
        settings=settings,
        target=target,
        **options,
    )


def grid_parameters(arm, xd, grid, settings, target=None, analysis=None) -> dict:
    """Everything that determines a grid analysis, JSON-ready: the key of its result files.

    The arm, ``x_d``, the grid and its samples (by value: a subset of a grid is
    another analysis), the settings, an analysis of ``x_d`` passed in (one
    computed inside follows from the rest), the kind of analysis, the fttools
    version and a digest of its code (:func:`fttools.store.code_digest`).
    """
    from . import __version__

    parameters = {
        "links": arm.links.tolist(),
        "task": arm.task,
        "xd": np.asarray(xd, dtype=np.float64).tolist(),
        "grid": {**grid.to_dict(), "samples": len(grid)},
        "samples_digest": store.parameters_key({"x": grid.x.tolist()}),
        "settings": settings.to_dict(),
        "target_digest": None if target is None else store.parameters_key(target.to_dict()),
        "fttools": __version__,
        "code": store.code_digest(),
    }
    if analysis is not None:
        parameters["analysis"] = analysis
    return parameters


def _evaluate_chunk(x, evaluate, arm, xd, target, settings):
    # Module level, so that worker processes can unpickle it.
    return evaluate(arm, xd, x, target, settings)


def analyse_grid(
    evaluate,
    result_type: type[GridResult],
    arm: PlanarArm,
    xd,
    *,
    analysis: str | None = None,
    run: RunOptions | None = None,
    grid: int | WorkspaceGrid = paper.GRID_SIZE,
    settings: SweepSettings | None = None,
    target: TargetAnalysis | None = None,
    **options,
) -> GridResult:
    """Run ``evaluate(arm, xd, x, target, settings)`` over a grid and collect a ``result_type``.

    The driver of :func:`sweep` and :func:`~fttools.truth.truth_sweep`: checks the
    inputs as :func:`sweep` documents them (``**options`` are fields of
    :class:`~fttools.procedure.SweepSettings`, an alternative to ``settings``),
    keys the result by :func:`grid_parameters` (with ``analysis`` naming the
    kind, ``None`` for the sweep) and runs the chunks as ``run`` says
    (:func:`~fttools.chunked.run_chunks`). ``evaluate`` must be a module-level
    function returning, per chunk, the measures of ``result_type.MEASURE_NAMES``
    (shape ``(N, n + 1)``), its counts and any ``records_*``.
    """
    run = RunOptions() if run is None else run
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
    if target is not None:
        target.check_matches(arm, xd, zero_band=settings.zero_band, law=settings.law)
    parameters = grid_parameters(arm, xd, grid, settings, target, analysis)

    def prepare(ex):
        analysed = target
        if analysed is None:
            analysed = analyse_target(
                arm, xd, law=settings.law, zero_band=settings.zero_band, executor=ex
            )
        return (evaluate, arm, xd, analysed, settings)

    def finish(arrays, context, key, elapsed):
        from . import __version__

        return result_type(
            arm=arm,
            xd=np.array(xd),
            grid=grid,
            settings=settings,
            measures=result_type.measures_from(arrays, arm.n),
            counts={k: arrays[k] for k in result_type.COUNT_NAMES},
            records=result_type.records_from(arrays),
            target=context[3].to_dict(),
            key=key,
            elapsed=elapsed,
            version=__version__,
            parameters=parameters,
        )

    return run_chunks(
        _evaluate_chunk,
        grid.x,
        parameters=parameters,
        prefix=result_type.KIND.removeprefix("fttools."),
        prepare=prepare,
        finish=finish,
        load=result_type.from_file,
        run=run,
    )
