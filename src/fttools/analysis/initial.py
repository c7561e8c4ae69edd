"""The analogous procedure for a given initial position (§V): which targets are safe to aim at.

§V fixes the desired position ``x_d`` and judges every initial position of the
workspace; it notes that "an analogous procedure can be performed when an
initial position is specified instead". Here the initial position ``x_i`` is
fixed — all the configurations of its self-motion manifolds, or one
configuration ``q_0`` — and every position of the workspace grid is a
*candidate* ``x_d``: the same procedure (:func:`fttools.analysis.procedure.trajectory_flags`:
the nominal trajectory from each configuration of ``x_i`` to the candidate, the
reachability guarantee at its points, the brute-force check where a sink range
requires it) gives the six measures per candidate and failure case.

Every candidate needs its own analysis (boxes and sink ranges). For the planar
3R positioner the boxes are computed per candidate in closed form; the sink
ranges once per distance from the base and turned to each candidate's direction
(:func:`fttools.analysis.target.analyse_targets`): a turn of the base turns the whole
failed motion. Any other arm of the class (the pose task: candidates ``(x, y, φ)``
at one orientation, by default ``x_i``'s) gets the numeric analysis of every
candidate, in the chunks, so that they run in the workers and resume from the
cache; that is most of its time (some 1.5 s a candidate for Chapter 12's arm).

So a measure of the sweep over initial positions for ``x_d = g_b`` at the
sample ``g_a`` equals the measure of this sweep from ``x_i = g_a`` at the
candidate ``g_b``: the same configurations, trajectories and points (a test
shows it, with the same analysis of ``g_b``).

References
----------
Goel, Maciejewski & Balakrishnan, §V (the procedure; "an analogous procedure").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fttools import paper
from fttools.analysis.chunked import DEFAULT_CHUNK_SIZE, RunOptions
from fttools.analysis.driver import GridAnalysis, grid_options, run_grid
from fttools.analysis.grid import WorkspaceGrid
from fttools.analysis.measures import sample_measures
from fttools.analysis.procedure import trajectory_flags
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import SweepResult, grid_orientation
from fttools.analysis.target import analyse_targets, radial_sink_ranges
from fttools.model.arm import CLOSED_FORM_3R, ONE_REDUNDANCY, PLANAR_CHAIN, PlanarArm
from fttools.theory.sampling import self_motion_samples_many
from fttools.util.circle import to_degrees
from fttools.util.validation import as_angles

__all__ = ["InitialSweepResult", "evaluate_targets", "initial_sweep"]

#: A candidate within this distance of ``x_i`` (a fraction of the reach) is ``x_i``
#: itself: its trajectories have no length, and its measures are the empty value.
SAME_POSITION_TOL = 1e-12
#: The work of a candidate's sink ranges for ``workers="auto"``, in nominal trajectories of
#: the sweep: about 20 ms a candidate (the paper's 2032 candidates, some 40 s on one worker)
#: against some 0.05 ms a trajectory (the default sweep, 4.8 s for 2032 x 48).
SINK_SCAN_WORK = 400
#: The same for a candidate's numeric analysis (an arm without the closed form): some
#: 1.5 s a candidate for the four-link pose arm (``benchmarks/numeric_benchmark.py``).
NUMERIC_TARGET_WORK = 30_000
#: Candidates per chunk where each has its numeric analysis: some 25 s a chunk, so that a
#: cut run loses little (the default chunk would take three minutes).
NUMERIC_CHUNK_SIZE = 16


@dataclass(frozen=True, eq=False, repr=False)  # repr=False: keep GridResult's summary
class InitialSweepResult(SweepResult):
    """The six measures for every candidate ``x_d`` of a grid, from one initial position.

    A :class:`~fttools.analysis.sweep.SweepResult` whose samples are the candidate
    desired positions (``x`` and ``xd``: the grid's positions) and whose fixed
    position is the initial one, ``xi`` (with ``q0``, the one configuration
    the trajectories start from, or ``None`` for all of ``x_i``'s
    configurations). Counts as for :class:`~fttools.analysis.sweep.SweepResult`.
    ``target`` summarises the analyses of the candidates.
    """

    KIND = "fttools.initial"
    FIXED_NAME = "x_i"
    #: Not the analysis of one ``x_d``: how the candidates' analyses were made.
    ANALYSIS_KEY = "candidates_analysis"

    xi: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    q0: np.ndarray | None = None

    @property
    def fixed_position(self) -> tuple[np.ndarray, str]:
        """``x_i`` and its symbol: here the samples are the candidate ``x_d``."""
        return self.xi, r"$\mathbf{x}_i$"

    @classmethod
    def positions_from(cls, parameters: dict, grid: WorkspaceGrid) -> dict:
        q0 = parameters.get("q0")
        return {
            "xd": grid.x.copy(),
            "xi": np.array(parameters["xi"]),
            "q0": None if q0 is None else np.array(q0),
        }

    def to_dict(self) -> dict:
        """The JSON contract of ``fttools sweep --xi --json``: the sweep's, per candidate ``x_d``.

        ``x`` lists the candidates; ``xi`` and ``q0_deg`` (``None``: every
        configuration of ``x_i``) replace the sweep's ``xd``, and
        ``candidates_analysis`` (how the candidates were analysed) its ``xd_analysis``.
        """
        out = super().to_dict()
        out.pop("xd")
        return {
            "xi": self.xi.tolist(),
            "q0_deg": None if self.q0 is None else to_degrees(self.q0).tolist(),
            **out,
        }


def _start_configurations(arm, xi, q0, configs, phase=0.0):
    if q0 is not None:
        return np.asarray(q0, dtype=np.float64)[None]
    return self_motion_samples_many(arm, np.asarray(xi)[None], configs, phase=phase)[0]


def evaluate_targets(
    arm: PlanarArm,
    xi,
    xds,
    settings: SweepSettings,
    *,
    q0=None,
    targets=None,
    sink_ranges=None,
    validate=True,
) -> dict[str, np.ndarray]:
    """The procedure of §V from ``x_i`` toward every candidate ``x_d``, in one batch.

    Parameters
    ----------
    arm : PlanarArm
    xi : array_like, shape (m,)
        The initial position (or pose).
    xds : array_like, shape (N, m)
        Candidate desired positions (or poses).
    settings : SweepSettings
    q0 : array_like, shape (n,), optional
        The one configuration at ``x_i`` to start from (radians); default: the
        ``settings.configs`` configurations per self-motion manifold of ``x_i``.
    targets : sequence of TargetAnalysis, optional
        The analyses of the candidates (:func:`~fttools.analysis.target.analyse_targets`).
    sink_ranges : dict, optional
        :func:`~fttools.analysis.target.radial_sink_ranges` for the candidates, from
        which ``targets`` are made when not given (the planar 3R positioner; any
        other arm analyses every candidate here).
    validate : bool, optional
        Check the candidates (default); ``False`` for inputs checked already
        (the grid driver's chunks).

    Returns
    -------
    dict of numpy.ndarray
        As :func:`fttools.analysis.measures.sample_measures`, one row per candidate.
    """
    xds = np.asarray(xds, dtype=np.float64).reshape(-1, arm.m)
    xi = np.asarray(xi, dtype=np.float64)
    aim = np.flatnonzero(_aimed_at(arm, xi, xds))
    if targets is None:
        targets = analyse_targets(
            arm, xds[aim], law=settings.law, zero_band=settings.zero_band, sink_ranges=sink_ranges
        )
    else:
        targets = [targets[k] for k in aim]
    starts = _start_configurations(arm, xi, q0, settings.configs, settings.sample_phase)
    q_start = np.tile(starts, (len(aim), 1))
    owner = np.repeat(np.arange(len(aim)), len(starts))
    flags = trajectory_flags(arm, q_start, owner, xds[aim], targets, settings, validate=validate)
    part = sample_measures(flags, settings)
    out = {}
    for name, values in part.items():
        full = np.zeros((len(xds), *values.shape[1:]), dtype=values.dtype)
        if values.dtype.kind == "f":
            full[...] = settings.empty_value
        full[aim] = values
        out[name] = full
    return out


def _aimed_at(arm, xi, xds) -> np.ndarray:
    """The candidates other than ``x_i`` itself (:data:`SAME_POSITION_TOL`), a mask."""
    distance = np.linalg.norm(arm.task_scale * arm.task_difference(xds, xi), axis=-1)
    return distance > SAME_POSITION_TOL * arm.reach


def _evaluate_chunk(xds, arm, xi, q0, sink_ranges, settings):
    # Module level, so that worker processes can unpickle it; the driver checked the inputs.
    return evaluate_targets(arm, xi, xds, settings, q0=q0, sink_ranges=sink_ranges, validate=False)


def initial_sweep(
    arm: PlanarArm,
    xi=None,
    *,
    q0=None,
    grid: int | WorkspaceGrid = paper.GRID_SIZE,
    settings: SweepSettings | None = None,
    run: RunOptions | None = None,
    orientation: float | None = None,
    **options,
) -> InitialSweepResult:
    """Which desired positions are safe to aim at from ``x_i``: the six measures per candidate.

    The analogous procedure of §V for a given initial position: every position
    of the grid is a candidate ``x_d``; the measures of each are those the
    sweep over initial positions (:func:`fttools.analysis.sweep.sweep`) gives at
    ``x_i`` for that ``x_d``. It runs on the grid driver
    (:mod:`fttools.analysis.driver`), as the sweep does.

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy.
    xi : array_like, shape (m,), optional
        The initial position (pose); may be omitted when ``q0`` is given.
    q0 : array_like, shape (n,), optional
        One configuration to start from (radians); it must place the end
        effector at ``x_i``. Default: every configuration of ``x_i``
        (``settings.configs`` per self-motion manifold).
    grid, settings, run, **options
        As for :func:`fttools.analysis.sweep.sweep`; the grid's positions are the
        candidates.
    orientation : float, optional
        The pose task only: the orientation ``φ`` (radians) of every candidate
        pose of an int ``grid`` (default: ``x_i``'s own); part of the result's key.

    Returns
    -------
    InitialSweepResult

    Raises
    ------
    ValueError
        Bad parameters, an ``x_i`` out of reach or at a singular position, a
        ``q0`` not at ``x_i``, or a sweep too large for memory.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.analysis.grid import workspace_grid
    >>> from fttools.analysis.initial import initial_sweep
    >>> arm = PlanarArm(paper.LINKS)
    >>> grid = workspace_grid(arm, 12).subset([10, 40, 60])
    >>> result = initial_sweep(arm, [1.0, 0.5], grid=grid, configs=4, n_points=11)
    >>> result.measure("R100", joint=3).shape
    (3,)
    >>> result.xi.tolist()
    [1.0, 0.5]
    """
    settings, run = grid_options(settings, run, options, caller=initial_sweep)
    arm.require(ONE_REDUNDANCY, "the analysis for a given initial position (§V)")
    arm.require(PLANAR_CHAIN, "the analysis for a given initial position (§V)")
    what = "position" if arm.m == 2 else "pose"
    if q0 is not None:
        q0 = as_angles(q0, "q0")
        if q0.shape != (arm.n,):
            raise ValueError(f"q0 must be one configuration of {arm.n} angles, got {q0.shape}")
        at = arm.fkine(q0)
        if xi is None:
            xi = at
        elif (
            np.shape(xi) != (arm.m,)
            or arm.task_distance(np.asarray(xi, dtype=np.float64), q0) > 1e-9 * arm.reach
        ):
            raise ValueError(
                f"q0 places the end effector at {np.round(at, 6).tolist()}, not at x_i = "
                f"{np.asarray(xi).tolist()}"
            )
    if xi is None:
        raise ValueError("give the initial position x_i, or a configuration q0")
    xi = arm.check_reachable(xi, "x_i")
    if xi.shape != (arm.m,):
        raise ValueError(f"x_i must be one {what} of shape ({arm.m},), got shape {xi.shape}")
    orientation = grid_orientation(arm, grid, xi, orientation)
    _start_configurations(arm, xi, q0, settings.configs)  # a singular x_i fails here, early
    closed_form = CLOSED_FORM_3R in arm.capabilities

    def prepare(executor, grid):
        if not closed_form:
            return (arm, xi, q0, None, settings)  # the chunks analyse their candidates
        radii = np.hypot(grid.x[:, 0], grid.x[:, 1])
        ranges = radial_sink_ranges(
            arm, radii, law=settings.law, zero_band=settings.zero_band, executor=executor
        )
        return (arm, xi, q0, ranges, settings)

    def fields(context, grid):
        # The 3R arm's scans, one per distance; else the candidates' own analyses.
        scans = len(context[3]) if closed_form else int(_aimed_at(arm, xi, grid.x).sum())
        return {
            "xd": grid.x.copy(),
            "target": {"sink_scans": scans, "rotational_symmetry": closed_form},
            "xi": np.array(xi),
            "q0": None if q0 is None else np.array(q0),
        }

    keys = {"xi": xi.tolist(), "q0": None if q0 is None else q0.tolist(), "analysis": "initial"}
    return run_grid(
        GridAnalysis(
            result_type=InitialSweepResult,
            evaluate=_evaluate_chunk,
            keys=keys,
            prepare=prepare,
            fields=fields,
            prepare_step="sink ranges of the candidates" if closed_form else None,
            chunk_size=DEFAULT_CHUNK_SIZE if closed_form else NUMERIC_CHUNK_SIZE,
            work_per_sample=settings.configs
            + (SINK_SCAN_WORK if closed_form else NUMERIC_TARGET_WORK),
        ),
        arm,
        grid,
        settings,
        run,
        orientation=orientation,
    )
