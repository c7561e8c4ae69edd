"""Time the book's chapters on a cold and on a warm result cache.

Executes every notebook in ``notebooks/`` with nbclient, as ``make test`` (nbval) and ``make
book`` (jupyter-book) do: the working directory is ``notebooks/`` and ``FTTOOLS_CACHE`` points
to a fresh temporary directory, so that the first pass starts from an empty result cache (every
sweep is computed once, and chapters that ask for a sweep an earlier chapter computed load it)
and the second pass finds every sweep there. Prints the seconds per chapter for both passes and
the totals, and writes ``benchmarks/results/book_benchmark.json``.

    .venv/bin/python benchmarks/book_benchmark.py [NOTEBOOK ...] [--timeout S] [--json PATH]

The times are wall times of whole notebooks, kernel start included; on a shared machine they
are noisy. If the fttools source changes while this runs, results of the first pass are stale
in the second (their key holds a digest of the code) and are recomputed; the script says so.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

import fttools
from fttools.util.store import code_digest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = ROOT / "notebooks"
RESULTS = ROOT / "benchmarks" / "results" / "book_benchmark.json"


def source_digest() -> str:
    """The fttools code digest now (``code_digest`` is cached per process, so bypass it)."""
    return code_digest.__wrapped__()


def result_files(cache: Path) -> set[str]:
    return {p.name for p in cache.glob("*.npz")} if cache.is_dir() else set()


def execute(path: Path, timeout: int) -> float:
    """Run one notebook top to bottom in a fresh kernel; its wall time in seconds."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}
    )
    start = time.perf_counter()
    client.execute()
    return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("notebooks", nargs="*", help="notebook names (default: every chapter)")
    parser.add_argument("--timeout", type=int, default=1800, help="seconds per cell (1800)")
    parser.add_argument("--json", type=Path, default=RESULTS, help=f"output (default {RESULTS})")
    args = parser.parse_args(argv)
    paths = sorted(NOTEBOOKS.glob("*.ipynb"))
    if args.notebooks:
        wanted = {Path(n).stem for n in args.notebooks}
        paths = [p for p in paths if p.stem in wanted]
        missing = wanted - {p.stem for p in paths}
        if missing:
            print(f"no such notebook in {NOTEBOOKS}: {', '.join(sorted(missing))}", file=sys.stderr)
            return 2
    args.json.parent.mkdir(parents=True, exist_ok=True)

    digest_before = source_digest()
    rows = {p.stem: {"notebook": p.name} for p in paths}
    with tempfile.TemporaryDirectory(prefix="fttools-book-cache-") as tmp:
        cache = Path(tmp)
        os.environ["FTTOOLS_CACHE"] = str(cache)  # inherited by every kernel
        for run in ("cold", "warm"):
            for path in paths:
                before = result_files(cache)
                seconds = execute(path, args.timeout)
                written = sorted(result_files(cache) - before)
                rows[path.stem][f"{run}_seconds"] = round(seconds, 2)
                rows[path.stem][f"{run}_results_written"] = len(written)
                print(
                    f"{run:4}  {path.stem:16} {seconds:8.1f} s  "
                    f"{len(written)} result file(s) written",
                    flush=True,
                )
        cached = len(result_files(cache))
    digest_after = source_digest()

    cold = sum(r["cold_seconds"] for r in rows.values())
    warm = sum(r["warm_seconds"] for r in rows.values())
    print()
    print(f"{'chapter':18} {'cold (s)':>9} {'warm (s)':>9}")
    for name, r in rows.items():
        print(f"{name:18} {r['cold_seconds']:9.1f} {r['warm_seconds']:9.1f}")
    print(f"{'total':18} {cold:9.1f} {warm:9.1f}")
    print(f"{cached} result file(s) in the cache after both passes")
    changed = digest_before != digest_after
    if changed:
        print(
            "warning: the fttools source changed during the run; the warm pass recomputed "
            "results of the old code",
            file=sys.stderr,
        )

    report = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": {
            "python": platform.python_version(),
            "platform": f"{platform.system()} {platform.machine()}",
            "cpu_count": os.cpu_count(),
            "load_average_at_end": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        },
        "fttools": fttools.__version__,
        "code_digest": digest_before,
        "code_changed_during_run": changed,
        "chapters": list(rows.values()),
        "totals": {"cold_seconds": round(cold, 2), "warm_seconds": round(warm, 2)},
        "result_files": cached,
    }
    args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"written {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
