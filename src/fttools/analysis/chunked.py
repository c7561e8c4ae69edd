"""The chunk driver: many samples in chunks, on any executor, saved as they finish, resumed.

A grid analysis (the sweep of §V, the truth) evaluates a function on chunks of
samples. :func:`run_chunks` runs those chunks in this process, on local
processes or on a Dask cluster (:func:`executor_for`), saves every finished
chunk under a key of everything that determines it (:func:`cache_keys`), and on
a second run with the same parameters returns the saved result or resumes from
the saved chunks. Files are written atomically (:mod:`fttools.util.store`); a stale,
foreign or corrupt file is recomputed with a warning.

Nothing here knows what a chunk computes: the caller passes the function, the
samples, the parameters that key the result, and how to build the result. What
a call did — computed the result, resumed it from saved chunks or loaded it
whole — and how long that took in this process is a :class:`RunRecord`, handed
to the result (``result.run``).
"""

from __future__ import annotations

import ast
import contextlib
import inspect
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import BrokenExecutor, Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from fttools.errors import MissingMainGuardError
from fttools.util import store
from fttools.util.validation import as_int, options_object

__all__ = [
    "RunOptions",
    "RunRecord",
    "cache_keys",
    "choose_workers",
    "executor_for",
    "process_pool",
    "require_main_guard",
    "run_chunks",
]

#: Initial positions per task of a sweep: large enough that the batched engine
#: runs at full speed, small enough that a worker's chunk takes seconds.
DEFAULT_CHUNK_SIZE = 128
RECORDS_PREFIX = store.RECORDS_PREFIX
#: ``workers="auto"``: as many local processes as pay (:func:`choose_workers`).
AUTO = "auto"
#: The work (in nominal trajectories of the sweep: initial positions x configurations per
#: manifold) from which two workers pay for their start. Measured on a quiet 2-core machine
#: (``benchmarks/workers_benchmark.py``; ``fttools sweep --xd 1.5 1.5 --grid G``, 48
#: configurations, fresh processes, median of 3, 1 vs 2 workers): grid 8 (32 x 48 = 1 536)
#: 1.75 vs 2.19 s, grid 16 (8 256) 2.06 vs 2.58 s, grid 26 (23 232) 2.88 vs 2.79 s, grid 36
#: (45 696) 3.85 vs 3.58 s, grid 52 (97 536) 6.58 vs 5.52 s. A spawned worker costs about
#: 0.85 s before it computes, so two pay once one process would compute for some 1.5 s:
#: from about grid 26, a little above it to be sure.
PARALLEL_WORK = 30_000


