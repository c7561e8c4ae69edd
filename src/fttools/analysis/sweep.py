"""The workspace analysis of §V: the six measures at every initial position of a grid (Fig. 4).

For a desired position ``x_d`` the analysis needs, once, the boxes ``B_xd`` and
the sink range of every joint (:func:`~fttools.analysis.target.analyse_target`).
Then, for every initial position ``x_i`` of a grid over the workspace
(:func:`~fttools.analysis.grid.workspace_grid`), the procedure of §V at every
point of its nominal trajectories (:mod:`fttools.analysis.procedure`) gives the
six measures (:mod:`fttools.analysis.measures`) per sample and failure case:
:func:`evaluate_samples` for some samples in one batch, :func:`sweep` for a whole
grid — on the grid driver (:mod:`fttools.analysis.driver`: in chunks, on any
executor, saved and resumed) — returning a :class:`SweepResult`.

:func:`analyse_positions` is what the sweep and the truth
(:func:`fttools.analysis.truth.truth_sweep`) share: a grid of initial positions
for one ``x_d``, its checks and its key; each gives its evaluation and result.

References
----------
Goel, Maciejewski & Balakrishnan, §V (procedure, pseudocode, measures, Fig. 4).
"""

from __future__ import annotations

import numpy as np

from fttools import paper
from fttools.analysis.chunked import DEFAULT_CHUNK_SIZE, RunOptions
from fttools.analysis.driver import GridAnalysis, grid_options, grid_parameters, run_grid
from fttools.analysis.grid import WorkspaceGrid, check_orientation
from fttools.analysis.measures import sample_measures
from fttools.analysis.procedure import procedure_flags
from fttools.analysis.results import GridResult
from fttools.analysis.settings import SweepSettings
from fttools.analysis.target import TargetAnalysis, analyse_target
from fttools.model.arm import ONE_REDUNDANCY, PlanarArm
from fttools.model.checked import check_target
from fttools.util import store

__all__ = [
    "SweepResult",
    "analyse_positions",
    "evaluate_samples",
    "sweep",
    "sweep_parameters",
]


