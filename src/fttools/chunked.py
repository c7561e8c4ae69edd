"""The chunk driver: many samples in chunks, on any executor, saved as they finish, resumed.

A grid analysis (the sweep of §V, the truth) evaluates a function on chunks of
samples. :func:`run_chunks` runs those chunks in this process, on local
processes or on a Dask cluster (:func:`executor_for`), saves every finished
chunk under a key of everything that determines it (:func:`cache_keys`), and on
a second run with the same parameters returns the saved result or resumes from
the saved chunks. Files are written atomically (:mod:`fttools.store`); a stale,
foreign or corrupt file is recomputed with a warning.

Nothing here knows what a chunk computes: the caller passes the function, the
samples, the parameters that key the result, and how to build the result.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import sys
import time
from collections.abc import Callable
from concurrent.futures import BrokenExecutor, Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from . import store
from .validation import as_int

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "RunOptions",
    "cache_keys",
    "executor_for",
    "process_pool",
    "run_chunks",
]

#: Initial positions per task of a sweep: large enough that the batched engine
#: runs at full speed, small enough that a worker's chunk takes seconds.
DEFAULT_CHUNK_SIZE = 128
RECORDS_PREFIX = store.RECORDS_PREFIX


@dataclass(frozen=True)
class RunOptions:
    """Where and how a chunked analysis runs; checked when made.

    Attributes
    ----------
    workers : int
        Local processes (default 1: this process).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``) to run on instead.
    executor : concurrent.futures.Executor, optional
        Any executor to run on instead (not shut down here).
    chunk_size : int
        Samples per task.
    cache : str or Path, optional
        Directory for the finished result and the chunks of an unfinished one.
    progress : bool
        A progress bar on stderr.

    Examples
    --------
    >>> from fttools.chunked import RunOptions
    >>> RunOptions(workers=2, scheduler="tcp://localhost:8786")
    Traceback (most recent call last):
    ...
    ValueError: choose one of workers > 1, scheduler and executor
    """

    workers: int = 1
    scheduler: str | None = None
    executor: Executor | None = None
    chunk_size: int = DEFAULT_CHUNK_SIZE
    cache: str | Path | None = None
    progress: bool = False

    def __post_init__(self):
        object.__setattr__(self, "workers", as_int(self.workers, "workers", minimum=1))
        object.__setattr__(self, "chunk_size", as_int(self.chunk_size, "chunk_size", minimum=1))
        places = sum(x is not None for x in (self.scheduler, self.executor)) + (self.workers > 1)
        if places > 1:
            raise ValueError("choose one of workers > 1, scheduler and executor")

    @classmethod
    def from_keywords(cls, keywords: dict) -> tuple[RunOptions, dict]:
        """The run options among ``keywords``, and the other keywords."""
        names = {f.name for f in fields(cls)}
        mine = {k: v for k, v in keywords.items() if k in names}
        return cls(**mine), {k: v for k, v in keywords.items() if k not in names}


def process_pool(workers: int) -> ProcessPoolExecutor | None:
    """``workers`` local processes as an executor, or ``None`` (this process) for one.

    The processes are *spawned*: clean interpreters, never a fork of a process
    with threads (Jupyter, BLAS). The caller shuts the pool down (``with pool:``
    or ``pool.shutdown()``). A script that uses it must guard its main code with
    ``if __name__ == "__main__":`` (spawned workers import it).

    Examples
    --------
    >>> from fttools.chunked import process_pool
    >>> process_pool(1) is None
    True
    >>> pool = process_pool(2)
    >>> pool.shutdown()
    """
    workers = as_int(workers, "workers", minimum=1)
    if workers == 1:
        return None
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
    (:func:`fttools.store.code_digest`). A file left by another version or other
    code is thus found under the same name and recognised as stale by its full key.

    Examples
    --------
    >>> from fttools.chunked import cache_keys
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
    load: Callable[[str, dict, dict[str, np.ndarray]], object],
    run: RunOptions | None = None,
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
        ``finish(arrays, context, key, elapsed) -> result``: the result from
        the joined arrays; it must have ``save(path)``.
    load : callable
        ``load(key, meta, arrays) -> result``: a finished result from its file.
    run : RunOptions, optional
        Where to run (:func:`executor_for`), the chunk size, the cache directory
        and the progress bar; default: this process, no cache.

    Returns
    -------
    The result of ``finish`` (or of ``load`` for a saved result).
    """
    run = RunOptions() if run is None else run
    chunk_size, cache = run.chunk_size, run.cache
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
            return load(key, *found)

    start = time.perf_counter()
    n = len(samples)
    chunks = [np.arange(a, min(a + chunk_size, n)) for a in range(0, n, chunk_size)]
    parts: dict[int, dict] = {}

    def chunk_key(k):
        # The chunk size is in the key: chunk k of another chunking holds other samples.
        return f"{key}:{chunk_size}:{k}"

    if chunk_dir is not None:
        for k in range(len(chunks)):
            found = store.load_if_current(_chunk_path(chunk_dir, k), chunk_key(k))
            if found is not None and _fits(found[1], len(chunks[k])):
                parts[k] = found[1]

    def finished(k, part):
        parts[k] = part
        if chunk_dir is not None:
            store.save_arrays(_chunk_path(chunk_dir, k), chunk_key(k), part, {"chunk": k})

    from tqdm import tqdm

    bar = tqdm(
        total=len(chunks),
        initial=len(parts),
        desc=prefix,
        unit="chunk",
        disable=not run.progress,
        file=sys.stderr,
    )
    try:
        with executor_for(run.workers, run.scheduler, run.executor) as ex:
            context = prepare(ex)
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
    result = finish(arrays, context, key, time.perf_counter() - start)
    if final is not None:
        result.save(final)
        for k in range(len(chunks)):
            _chunk_path(chunk_dir, k).unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            chunk_dir.rmdir()
    return result