@dataclass(frozen=True)
class RunOptions:
    """Where and how a chunked analysis runs; checked when made.

    Attributes
    ----------
    workers : int or "auto"
        Local processes (default 1: this process); ``"auto"``: as many as pay for
        their start, given the run's work and the idle cores of this machine
        (:func:`choose_workers`), and 1 in a script without a main guard.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``) to run on instead.
    executor : concurrent.futures.Executor, optional
        Any executor to run on instead (not shut down here).
    chunk_size : int, optional
        Samples per task; default (``None``): the analysis's own
        (:data:`DEFAULT_CHUNK_SIZE`, fewer for the truth, whose samples cost more).
    cache : str or Path, optional
        Directory for the finished result and the chunks of an unfinished one.
    progress : bool
        A progress bar on stderr.

    Examples
    --------
    >>> from fttools.analysis.chunked import RunOptions
    >>> RunOptions(workers=2, scheduler="tcp://localhost:8786")
    Traceback (most recent call last):
    ...
    ValueError: choose one of workers > 1, scheduler and executor
    """

    workers: int | str = 1
    scheduler: str | None = None
    executor: Executor | None = None
    chunk_size: int | None = None
    cache: str | Path | None = None
    progress: bool = False

    def __post_init__(self):
        if not (isinstance(self.workers, str) and self.workers == AUTO):
            object.__setattr__(self, "workers", as_int(self.workers, "workers", minimum=1))
        if self.chunk_size is not None:
            size = as_int(self.chunk_size, "chunk_size", minimum=1)
            object.__setattr__(self, "chunk_size", size)
        places = sum(x is not None for x in (self.scheduler, self.executor))
        places += self.workers != AUTO and self.workers > 1
        if places > 1:
            raise ValueError("choose one of workers > 1, scheduler and executor")

    @property
    def local_workers(self) -> int:
        """The worker processes on this machine (1 on a scheduler or an executor passed in).

        ``workers="auto"`` counts as 1 until the run resolves it (:func:`choose_workers`).
        """
        if self.workers == AUTO or self.scheduler is not None or self.executor is not None:
            return 1
        return self.workers

    @classmethod
    def from_keywords(
        cls, keywords: dict, run: RunOptions | None = None
    ) -> tuple[RunOptions, dict]:
        """The run options — ``run``, or its fields among ``keywords`` — and the other keywords.

        The fields as keywords (``workers=2``) are a convenience beside ``run``;
        ``ValueError`` if both are given, naming the clash, ``TypeError`` if ``run``
        is not a :class:`RunOptions`.

        Examples
        --------
        >>> from fttools.analysis.chunked import RunOptions
        >>> run, rest = RunOptions.from_keywords({"workers": 2, "configs": 4})
        >>> run.workers, rest
        (2, {'configs': 4})
        >>> RunOptions.from_keywords({"workers": 2}, RunOptions(cache="results"))
        Traceback (most recent call last):
        ...
        ValueError: pass either run or its fields, not both (workers)
        """
        names = {f.name for f in fields(cls)}
        mine = {k: v for k, v in keywords.items() if k in names}
        rest = {k: v for k, v in keywords.items() if k not in names}
        return options_object(run, mine, cls, "run"), rest


@dataclass(frozen=True)
class RunRecord:
    """What one call of :func:`run_chunks` did to produce its result, in this process.

    A result's own ``elapsed`` is the wall time of the computation that produced
    it, also when it is loaded from a file; this record says what *this* call did
    and how long it took, so that a rerun from a cache can say so honestly.

    Attributes
    ----------
    source : {"computed", "resumed", "loaded"}
        Computed from scratch; completed from chunks an interrupted run had
        saved; or loaded, finished, from the cache.
    chunks : int
        Chunks of the analysis (0 for a loaded result: it was not chunked here).
    reused_chunks : int
        Chunks loaded from the cache instead of computed.
    seconds : float
        Wall time of this call (loading included): for a resumed run, this leg's
        only; the result's ``elapsed`` is the time over all legs.
    workers : int, optional
        The local processes the chunks ran on (``None``: not local — a Dask
        cluster or an executor passed in — or nothing ran, a loaded result).
    auto : str, optional
        With ``workers="auto"``, why that many (:func:`choose_workers`).

    Examples
    --------
    >>> from fttools.analysis.chunked import RunRecord
    >>> RunRecord("resumed", chunks=16, reused_chunks=5, seconds=2.0).describe()
    'resumed 5 of 16 chunks from the cache, 2.0 s'
    >>> RunRecord("computed", 16, 0, 5.5, workers=2, auto="load 0.2 of 2 cores").describe()
    '5.5 s on 2 workers (auto: load 0.2 of 2 cores)'
    """

    source: str
    chunks: int
    reused_chunks: int
    seconds: float
    workers: int | None = None
    auto: str | None = None

    def describe(self, elapsed: float | None = None) -> str:
        """One phrase for a summary line; ``elapsed`` is the original computation's time.

        Parameters
        ----------
        elapsed : float, optional
            The result's compute time (over all legs of a resumed run), said beside
            this call's own for a loaded or a resumed result.

        Returns
        -------
        str
        """
        if self.source == "loaded":
            original = "" if elapsed is None else f" (computed in {elapsed:.1f} s)"
            return f"loaded from the cache in {self.seconds:.1f} s{original}"
        where = ""
        if self.workers is not None:
            where = f" on {self.workers} worker" + ("s" if self.workers > 1 else "")
            where += f" (auto: {self.auto})" if self.auto else ""
        if self.source == "resumed":
            # This leg's seconds alone would understate the computation's.
            total = "" if elapsed is None else f" (all legs: {elapsed:.1f} s)"
            return (
                f"resumed {self.reused_chunks} of {self.chunks} chunks from the cache, "
                f"{self.seconds:.1f} s{total}{where}"
            )
        return f"{self.seconds:.1f} s{where}"


