"""The memory an analysis of §V needs, estimated before it starts, and its budget.

A sweep holds its grid while it is built, the nominal trajectories of the
chunks it evaluates at once, and its finished result. :func:`memory_estimate`
counts them from measured peaks (``BYTES_PER_*``), :func:`memory_budget` is the
share of this machine's memory a sweep may plan to use, and :func:`check_memory`
refuses, before anything is computed, a grid or a discretisation that cannot fit
(``MemoryLimitError``, naming the parameter that asks for the memory).

A task of several moves (:func:`fttools.analysis.sequence.analyse_sequence`)
holds every move's trajectories at once and simulates its locks in one batch:
:func:`sequence_memory_estimate` and :func:`check_sequence_memory` do the same
for it, against the same budget.

References
----------
Goel, Maciejewski & Balakrishnan, §V (the grid of 2032 samples, the procedure).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fttools.analysis.chunked import DEFAULT_CHUNK_SIZE
from fttools.analysis.grid import MIN_GRID_SIZE, WorkspaceGrid
from fttools.analysis.settings import SweepSettings
from fttools.errors import MemoryLimitError
from fttools.model.arm import PlanarArm
from fttools.util.validation import as_int

__all__ = [
    "MemoryEstimate",
    "SequenceMemoryEstimate",
    "check_memory",
    "check_sequence_memory",
    "memory_budget",
    "memory_estimate",
    "sequence_memory_estimate",
]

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
#: Bytes per start configuration, point and move of a task, simulations aside: 145 to 171
#: measured (peak resident memory of ``fttools sequence`` on the unit arm, one and two
#: moves, 300 to 1000 configurations, 100 and 200 points, nothing simulated), rounded up
#: by half: every move's trajectory and flags are held at once, with the concatenations
#: of the measures.
BYTES_PER_SEQUENCE_POINT = 256
#: Bytes per lock a task simulates through its remaining moves, all of them at once: 1300
#: to 1700 measured (the same runs with every reachable lock simulated, 134 453 and
#: 537 330 locks), rounded up.
BYTES_PER_SIMULATED_LOCK = 2048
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
    >>> from fttools.analysis.memory import memory_estimate
    >>> from fttools.analysis.settings import SweepSettings
    >>> estimate = memory_estimate(PlanarArm(), 52, SweepSettings())
    >>> estimate.total < 1e9
    True
    >>> memory_estimate(PlanarArm(), 100_000, SweepSettings()).grid > 1e12
    True
    """
    if isinstance(grid, WorkspaceGrid):
        grid_bytes, samples = 0, len(grid)
    else:
        size = as_int(grid, "grid size", minimum=MIN_GRID_SIZE)
        grid_bytes, samples = size * size * BYTES_PER_GRID_POINT, int(np.pi / 4 * size * size)
    per_chunk = min(chunk_size, max(samples, 1)) * MAX_MANIFOLDS * settings.configs
    chunk_bytes = per_chunk * settings.n_points * BYTES_PER_TRAJECTORY_POINT * workers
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

    The grid driver (:func:`fttools.analysis.driver.run_grid`) calls it before it
    builds the grid; the error names the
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
    >>> from fttools.analysis.memory import check_memory
    >>> from fttools.analysis.settings import SweepSettings
    >>> check_memory(PlanarArm(), 100_000, SweepSettings())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    fttools.errors.MemoryLimitError: grid=100000: the sweep would need about ... of memory...
    """
    estimate = memory_estimate(arm, grid, settings, chunk_size=chunk_size, workers=workers)
    if _within_budget(estimate.total):
        return estimate
    if estimate.chunks > estimate.grid + estimate.result:
        parameters = {"configs": settings.configs, "n_points": settings.n_points}
        per = f"{min(chunk_size, max(estimate.samples, 1))} initial positions per chunk" + (
            f" on each of {workers} workers" if workers > 1 else ""
        )
        advice = "use fewer configurations or points per trajectory"
    else:
        parameters = {"grid": grid if not isinstance(grid, WorkspaceGrid) else grid.size}
        per = f"up to {estimate.samples} initial positions"
        advice = "use a smaller grid"
    _refuse("the sweep", estimate.total, parameters, per, advice)


def _within_budget(total: int) -> bool:
    budget = memory_budget()
    return budget is None or total <= budget[0]


def _refuse(what: str, total: int, parameters: dict, per: str, advice: str):
    """Raise the ``MemoryLimitError`` of every check here: one wording for all of them."""
    limit, memory = memory_budget()
    share = f"{MEMORY_FRACTION:.0%} of this machine's {_format_bytes(memory)}"
    raise MemoryLimitError(
        parameters,
        f"{what} would need about {_format_bytes(total)} of memory ({per}), more than its "
        f"budget of {_format_bytes(limit)} ({share}); {advice}",
    )


@dataclass(frozen=True)
class SequenceMemoryEstimate:
    """The memory a task of point-to-point moves would need, estimated first, in bytes.

    Attributes
    ----------
    moves : int
        Every move's trajectories, their flags and the measures' concatenations.
    simulations : int
        The locks simulated through their remaining moves, all in one batch.
    configurations : int
        The start configurations counted (an upper bound: ``2 × configs``, or 1
        for a given start configuration).
    simulated : int
        The locks counted as simulated.
    """

    moves: int
    simulations: int
    configurations: int
    simulated: int

    @property
    def total(self) -> int:
        return self.moves + self.simulations


def sequence_memory_estimate(
    arm: PlanarArm,
    n_moves: int,
    settings: SweepSettings,
    *,
    configurations: int | None = None,
    truth: bool = False,
    simulated: int | None = None,
) -> SequenceMemoryEstimate:
    """The memory a task of ``n_moves`` moves with ``settings`` would need, without running it.

    Linear in the start configurations, the points per move and the moves, as
    the trajectories and flags are (:data:`BYTES_PER_SEQUENCE_POINT`), plus
    :data:`BYTES_PER_SIMULATED_LOCK` for each lock simulated.

    Parameters
    ----------
    arm : PlanarArm
    n_moves : int
        The moves of the task, ``k ≥ 1``.
    settings : SweepSettings
    configurations : int, optional
        The start configurations, if known (1 for a given ``q0``); default the
        most ``x_0`` can have, :data:`MAX_MANIFOLDS` × ``settings.configs``.
    truth : bool, optional
        Every lock is simulated (``analyse_sequence(truth=True)``): unless
        ``simulated`` says otherwise, each joint at each point of each move.
    simulated : int, optional
        The locks to simulate, once known (the sink ranges say which need it);
        default every lock with ``truth``, none without.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.analysis.memory import sequence_memory_estimate
    >>> from fttools.analysis.settings import SweepSettings
    >>> sequence_memory_estimate(PlanarArm(), 2, SweepSettings()).total < 1e8
    True
    """
    k = as_int(n_moves, "n_moves", minimum=1)
    if configurations is None:
        configurations = MAX_MANIFOLDS * settings.configs
    configurations = as_int(configurations, "configurations", minimum=0)
    if simulated is None:
        simulated = configurations * settings.n_points * k * arm.n if truth else 0
    simulated = as_int(simulated, "simulated", minimum=0)
    return SequenceMemoryEstimate(
        moves=int(configurations * settings.n_points * k * BYTES_PER_SEQUENCE_POINT),
        simulations=int(simulated * BYTES_PER_SIMULATED_LOCK),
        configurations=configurations,
        simulated=simulated,
    )


def check_sequence_memory(
    arm: PlanarArm,
    n_moves: int,
    settings: SweepSettings,
    *,
    configurations: int | None = None,
    truth: bool = False,
    simulated: int | None = None,
) -> SequenceMemoryEstimate:
    """The :func:`sequence_memory_estimate`, or ``MemoryLimitError`` beyond :func:`memory_budget`.

    Takes the arguments of :func:`sequence_memory_estimate`.
    :func:`~fttools.analysis.sequence.analyse_sequence` calls it before it
    samples the start configurations (``configs`` per self-motion manifold of
    ``x_0``: the trajectories and flags) and again once the sink ranges — or,
    with the truth, reachability — have said which locks to simulate, before it
    simulates them. The error names the
    configurations and the points per trajectory, as :func:`check_memory` does.

    Raises
    ------
    MemoryLimitError
        A ``ValueError``: the task would need more than :data:`MEMORY_FRACTION`
        of this machine's memory.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.analysis.memory import check_sequence_memory
    >>> from fttools.analysis.settings import SweepSettings
    >>> settings = SweepSettings(configs=100_000, n_points=100_000)
    >>> check_sequence_memory(PlanarArm(), 1, settings)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    fttools.errors.MemoryLimitError: configs=100000 and n_points=100000: the task would need ...
    """
    estimate = sequence_memory_estimate(
        arm, n_moves, settings, configurations=configurations, truth=truth, simulated=simulated
    )
    if _within_budget(estimate.total):
        return estimate
    moves = f"{n_moves} move" + ("" if n_moves == 1 else "s")
    per = f"{moves} from {estimate.configurations} start configurations" + (
        f", {estimate.simulated} locks simulated" if estimate.simulated else ""
    )
    _refuse(
        "the task",
        estimate.total,
        {"configs": settings.configs, "n_points": settings.n_points},
        per,
        "use fewer configurations or points per trajectory",
    )