def evaluate_samples(
    arm: PlanarArm, xd, x, target: TargetAnalysis, settings: SweepSettings, *, validate=True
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
    validate : bool, optional
        Check ``target`` against ``arm`` and ``xd``, and ``x`` (default);
        ``False`` for inputs checked already (the grid driver's chunks).

    Returns
    -------
    dict of numpy.ndarray
        ``"<measure>"`` of shape ``(N, n + 1)`` (columns: any joint, joint 1,
        …, joint n) for each of the six measures; ``"configurations"`` and
        ``"valid"`` (configurations, and those whose nominal trajectory is
        free of singularities) of shape ``(N,)``; ``"brute_force"`` and
        ``"brute_force_failed"`` of shape ``(N, n)``: checks simulated per
        joint, and those that did not reach ``x_d``; ``"time_checks"``, shape
        ``(N, n)`` (:func:`~fttools.analysis.measures.sample_measures`).
    """
    flags = procedure_flags(arm, xd, x, target, settings, validate=validate)
    return sample_measures(flags, settings)


class SweepResult(GridResult):
    """The six measures over the workspace for one desired position (§V, Fig. 4).

    A :class:`~fttools.analysis.results.GridResult` (``measure``, ``image``, ``means``,
    ``summary``, ``save``, ``load``) whose counts are
    ``configurations`` and ``valid`` (shape ``(N,)``: configurations per
    sample, and those with a singularity-free nominal trajectory) and
    ``brute_force`` and ``brute_force_failed`` (shape ``(N, n)``: brute-force
    simulations per sample and joint, and those that missed ``x_d``), also
    offered as attributes, and ``time_checks`` (shape ``(N, n)``: the
    simulations a time budget added,
    :attr:`~fttools.analysis.settings.SweepSettings.time_budget`). Its
    :meth:`~fttools.analysis.results.GridResult.to_dict` is the JSON contract of
    ``fttools sweep --json``.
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


def sweep(
    arm: PlanarArm,
    xd,
    *,
    grid: int | WorkspaceGrid = paper.GRID_SIZE,
    settings: SweepSettings | None = None,
    target: TargetAnalysis | None = None,
    run: RunOptions | None = None,
    orientation: float | None = None,
    **options,
) -> SweepResult:
    """The workspace analysis of §V: the six measures at every initial position of a grid.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy: the planar 3R arm with the
        position task (any link lengths), or the 4R arm with the pose task.
    xd : array_like, shape (m,)
        The desired position, or pose ``(x, y, φ)`` (``φ`` in radians).
    grid : int or WorkspaceGrid, optional
        Points per side of the grid (default 52, the paper's 2032 samples for
        the unit arm), or a grid (e.g. ``workspace_grid(arm).subset(...)``).
        For the pose task a grid of initial poses at ``orientation``.
    settings : SweepSettings, optional
        Discretisation and interpretations (:mod:`fttools.analysis.settings`).
    target : TargetAnalysis, optional
        The boxes and sink ranges of ``x_d``, if already computed (they do not
        depend on the grid or the discretisation of the trajectories).
    run : RunOptions, optional
        Where and how it runs (:class:`~fttools.analysis.chunked.RunOptions`):
        ``workers`` (local processes; default 1, this process), ``scheduler``
        (a Dask scheduler's address, ``tcp://host:8786``), ``executor`` (any
        executor, not shut down here), ``chunk_size`` (initial positions per
        task, default 128), ``cache`` and ``progress``. With a ``cache``
        directory a finished sweep is saved there as ``sweep-<key>.npz`` and
        returned as it is when the same parameters are asked again — the key
        holds everything that determines the result, the fttools code
        included; while it runs, every finished chunk is saved, so an
        interrupted sweep resumes where it stopped. Files are written
        atomically; a stale, foreign or corrupt file is recomputed with a
        :class:`~fttools.util.store.StaleResultWarning`. ``progress`` shows a
        bar on stderr: the analysis of ``x_d`` (unless ``target`` is given) as
        a first step, then the chunks.
    orientation : float, optional
        The pose task only: the orientation ``φ`` (radians) of every initial pose
        of the grid (default ``x_d``'s own); part of the result's key.
    **options
        The fields of ``settings`` (``configs=32``) and of ``run``
        (``workers=2``, ``cache=...``) as keywords, an alternative to passing
        the objects (not both: ``ValueError`` naming the clash).

    Returns
    -------
    SweepResult
        Its ``run`` (:class:`~fttools.analysis.chunked.RunRecord`) says whether this call
        computed it, resumed it from saved chunks or loaded it from ``cache``,
        and how long that took; ``elapsed`` is the original computation's time.

    Raises
    ------
    ValueError
        Bad parameters, an arm without one degree of redundancy
        (``UnsupportedArmError``), or an unreachable or singular ``x_d``
        (``UnreachableTargetError``, ``SingularConfigurationError``); a sweep
        that would need more than :data:`~fttools.analysis.memory.MEMORY_FRACTION`
        of this machine's memory
        (``MemoryLimitError``, checked before anything is computed,
        :func:`~fttools.analysis.memory.check_memory`); workers
        started from a script's unguarded top level (``MissingMainGuardError``,
        :func:`~fttools.analysis.chunked.require_main_guard`).
    TypeError
        ``settings`` that is not a :class:`~fttools.analysis.settings.SweepSettings`,
        ``run`` that is not a :class:`~fttools.analysis.chunked.RunOptions`,
        ``target`` that is not a :class:`~fttools.analysis.target.TargetAnalysis`.

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §V.

    Examples
    --------
    A few samples of the paper's grid, with a coarse discretisation; the
    analysis of ``x_d`` is done once and shared by two readings of F:

    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.analysis.grid import workspace_grid
    >>> from fttools.analysis.sweep import sweep
    >>> from fttools.analysis.target import analyse_target
    >>> arm = PlanarArm(paper.LINKS)
    >>> target = analyse_target(arm, paper.XD)
    >>> grid = workspace_grid(arm).subset([0, 1000, 2000])
    >>> result = sweep(arm, paper.XD, grid=grid, configs=4, n_points=11, target=target)
    >>> result.measure("Ravg").shape
    (3,)
    >>> whole = sweep(arm, paper.XD, grid=grid, configs=4, n_points=11, target=target,
    ...               convergence_base="trajectory")
    >>> bool(np.all(whole.measure("Favg") <= whole.measure("Ravg")))
    True

    Run options as an object (here: two chunks of two and one samples):

    >>> from fttools.analysis.chunked import RunOptions
    >>> run = RunOptions(chunk_size=2)
    >>> sweep(arm, paper.XD, grid=grid, configs=4, n_points=11, target=target, run=run).run.chunks
    2
    """
    return analyse_positions(
        evaluate_samples,
        SweepResult,
        arm,
        xd,
        grid=grid,
        settings=settings,
        target=target,
        run=run,
        orientation=orientation,
        caller=sweep,
        **options,
    )


def _position_keys(xd, target, analysis) -> dict:
    """What keys an analysis over initial positions besides the arm, grid and settings."""
    keys = {
        "xd": np.asarray(xd, dtype=np.float64).tolist(),
        # The summary, as before to_dict held the exact analysis: the same input, the same key.
        "target_digest": None if target is None else store.parameters_key(target.summary_dict()),
    }
    if analysis is not None:
        keys["analysis"] = analysis
    return keys


def sweep_parameters(
    arm: PlanarArm,
    xd,
    grid: WorkspaceGrid,
    settings: SweepSettings,
    target: TargetAnalysis | None = None,
    analysis: str | None = None,
) -> dict:
    """Everything that determines a sweep (or, with ``analysis="truth"``, a truth): its key.

    The arm, ``x_d``, the grid and its samples, the settings, an analysis of
    ``x_d`` passed in (one computed inside follows from the rest), the kind of
    analysis (``None`` for the sweep), the fttools version and the digest of its
    code (:func:`fttools.analysis.driver.grid_parameters`).
    """
    return grid_parameters(arm, grid, settings, _position_keys(xd, target, analysis))


def grid_orientation(arm: PlanarArm, grid, xd, orientation=None) -> float | None:
    """The orientation of a sweep's initial poses for ``x_d``: ``None`` for the position task.

    ``grid`` as :func:`sweep` takes it. For the pose task an int grid is built at
    ``orientation`` (default ``x_d``'s own ``φ``) by the grid driver, after its memory
    check; a grid passed in must be a pose grid, and of that orientation if one is
    given. ``orientation`` is refused for the position task. Orientations are wrapped to
    ``(−π, π]``, as :func:`~fttools.analysis.grid.workspace_grid` keeps them (a ``q0``'s
    ``f(q0)`` can be turned any number of times).
    """
    if orientation is not None:
        if arm.m == 2:
            raise ValueError(
                f"orientation applies to the pose task only; this arm has the {arm.task} task"
            )
        orientation = check_orientation(orientation)
    if arm.m == 2:
        return None
    if isinstance(grid, WorkspaceGrid):
        if orientation is not None and grid.orientation != orientation:
            raise ValueError(
                f"orientation = {orientation!r} differs from the grid's own, {grid.orientation!r}"
            )
        if grid.orientation is None:
            raise ValueError("the grid is a position grid; the pose task needs a pose grid "
                             "(workspace_grid(arm, size, orientation=...))")  # fmt: skip
        return grid.orientation
    return check_orientation(xd[2]) if orientation is None else orientation


def _evaluate_chunk(x, evaluate, arm, xd, target, settings):
    # Module level, so that worker processes can unpickle it; the driver checked the inputs.
    return evaluate(arm, xd, x, target, settings, validate=False)


def analyse_positions(
    evaluate,
    result_type: type[GridResult],
    arm: PlanarArm,
    xd,
    *,
    analysis: str | None = None,
    default_chunk_size: int = DEFAULT_CHUNK_SIZE,
    grid: int | WorkspaceGrid = paper.GRID_SIZE,
    settings: SweepSettings | None = None,
    target: TargetAnalysis | None = None,
    run: RunOptions | None = None,
    orientation: float | None = None,
    caller=None,
    work_per_sample=None,
    **options,
) -> GridResult:
    """Run ``evaluate(arm, xd, x, target, settings)`` over a grid of initial positions for ``x_d``.

    What :func:`sweep` and :func:`~fttools.analysis.truth.truth_sweep` share:
    checks the inputs as :func:`sweep` documents them, once, keys the result by
    :func:`sweep_parameters` (with ``analysis`` naming the kind, ``None`` for
    the sweep) and runs it on the grid driver
    (:func:`~fttools.analysis.driver.run_grid`), with chunks of
    ``default_chunk_size`` unless the run options give one. ``evaluate``
    returns, per chunk, the measures of ``result_type.MEASURE_NAMES`` (shape
    ``(N, n + 1)``), its counts and any ``records_*``; the chunks call it with
    ``validate=False`` (their inputs are checked here), and it is sent to them,
    so it must be a module-level function. ``caller`` is the public function
    the user called (:func:`sweep`), named in the error for an unknown keyword.
    ``work_per_sample(arm, settings)``, if given, is a sample's work for
    ``workers="auto"`` (:class:`~fttools.analysis.driver.GridAnalysis`; default the sweep's).
    """
    caller = analyse_positions if caller is None else caller
    settings, run = grid_options(settings, run, options, caller=caller)
    if target is not None and not isinstance(target, TargetAnalysis):
        raise TypeError(
            f"target must be a TargetAnalysis from analyse_target, got {type(target).__name__}"
        )
    arm.require(ONE_REDUNDANCY, "the workspace analysis of §V")
    checked = check_target(arm, xd)
    xd = checked.xd
    if xd.shape != (arm.m,):
        raise ValueError(
            f"x_d must be one {'position' if arm.m == 2 else 'pose'} of shape ({arm.m},), "
            f"got shape {xd.shape}"
        )
    orientation = grid_orientation(arm, grid, xd, orientation)
    if target is not None:
        target.check_matches(arm, xd, zero_band=settings.zero_band, law=settings.law)

    def prepare(executor, grid):
        analysed = target
        if analysed is None:
            analysed = analyse_target(
                arm, checked, law=settings.law, zero_band=settings.zero_band, executor=executor
            )
        return (evaluate, arm, checked, analysed, settings)

    def fields(context, grid):
        return {"xd": np.array(xd), "target": context[3]}

    return run_grid(
        GridAnalysis(
            result_type=result_type,
            evaluate=_evaluate_chunk,
            keys=_position_keys(xd, target, analysis),
            prepare=prepare,
            fields=fields,
            prepare_step="analysing x_d" if target is None else None,
            chunk_size=default_chunk_size,
            work_per_sample=None if work_per_sample is None else work_per_sample(arm, settings),
        ),
        arm,
        grid,
        settings,
        run,
        orientation=orientation,
    )
