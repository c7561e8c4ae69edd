"""The workspace analysis of §V: every initial position, every configuration, every joint.

For a desired position ``x_d`` the analysis needs, once, the boxes ``B_xd`` and
the sink range of every joint (:func:`~fttools.analysis.target.analyse_target`). Then,
for every initial position ``x_i`` of a grid over the workspace
(:func:`~fttools.analysis.grid.workspace_grid`), the procedure of §V at every point of
its nominal trajectories (:mod:`fttools.analysis.procedure`) gives the six measures
(:mod:`fttools.analysis.measures`) per sample and failure case: :func:`evaluate_samples`
for some samples in one batch, :func:`sweep` for a whole grid — in chunks, on any
executor (local processes or a Dask cluster), saved and resumed
(:mod:`fttools.analysis.chunked`) — returning a :class:`SweepResult`.

:func:`analyse_grid` is the driver both :func:`sweep` and the truth
(:func:`fttools.analysis.truth.truth_sweep`) run on: it checks the inputs, keys the
result by everything that determines it and runs the chunks.

This module also offers, for convenience, the names of the modules it builds
on: :class:`~fttools.analysis.grid.WorkspaceGrid`, :func:`~fttools.analysis.grid.workspace_grid`,
:class:`~fttools.analysis.target.TargetAnalysis`, :func:`~fttools.analysis.target.analyse_target`,
:class:`~fttools.analysis.procedure.SweepSettings` and :data:`~fttools.analysis.procedure.RANGE_TOL`.

References
----------
Goel, Maciejewski & Balakrishnan, §V (procedure, pseudocode, measures, Fig. 4).
"""

from __future__ import annotations

import os
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fttools import paper
from fttools.analysis.chunked import DEFAULT_CHUNK_SIZE, RunOptions, run_chunks
from fttools.analysis.grid import WorkspaceGrid, workspace_grid
from fttools.analysis.procedure import RANGE_TOL, SweepSettings, procedure_flags, sample_measures
from fttools.analysis.results import GridResult
from fttools.analysis.target import TargetAnalysis, analyse_target
from fttools.errors import MemoryLimitError
from fttools.model.arm import PlanarArm
from fttools.util import store
from fttools.util.store import StaleResultWarning
from fttools.util.validation import as_int

__all__ = [
    "MEMORY_FRACTION",
    "PAPER_GRID_SIZE",
    "RANGE_TOL",
    "MemoryEstimate",
    "StaleResultWarning",
    "SweepResult",
    "SweepSettings",
    "TargetAnalysis",
    "WorkspaceGrid",
    "analyse_grid",
    "analyse_target",
    "check_memory",
    "check_sweep_arm",
    "evaluate_samples",
    "grid_parameters",
    "memory_budget",
    "memory_estimate",
    "sweep",
    "sweep_settings",
    "workspace_grid",
]

#: Grid size that gives the paper's 2032 samples for the unit arm (``fttools.paper.GRID_SIZE``).
PAPER_GRID_SIZE = paper.GRID_SIZE

# ------------------------------------------------------------------ the memory a sweep needs
#: Bytes per point of the ``size × size`` square while the grid is built: 95 measured
#: (peak resident memory at 2000 and 4000 points per side), rounded up.
BYTES_PER_GRID_POINT = 128
#: Bytes per point of a nominal trajectory while a chunk is evaluated: 125 measured (peak
#: resident memory of 128 samples of the paper's case at 48 and 192 configurations, 51 and
#: 201 points), doubled for the brute-force simulations and the measures' temporaries.
BYTES_PER_TRAJECTORY_POINT = 256
#: Bytes per sample of the finished result: the chunks' arrays and their concatenation
#: (2 × 256), the grid, and the JSON document of ``fttools sweep --json`` (about 1000).
BYTES_PER_SAMPLE = 2048
#: Self-motion manifolds of one position of a 3R arm, at most (§III): the configurations
#: of an initial position are ``configs`` per manifold.
MAX_MANIFOLDS = 2
#: The share of this machine's memory a sweep may plan to use: the estimate is good to a
#: factor of two, and the rest belongs to the system and other programs.
MEMORY_FRACTION = 0.5


def _format_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    raise AssertionError  # pragma: no cover


def memory_budget() -> tuple[int, int] | None:
    """``(budget, memory)``: the bytes a sweep may plan to use, and this machine's memory.

    The memory is the physical memory, or a smaller limit of the process's
    control group (a container); the budget is :data:`MEMORY_FRACTION` of it.
    ``None`` where neither can be read (the check is then skipped).
    """
    memory = None
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        pass
    try:  # cgroup v2: "max" or a number of bytes
        text = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if text.isdigit():
            memory = int(text) if memory is None else min(memory, int(text))
    except OSError:
        pass
    if not memory or memory <= 0:
        return None
    return int(MEMORY_FRACTION * memory), int(memory)


