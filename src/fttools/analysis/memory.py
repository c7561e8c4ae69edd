"""The memory a grid analysis of §V needs, estimated before it starts, and its budget.

A sweep holds its grid while it is built, the nominal trajectories of the
chunks it evaluates at once, and its finished result. :func:`memory_estimate`
counts them from measured peaks (``BYTES_PER_*``), :func:`memory_budget` is the
share of this machine's memory a sweep may plan to use, and :func:`check_memory`
refuses, before anything is computed, a grid or a discretisation that cannot fit
(``MemoryLimitError``, naming the parameter that asks for the memory).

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

__all__ = ["MemoryEstimate", "check_memory", "memory_budget", "memory_estimate"]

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
    budget = memory_budget()
    if budget is None or estimate.total <= budget[0]:
        return estimate
    limit, memory = budget
    share = f"{MEMORY_FRACTION:.0%} of this machine's {_format_bytes(memory)}"
    need = _format_bytes(estimate.total)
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
    raise MemoryLimitError(
        parameters,
        f"the sweep would need about {need} of memory ({per}), more than its budget of "
        f"{_format_bytes(limit)} ({share}); {advice}",
    )
