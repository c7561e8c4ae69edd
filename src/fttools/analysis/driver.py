"""The one grid driver: every grid analysis of §V runs on it, each giving only what differs.

The sweep over initial positions for one ``x_d`` (:func:`fttools.analysis.sweep.sweep`),
the truth beside it (:func:`fttools.analysis.truth.truth_sweep`) and the sweep over
candidate targets from one ``x_i`` (:func:`fttools.analysis.initial.initial_sweep`)
all evaluate a function on chunks of a grid of positions. What they share is here:

* the settings and the run options, taken once at the boundary
  (:func:`grid_options`: objects, or their fields as keywords);
* the memory check before the grid is built (:func:`~fttools.analysis.memory.check_memory`);
* the grid (:func:`~fttools.analysis.grid.workspace_grid`);
* the key of the result (:func:`grid_parameters`: everything that determines
  it, the fttools version and the digest of its code, so that a cached result
  is never stale);
* the chunks, executors, cache, resume and progress bar
  (:func:`~fttools.analysis.chunked.run_chunks`);
* the result, built from the joined chunks.

What differs is a :class:`GridAnalysis`: the per-chunk evaluation, the
parameters that key the cache, the preparation (the analysis of ``x_d``, or the
candidates' sink ranges), the result class and its own fields. Its inputs are
checked once, by the entry point that makes it; the chunks check nothing again.

References
----------
Goel, Maciejewski & Balakrishnan, §V (the grid, the procedure, "an analogous procedure").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from fttools.analysis.chunked import (
    AUTO,
    DEFAULT_CHUNK_SIZE,
    RunOptions,
    choose_workers,
    require_main_guard,
    run_chunks,
)
from fttools.analysis.grid import WorkspaceGrid, workspace_grid
from fttools.analysis.memory import check_memory, memory_estimate
from fttools.analysis.results import GridResult
from fttools.analysis.settings import SweepSettings, sweep_settings
from fttools.errors import MissingMainGuardError
from fttools.model.arm import PlanarArm
from fttools.util import store

__all__ = ["GridAnalysis", "grid_options", "grid_parameters", "resolve_workers", "run_grid"]


@dataclass(frozen=True)
class GridAnalysis:
    """What one kind of grid analysis gives the driver (:func:`run_grid`).

    Attributes
    ----------
    result_type : type of GridResult
        The result (:class:`~fttools.analysis.results.GridResult`); its
        ``KIND`` names the files.
    evaluate : callable
        ``evaluate(x, *context) -> dict of numpy.ndarray`` for a chunk ``x``
        (shape ``(N, 2)``) of the grid's positions: the measures of
        ``result_type.MEASURE_NAMES`` (shape ``(N, n + 1)``), its counts and any
        ``records_*``. A module-level function (it is sent to worker
        processes); its inputs were checked before the chunks, so it checks
        nothing again.
    keys : dict
        What determines the result besides the arm, the grid, the settings and
        the code (JSON-ready): the fixed position, an analysis passed in, the
        kind of analysis. With them it keys the result files.
    prepare : callable
        ``prepare(executor, grid) -> context``: run once before the chunks (the
        analysis of ``x_d``, the sink ranges of the candidates), on the executor
        the chunks run on.
    fields : callable
        ``fields(context, grid) -> dict``: the result's own fields (its fixed
        position, the summary of its target analysis).
    prepare_step : str, optional
        If ``prepare`` does real work, its name for the progress bar.
    chunk_size : int
        Positions per chunk unless the run options give one.
    work_per_sample : float, optional
        The work of one sample in nominal trajectories of the sweep, for
        ``workers="auto"`` (:func:`~fttools.analysis.chunked.choose_workers`);
        default: the sweep's own, the settings' configurations per manifold.
    """

    result_type: type[GridResult]
    evaluate: Callable[..., dict[str, np.ndarray]]
    keys: dict
    prepare: Callable[[Executor | None, WorkspaceGrid], tuple]
    fields: Callable[[tuple, WorkspaceGrid], dict]
    prepare_step: str | None = None
    chunk_size: int = DEFAULT_CHUNK_SIZE
    work_per_sample: float | None = None


def grid_options(
    settings: SweepSettings | None, run: RunOptions | None, options: dict, *, caller=None
) -> tuple[SweepSettings, RunOptions]:
    """The settings and the run options of a grid analysis, checked once.

    Each is given as an object (``settings=``, ``run=``) or as its fields
    among the keyword ``options`` (``configs=8``, ``workers=2``), not both.
    ``caller``, the public function the options were passed to, is named in the
    ``TypeError`` for an unknown keyword, with its keywords and both objects' fields.

    Raises
    ------
    ValueError
        An object and its fields both given (naming the clash), or a bad field.
    TypeError
        ``settings`` not a :class:`~fttools.analysis.settings.SweepSettings`,
        ``run`` not a :class:`~fttools.analysis.chunked.RunOptions`, or an
        unknown keyword (naming ``caller`` and the valid keywords).

    Examples
    --------
    >>> from fttools.analysis.chunked import RunOptions
    >>> from fttools.analysis.driver import grid_options
    >>> settings, run = grid_options(None, None, {"configs": 4, "workers": 2})
    >>> settings.configs, run.workers
    (4, 2)
    >>> grid_options(None, RunOptions(), {"cache": "results"})
    Traceback (most recent call last):
    ...
    ValueError: pass either run or its fields, not both (cache)
    """
    run, rest = RunOptions.from_keywords(options, run)
    run_fields = [f.name for f in dataclasses.fields(RunOptions)]
    return sweep_settings(settings, rest, caller=caller, accepted=run_fields), run


def grid_parameters(
    arm: PlanarArm, grid: WorkspaceGrid, settings: SweepSettings, keys: dict
) -> dict:
    """Everything that determines a grid analysis, JSON-ready: the key of its result files.

    The arm, the grid and its samples (by value: a subset of a grid is another
    analysis), the settings, the analysis's own ``keys`` (its fixed position, an
    analysis passed in, its kind), the fttools version and a digest of its code
    (:func:`fttools.util.store.code_digest`): a result computed by other code is
    another result.
    """
    from fttools import __version__

    return {
        "links": arm.links.tolist(),
        "task": arm.task,
        # (only a pose has one: the keys of position-task results stay as they were)
        **({"orientation_scale": arm.orientation_scale} if arm.task == "pose" else {}),
        **keys,
        "grid": {**grid.to_dict(), "samples": len(grid)},
        "samples_digest": store.parameters_key({"x": grid.x.tolist()}),
        "settings": settings.to_dict(),
        "fttools": __version__,
        "code": store.code_digest(),
    }


def run_grid(
    analysis: GridAnalysis,
    arm: PlanarArm,
    grid: int | WorkspaceGrid,
    settings: SweepSettings,
    run: RunOptions,
    *,
    orientation: float | None = None,
) -> GridResult:
    """Run ``analysis`` over ``grid``: memory check, grid, key, chunks (cached, resumed), result.

    Parameters
    ----------
    analysis : GridAnalysis
        What differs between the analyses.
    arm : PlanarArm
        Checked by the caller (a planar 3R arm with the position task).
    grid : int or WorkspaceGrid
        Points per side of the grid, or a grid.
    settings : SweepSettings
    run : RunOptions
        From :func:`grid_options`; a chunk size of ``None`` is the analysis's own.
    orientation : float, optional
        The pose task's orientation of the initial poses of an int ``grid`` (the grid
        is built after the memory check).

    Returns
    -------
    GridResult
        Of ``analysis.result_type``, with the :class:`~fttools.analysis.chunked.RunRecord`
        of this call as ``run``.

    Raises
    ------
    ValueError
        A grid with no samples, a bad grid size, a cache that is a file; a run
        that would need more than its share of this machine's memory
        (``MemoryLimitError``, before the grid is built).
    """
    if run.chunk_size is None:
        run = dataclasses.replace(run, chunk_size=analysis.chunk_size)
    run, auto = resolve_workers(run, analysis, arm, grid, settings)
    # Before the grid is built: a grid too large for memory fails here, not in numpy.
    check_memory(arm, grid, settings, chunk_size=run.chunk_size, workers=run.local_workers)
    if not isinstance(grid, WorkspaceGrid):
        grid = workspace_grid(arm, grid, orientation=orientation)
    if len(grid) == 0:
        # A thin annulus can fall between the points of a coarse grid.
        raise ValueError(
            f"grid has no samples: none of its {grid.size} x {grid.size} points lies inside "
            f"the workspace ({arm.inner_radius:.4g} < |x| < {arm.reach:.4g}); take a finer grid"
        )
    parameters = grid_parameters(arm, grid, settings, analysis.keys)
    result_type = analysis.result_type

    def finish(arrays, context, key, elapsed, record):
        from fttools import __version__

        return result_type(
            arm=arm,
            grid=grid,
            settings=settings,
            measures=result_type.measures_from(arrays, arm.n),
            counts={k: arrays[k] for k in result_type.COUNT_NAMES},
            records=result_type.records_from(arrays),
            key=key,
            elapsed=elapsed,
            version=__version__,
            parameters=parameters,
            run=dataclasses.replace(record, auto=auto),
            **analysis.fields(context, grid),
        )

    return run_chunks(
        analysis.evaluate,
        grid.x,
        parameters=parameters,
        prefix=result_type.KIND.removeprefix("fttools."),
        prepare=lambda executor: analysis.prepare(executor, grid),
        finish=finish,
        load=result_type.from_file,
        run=run,
        prepare_step=analysis.prepare_step,
    )


def resolve_workers(
    run: RunOptions,
    analysis: GridAnalysis,
    arm: PlanarArm,
    grid: int | WorkspaceGrid,
    settings: SweepSettings,
) -> tuple[RunOptions, str | None]:
    """``run`` with ``workers="auto"`` resolved for this analysis, and why (``None``: not auto).

    The work is what the driver knows before running: the samples (estimated for a
    grid size, :func:`~fttools.analysis.memory.memory_estimate`) times the
    analysis's ``work_per_sample``; :func:`~fttools.analysis.chunked.choose_workers`
    decides. More than one worker in a script without a main guard would stop the
    run (:func:`~fttools.analysis.chunked.require_main_guard`): auto then takes 1.
    On a scheduler or an executor passed in, auto runs nothing locally.
    """
    if run.workers != AUTO:
        return run, None
    if run.scheduler is not None or run.executor is not None:
        return dataclasses.replace(run, workers=1), None
    samples = len(grid) if isinstance(grid, WorkspaceGrid) else None
    if samples is None:
        samples = memory_estimate(arm, grid, settings, chunk_size=run.chunk_size).samples
    per_sample = analysis.work_per_sample
    work = samples * (settings.configs if per_sample is None else per_sample)
    chunks = -(-samples // run.chunk_size)
    workers, why = choose_workers(work, chunks=chunks)
    if workers > 1:
        try:
            require_main_guard()
        except MissingMainGuardError:
            workers, why = 1, "no main guard in the script"
    return dataclasses.replace(run, workers=workers), why