def choose_workers(
    work: float,
    *,
    chunks: int | None = None,
    cpus: int | None = None,
    load: float | None = None,
    threshold: float = PARALLEL_WORK,
) -> tuple[int, str]:
    """How many local worker processes pay for a run of ``work``, and why: ``workers="auto"``.

    One, unless the run is large enough that a second worker pays for its start
    (``work >= threshold``) *and* the machine has a free core besides the one
    this process runs on: the usable CPUs (``os.sched_getaffinity``, else
    ``os.cpu_count()``) less the 1-minute load average (``os.getloadavg()``,
    0 where there is none), rounded (a core counts as free when the load leaves
    at least half of it). Then as many as the free cores, the CPUs, the chunks
    and the work allow (each worker at least ``threshold / 2``). On a busy
    machine workers only compete for the same cores: measured on 2 cores, two
    workers took 15.1 s where one took 7.1 s, while on a quiet one two save
    some 16 % of the default sweep (:data:`PARALLEL_WORK`). The load average
    lags by a minute: an explicit number of workers is always taken as given.

    Parameters
    ----------
    work : float
        The run's work in nominal trajectories of the sweep (initial positions
        x configurations per manifold; a heavier analysis counts more per sample).
    chunks : int, optional
        The run's chunks (no more workers than chunks).
    cpus, load : optional
        The usable CPUs and the load average (default: this machine's, now).
    threshold : float
        The work from which two workers pay (default :data:`PARALLEL_WORK`).

    Returns
    -------
    (int, str)
        The workers, and the reason in a few words (for a summary line).

    Examples
    --------
    >>> from fttools.analysis.chunked import choose_workers
    >>> choose_workers(97_536, cpus=2, load=0.1)
    (2, 'load 0.1 of 2 cores')
    >>> choose_workers(97_536, cpus=2, load=1.3)
    (1, 'load 1.3 of 2 cores')
    >>> choose_workers(1_536, cpus=2, load=0.0)
    (1, 'a small run')
    """
    if cpus is None:
        try:
            cpus = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):  # pragma: no cover - not on Linux
            cpus = os.cpu_count() or 1
    if load is None:
        try:
            load = os.getloadavg()[0]
        except (AttributeError, OSError):  # pragma: no cover - Windows
            load = 0.0
    cpus = as_int(cpus, "cpus", minimum=1)
    if cpus == 1:
        return 1, "1 core"
    if not work >= threshold:
        return 1, "a small run"
    busy = f"load {load:.1f} of {cpus} cores"
    free = math.floor(cpus - load + 0.5)
    if free < 2:
        return 1, busy
    workers = min(cpus, free, math.floor(2 * work / threshold))
    if chunks is not None:
        workers = min(workers, chunks)
    return (workers, busy) if workers > 1 else (1, "1 chunk")