@dataclass(frozen=True)
class MemoryEstimate:
    """The memory a sweep would need, estimated before it starts, in bytes.

    Attributes
    ----------
    grid : int
        Building the grid of initial positions (0 for a grid passed in).
    chunks : int
        The chunks evaluated at once: ``min(chunk_size, samples)`` initial
        positions, each with up to ``2 × configs`` trajectories of ``points``
        points, on every local worker.
    result : int
        The finished result, its file and its JSON document.
    samples : int
        The initial positions (for a grid size: an upper bound, π/4 of the square).
    """

    grid: int
    chunks: int
    result: int
    samples: int

    @property
    def total(self) -> int:
        return self.grid + self.chunks + self.result


def memory_estimate(
    arm: PlanarArm,
    grid: int | WorkspaceGrid,
    settings: SweepSettings,
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    workers: int = 1,
) -> MemoryEstimate:
    """The memory a sweep of ``grid`` with ``settings`` would need (§V), without running it.

    The constants above are measured peaks (``BYTES_PER_*``), so the estimate is
    good to about a factor of two: enough to refuse a grid or a discretisation
    that cannot fit, before any of it is computed.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.analysis.workspace import SweepSettings, memory_estimate
    >>> estimate = memory_estimate(PlanarArm(), 52, SweepSettings())
    >>> estimate.total < 1e9
    True
    >>> memory_estimate(PlanarArm(), 100_000, SweepSettings()).grid > 1e12
    True
    """
    if isinstance(grid, WorkspaceGrid):
        grid_bytes, samples = 0, len(grid)
    else:
        size = as_int(grid, "grid size", minimum=2)
        grid_bytes, samples = size * size * BYTES_PER_GRID_POINT, int(np.pi / 4 * size * size)
    per_chunk = min(chunk_size, max(samples, 1)) * MAX_MANIFOLDS * settings.configs
    chunk_bytes = per_chunk * settings.points * BYTES_PER_TRAJECTORY_POINT * workers
    return MemoryEstimate(
        grid=int(grid_bytes),
        chunks=int(chunk_bytes),
        result=int(samples * BYTES_PER_SAMPLE),
        samples=samples,
    )


def check_memory(
    arm: PlanarArm,
    grid: int | WorkspaceGrid,
    settings: SweepSettings,
    *,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    workers: int = 1,
) -> MemoryEstimate:
    """The :func:`memory_estimate`, or ``MemoryLimitError`` if it exceeds :func:`memory_budget`.

    :func:`sweep` calls it before it builds the grid; the error names the
    parameter that asks for the memory (the grid size, or the configurations and
    points per trajectory) and the estimate.

    Raises
    ------
    MemoryLimitError
        A ``ValueError``: the sweep would need more than :data:`MEMORY_FRACTION`
        of this machine's memory.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.analysis.workspace import SweepSettings, check_memory
    >>> check_memory(PlanarArm(), 100_000, SweepSettings())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    fttools.errors.MemoryLimitError: grid=100000: the sweep would need about ... of memory...
    """
    estimate = memory_estimate(arm, grid, settings, chunk_size=chunk_size, workers=workers)
    budget = memory_budget()
    if budget is None or estimate.total <= budget[0]:
        return estimate
    limit, memory = budget
    share = f"{MEMORY_FRACTION:.0%} of this machine's {_format_bytes(memory)}"
    need = _format_bytes(estimate.total)
    if estimate.chunks > estimate.grid + estimate.result:
        parameters = {"configs": settings.configs, "points": settings.points}
        per = f"{min(chunk_size, max(estimate.samples, 1))} initial positions per chunk" + (
            f" on each of {workers} workers" if workers > 1 else ""
        )
        advice = "use fewer configurations or points per trajectory"
    else:
        parameters = {"grid": grid if not isinstance(grid, WorkspaceGrid) else grid.size}
        per = f"up to {estimate.samples} initial positions"
        advice = "use a smaller grid"
    raise MemoryLimitError(
        parameters,
        f"the sweep would need about {need} of memory ({per}), more than its budget of "
        f"{_format_bytes(limit)} ({share}); {advice}",
    )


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
        From :func:`~fttools.analysis.target.analyse_target` for the same ``arm`` and ``xd``.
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
    return sample_measures(procedure_flags(arm, xd, x, target, settings), settings)