def require_main_guard(stack=None) -> None:
    """``MissingMainGuardError`` if a script starts worker processes from its unguarded top level.

    Worker processes are *spawned*: each imports the main script afresh, and a
    script that starts a sweep with ``workers > 1`` at its top level, outside
    ``if __name__ == "__main__":``, would start it again in every worker —
    which Python refuses, killing the workers. Checked here, before any worker
    starts, from the source of the main script: the call must come from inside
    a top-level statement that tests ``__name__``. Interactive sessions,
    notebooks, ``python -c`` and a package's ``__main__`` (``python -m
    fttools``), which the workers do not re-run, pass; so does anything whose
    source cannot be read (the check never refuses a guarded script).

    Parameters
    ----------
    stack : list of frame objects, optional
        The calling frames, innermost first (default: this call's stack).
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or path is None or main.__name__ != "__main__":
        # No script (a notebook, -c), or this is a worker importing one as __mp_main__.
        return
    # What multiprocessing's spawn does not re-run in a worker (its own rules): a package's
    # __main__.py (python -m fttools) and IPython's launcher.
    module = getattr(getattr(main, "__spec__", None), "name", None)
    if module is not None and (module == "__main__" or module.endswith(".__main__")):
        return
    if module is None and Path(path).stem == "ipython":
        return
    frames = [info.frame for info in inspect.stack(0)] if stack is None else stack
    lines = [
        f.f_lineno for f in frames if f.f_globals is vars(main) and f.f_code.co_name == "<module>"
    ]
    if not lines:
        return
    try:
        tree = ast.parse(Path(path).read_text(), filename=path)
    except (OSError, SyntaxError, ValueError, UnicodeDecodeError):
        return
    line = lines[-1]  # the outermost frame of the script: its top-level statement
    for statement in tree.body:
        if statement.lineno <= line <= (statement.end_lineno or statement.lineno):
            if isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                # A definition cannot be the top-level statement that is running: the
                # script was edited since it started, and its source says nothing.
                return
            tests_name = any(
                isinstance(node, ast.If)
                and any(isinstance(n, ast.Name) and n.id == "__name__" for n in ast.walk(node.test))
                for node in ast.walk(statement)
            )
            if not tests_name:
                raise MissingMainGuardError(
                    f"{path}, line {line}: a sweep with workers > 1 must be started under "
                    '`if __name__ == "__main__":` (its worker processes import the script '
                    "and would start it again); put the script's code in that block, or use "
                    "workers=1"
                )
            return


def process_pool(workers: int) -> ProcessPoolExecutor | None:
    """``workers`` local processes as an executor, or ``None`` (this process) for one.

    The processes are *spawned*: clean interpreters, never a fork of a process
    with threads (Jupyter, BLAS). The caller shuts the pool down (``with pool:``
    or ``pool.shutdown()``). A script that uses it must guard its main code with
    ``if __name__ == "__main__":`` (spawned workers import it).

    Examples
    --------
    >>> from fttools.analysis.chunked import process_pool
    >>> process_pool(1) is None
    True
    >>> pool = process_pool(2)
    >>> pool.shutdown()
    """
    workers = as_int(workers, "workers", minimum=1)
    if workers == 1:
        return None
    require_main_guard()
    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))


@contextlib.contextmanager
def executor_for(workers: int = 1, scheduler: str | None = None, executor: Executor | None = None):
    """Where to run: the given ``executor``, a Dask cluster, local processes, or this process.

    Yields a :class:`concurrent.futures.Executor`, or ``None`` for this process.
    An executor passed in is not shut down here.
    """
    if executor is not None:
        yield executor
        return
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:  # pragma: no cover - the extra is installed in CI
            raise ValueError(
                "a Dask scheduler needs dask.distributed: pip install 'fttools[dask]'"
            ) from exc
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from exc
        with client:
            yield client.get_executor()
        return
    pool = process_pool(workers)
    if pool is None:
        yield None
        return
    with pool:
        yield pool


def cache_keys(parameters: dict) -> tuple[str, str]:
    """The key that names a result file (without the version) and the full key inside it.

    ``parameters`` holds everything that determines the result, the fttools
    version under ``"fttools"`` and the digest of its code under ``"code"``
    (:func:`fttools.util.store.code_digest`). A file left by another version or other
    code is thus found under the same name and recognised as stale by its full key.

    Examples
    --------
    >>> from fttools.analysis.chunked import cache_keys
    >>> a = cache_keys({"x": 1, "fttools": "1.0"})
    >>> b = cache_keys({"x": 1, "fttools": "2.0"})
    >>> a[0] == b[0], a[1] == b[1]
    (True, False)
    """
    unversioned = {k: v for k, v in parameters.items() if k not in ("fttools", "code")}
    return store.parameters_key(unversioned), store.parameters_key(parameters)


def _chunk_path(directory: Path, index: int) -> Path:
    return directory / f"chunk-{index:05d}.npz"


def _fits(arrays: dict, n_samples: int) -> bool:
    """A saved chunk has one row per sample in every per-sample array."""
    return all(len(a) == n_samples for k, a in arrays.items() if not k.startswith(RECORDS_PREFIX))


def _joined(parts: list[dict], n_samples: int) -> dict[str, np.ndarray]:
    """The chunks' outputs concatenated in sample order, array by array."""
    out = {k: np.concatenate([part[k] for part in parts], axis=0) for k in parts[0]}
    for k, a in out.items():
        if not k.startswith(RECORDS_PREFIX) and len(a) != n_samples:  # pragma: no cover
            raise RuntimeError(f"{k}: {len(a)} rows for {n_samples} samples")
    return out


def run_chunks(
    evaluate: Callable[..., dict[str, np.ndarray]],
    samples: np.ndarray,
    *,
    parameters: dict,
    prefix: str,
    prepare: Callable[[Executor | None], tuple],
    finish: Callable[[dict[str, np.ndarray], tuple, str, float], object],
    load: Callable[[str, dict, dict[str, np.ndarray], RunRecord], object],
    run: RunOptions | None = None,
    prepare_step: str | None = None,
):
    """Evaluate ``evaluate(chunk, *context)`` on chunks of ``samples``, with the cache.

    Parameters
    ----------
    evaluate : callable
        A module-level function (it is sent to worker processes) returning a
        dict of arrays: one row per sample of the chunk, except arrays named
        ``records_*``, which hold any number of rows (findings).
    samples : numpy.ndarray, shape (N, ...)
    parameters : dict
        Everything that determines the result (JSON-ready), the fttools version
        under ``"fttools"``: it keys the result files (:func:`cache_keys`).
    prefix : str
        File names: ``<prefix>-<key>.npz`` and ``<prefix>-<key>.chunks/``.
    prepare : callable
        ``prepare(executor) -> context``, run once before the chunks (e.g. the
        analysis of ``x_d``, which may itself use the executor).
    finish : callable
        ``finish(arrays, context, key, elapsed, record) -> result``: the result
        from the joined arrays, the compute time (over all legs of a resumed
        run) and the :class:`RunRecord` of this call; it must have ``save(path)``.
    load : callable
        ``load(key, meta, arrays, record) -> result``: a finished result from its
        file, with the :class:`RunRecord` of this call.
    run : RunOptions, optional
        Where to run (:func:`executor_for`), the chunk size (default
        :data:`DEFAULT_CHUNK_SIZE`), the cache directory and the progress bar;
        default: this process, no cache. ``workers="auto"`` is the caller's to
        resolve (:func:`choose_workers` needs the run's work); here it is 1.
    prepare_step : str, optional
        If ``prepare`` does real work (e.g. ``"analysing x_d"``), its name: the
        progress bar then counts it as a first step, shown by this name, before
        the chunks.

    Returns
    -------
    The result of ``finish`` (or of ``load`` for a saved result).
    """
    run = RunOptions() if run is None else run
    chunk_size = DEFAULT_CHUNK_SIZE if run.chunk_size is None else run.chunk_size
    cache = run.cache
    start = time.perf_counter()
    name, key = cache_keys(parameters)
    final = chunk_dir = None
    if cache is not None:
        cache = Path(cache)
        if cache.exists() and not cache.is_dir():
            raise ValueError(f"cache must be a directory, {cache} is a file")
        final = cache / f"{prefix}-{name[:16]}.npz"
        chunk_dir = cache / f"{prefix}-{name[:16]}.chunks"
        found = store.load_if_current(final, key)
        if found is not None:
            return load(key, *found, RunRecord("loaded", 0, 0, time.perf_counter() - start))

    n = len(samples)
    chunks = [np.arange(a, min(a + chunk_size, n)) for a in range(0, n, chunk_size)]
    parts: dict[int, dict] = {}

    def chunk_key(k):
        # The chunk size is in the key: chunk k of another chunking holds other samples.
        return f"{key}:{chunk_size}:{k}"

    # The wall time of the earlier legs of an interrupted run: each chunk file holds the
    # compute time up to its completion, over all legs, so that the result's elapsed is
    # the whole computation's and not only this leg's (work lost at an interruption aside).
    earlier = 0.0
    if chunk_dir is not None:
        for k in range(len(chunks)):
            found = store.load_if_current(_chunk_path(chunk_dir, k), chunk_key(k))
            if found is not None and _fits(found[1], len(chunks[k])):
                parts[k] = found[1]
                earlier = max(earlier, float(found[0].get("seconds", 0.0)))

    def finished(k, part):
        parts[k] = part
        if chunk_dir is not None:
            seconds = earlier + time.perf_counter() - start
            meta = {"chunk": k, "seconds": seconds}
            store.save_arrays(_chunk_path(chunk_dir, k), chunk_key(k), part, meta)

    from tqdm import tqdm

    reused = len(parts)
    # The preparation (the analysis of x_d: seconds) is a step of the bar, so that the
    # bar says what is happening before the first chunk instead of sitting at 0.
    steps = int(prepare_step is not None)
    bar = tqdm(
        total=len(chunks) + steps,
        initial=reused,
        desc=f"{prefix}: {prepare_step}" if steps else prefix,
        unit="step" if steps else "chunk",
        disable=not run.progress,
        file=sys.stderr,
    )
    try:
        with executor_for(run.local_workers, run.scheduler, run.executor) as ex:
            context = prepare(ex)
            if steps:
                bar.set_description(prefix, refresh=False)
                bar.update()
            todo = [k for k in range(len(chunks)) if k not in parts]
            if ex is None:
                for k in todo:
                    finished(k, evaluate(samples[chunks[k]], *context))
                    bar.update()
            else:
                futures = {ex.submit(evaluate, samples[chunks[k]], *context): k for k in todo}
                try:
                    for future in as_completed(futures):
                        finished(futures[future], future.result())
                        bar.update()
                except BaseException as exc:
                    for future in futures:
                        future.cancel()
                    if isinstance(exc, BrokenExecutor):
                        exc.add_note(
                            "A worker process died (killed, out of memory, or - if this "
                            "happened at once - a script that runs a sweep with workers > 1 "
                            "without an `if __name__ == '__main__':` guard; workers are "
                            "spawned and import the main script)."
                        )
                    raise
    except BaseException as exc:
        if chunk_dir is not None:
            exc.add_note(
                f"{len(parts)} of {len(chunks)} chunks are finished and saved in "
                f"{chunk_dir}; run the same sweep again to resume."
            )
        raise
    finally:
        bar.close()

    arrays = _joined([parts[k] for k in range(len(chunks))], n)
    leg = time.perf_counter() - start
    local = run.local_workers if run.scheduler is None and run.executor is None else None
    record = RunRecord("resumed" if reused else "computed", len(chunks), reused, leg, local)
    result = finish(arrays, context, key, earlier + leg, record)
    if final is not None:
        result.save(final)
        for k in range(len(chunks)):
            _chunk_path(chunk_dir, k).unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            chunk_dir.rmdir()
    return result