class SweepResult(GridResult):
    """The six measures over the workspace for one desired position (§V, Fig. 4).

    A :class:`~fttools.analysis.results.GridResult` (``measure``, ``image``, ``means``,
    ``summary``, ``save``, ``load``) whose counts are
    ``configurations`` and ``valid`` (shape ``(N,)``: configurations per
    sample, and those with a singularity-free nominal trajectory) and
    ``brute_force`` and ``brute_force_failed`` (shape ``(N, n)``: brute-force
    simulations per sample and joint, and those that missed ``x_d``), also
    offered as attributes, and ``time_checks`` (shape ``(N, n)``: the
    simulations a time budget added, :attr:`SweepSettings.time_budget`).
    """

    KIND = "fttools.sweep"
    COUNT_NAMES = ("configurations", "valid", "brute_force", "brute_force_failed", "time_checks")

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
        out["time_checks"] = {
            str(j + 1): self.counts["time_checks"][:, j].tolist() for j in range(self.arm.n)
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
        Show a progress bar on stderr: the analysis of ``x_d`` (unless
        ``target`` is given) as a first step, then the chunks.

    Returns
    -------
    SweepResult
        Its ``run`` (:class:`~fttools.analysis.chunked.RunRecord`) says whether this call
        computed it, resumed it from saved chunks or loaded it from ``cache``,
        and how long that took; ``elapsed`` is the original computation's time.

    Raises
    ------
    ValueError
        Bad parameters, an arm that is not a planar 3R arm with the position
        task, or an unreachable or singular ``x_d`` (``UnreachableTargetError``,
        ``SingularConfigurationError``); a sweep that would need more than
        :data:`MEMORY_FRACTION` of this machine's memory (``MemoryLimitError``,
        checked before anything is computed, :func:`check_memory`); workers
        started from a script's unguarded top level (``MissingMainGuardError``,
        :func:`~fttools.analysis.chunked.require_main_guard`).
    TypeError
        ``settings`` that is not a :class:`SweepSettings`, ``target`` that is
        not a :class:`TargetAnalysis`.

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §V.

    Examples
    --------
    A few samples of the paper's grid, with a coarse discretisation; the
    analysis of ``x_d`` is done once and shared by two readings of F:

    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.analysis.workspace import analyse_target, sweep, workspace_grid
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
    version and a digest of its code (:func:`fttools.util.store.code_digest`).
    """
    from fttools import __version__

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


def sweep_settings(settings: SweepSettings | None, options: dict) -> SweepSettings:
    """The settings of a grid analysis: ``settings``, or its fields given as keyword ``options``.

    Raises ``ValueError`` if both are given, ``TypeError`` if ``settings`` is not a
    :class:`SweepSettings`.
    """
    if settings is None:
        return SweepSettings(**options)
    if options:
        raise ValueError(f"pass either settings or its fields, not both ({', '.join(options)})")
    if not isinstance(settings, SweepSettings):
        raise TypeError(
            f"settings must be a SweepSettings (or pass its fields as keywords), "
            f"got {type(settings).__name__} {settings!r}"
        )
    return settings


def check_sweep_arm(arm: PlanarArm) -> None:
    """``ValueError`` unless ``arm`` is a planar 3R arm with the position task (as §V needs)."""
    if arm.task != "position" or arm.n != 3:
        raise ValueError(
            f"the workspace sweep needs a planar 3R arm with the position task "
            f"(n = {arm.n}, task = {arm.task!r})"
        )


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

    The driver of :func:`sweep` and :func:`~fttools.analysis.truth.truth_sweep`: checks the
    inputs as :func:`sweep` documents them (``**options`` are fields of
    :class:`~fttools.analysis.procedure.SweepSettings`, an alternative to ``settings``),
    keys the result by :func:`grid_parameters` (with ``analysis`` naming the
    kind, ``None`` for the sweep) and runs the chunks as ``run`` says
    (:func:`~fttools.analysis.chunked.run_chunks`). ``evaluate`` must be a module-level
    function returning, per chunk, the measures of ``result_type.MEASURE_NAMES``
    (shape ``(N, n + 1)``), its counts and any ``records_*``.
    """
    run = RunOptions() if run is None else run
    settings = sweep_settings(settings, options)
    if target is not None and not isinstance(target, TargetAnalysis):
        raise TypeError(
            f"target must be a TargetAnalysis from analyse_target, got {type(target).__name__}"
        )
    check_sweep_arm(arm)
    xd = arm.check_reachable(xd, "x_d")
    if xd.shape != (2,):
        raise ValueError(f"x_d must be one position of shape (2,), got shape {xd.shape}")
    # Before the grid is built: a grid too large for memory fails here, not in numpy.
    local_workers = run.workers if run.scheduler is None and run.executor is None else 1
    check_memory(arm, grid, settings, chunk_size=run.chunk_size, workers=local_workers)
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

    def finish(arrays, context, key, elapsed, record):
        from fttools import __version__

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
            run=record,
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
        prepare_step="analysing x_d" if target is None else None,
    )
