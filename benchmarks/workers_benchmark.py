"""Benchmark of local workers: from what size a sweep on two (or more) workers pays.

One run times ``fttools sweep --xd 1.5 1.5 --grid G --workers W --quiet`` in
fresh processes (wall time including start-up, imports and the analysis of x_d;
no cache) at several grid sizes, on each number of workers, ``--repeat`` times
each in turn (W = 1, 2, 1, 2, ...: a change of the machine's load falls on
both), and prints the medians, where more workers begin to pay (the smallest
grid from which they win at every larger grid tried) and the 1-minute load
average before each run: on a machine busy with other work, workers only
compete for its cores. Beside them, what ``--workers auto`` chooses for each
grid, on this machine and with no load (:func:`fttools.analysis.chunked.choose_workers`,
whose ``PARALLEL_WORK`` comes from this benchmark).

Usage::

    .venv/bin/python benchmarks/workers_benchmark.py [--grids 8 16 26 36 52] [--workers 1 2]
        [--repeat 5] [--configs 48] [--points 51]

Results are also written to ``benchmarks/results/workers_benchmark.json`` (or ``--out``).
Run it on a quiet machine: the load average it prints says whether it was.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import fttools
from fttools import PlanarArm, paper
from fttools.analysis.chunked import PARALLEL_WORK, choose_workers
from fttools.analysis.grid import workspace_grid

RESULTS = Path(__file__).resolve().parent / "results"


def load_average() -> float | None:
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):  # pragma: no cover - Windows
        return None


def usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def cli_sweep(grid: int, workers: int, configs: int, points: int) -> dict:
    """``fttools sweep --xd 1.5 1.5 --grid G --workers W`` in a fresh process, no cache."""
    command = [sys.executable, "-m", "fttools", "sweep", "--xd", *map(str, paper.XD),
               "--grid", str(grid), "--configs", str(configs), "--points", str(points),
               "--workers", str(workers), "--quiet"]  # fmt: skip
    load = load_average()
    start = time.perf_counter()
    environment = {**os.environ, "FTTOOLS_CACHE": ""}
    subprocess.run(command, check=True, capture_output=True, env=environment)
    return {"grid": grid, "workers": workers, "wall_s": time.perf_counter() - start, "load1": load}


def pays_from(medians: dict, grids: list[int], workers: int) -> int | None:
    """The smallest grid from which ``workers`` beat one at that grid and every larger one."""
    start = None
    for grid in sorted(grids, reverse=True):
        if medians[grid][workers] < medians[grid][1]:
            start = grid
        else:
            break
    return start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--grids", nargs="+", type=int, default=[8, 16, 26, 36, 52])
    parser.add_argument("--workers", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--repeat", type=int, default=5, help="runs per grid and workers")
    parser.add_argument("--configs", type=int, default=48)
    parser.add_argument("--points", type=int, default=51)
    parser.add_argument("--out", type=Path, default=RESULTS / "workers_benchmark.json")
    args = parser.parse_args(argv)
    counts = sorted(set(args.workers) | {1})

    cpus = usable_cpus()
    load = load_average()
    print(f"fttools {fttools.__version__}, Python {platform.python_version()}, {platform.node()}, "
          f"{cpus} usable CPUs, load average {'n/a' if load is None else f'{load:.2f}'} before "
          "the runs", flush=True)  # fmt: skip
    runs = []
    for grid in args.grids:
        for _ in range(args.repeat):
            for workers in counts:
                runs.append(cli_sweep(grid, workers, args.configs, args.points))

    def median(grid, w):
        return statistics.median(
            r["wall_s"] for r in runs if r["grid"] == grid and r["workers"] == w
        )

    medians = {grid: {w: median(grid, w) for w in counts} for grid in args.grids}
    loads = [r["load1"] for r in runs if r["load1"] is not None]
    arm = PlanarArm()
    print(f"fttools sweep --xd 1.5 1.5 --grid G, median of {args.repeat} fresh processes (s):")
    columns = "".join(f"  {w} worker{'s' if w > 1 else ' '}" for w in counts)
    print(f"  grid  samples     work{columns}  auto (idle)")
    rows = []
    for grid in args.grids:
        samples = len(workspace_grid(arm, grid))
        work = samples * args.configs
        auto = choose_workers(work, cpus=cpus, load=0.0)[0]
        times = "".join(f"  {medians[grid][w]:9.2f}" for w in counts)
        print(f"  {grid:4d}  {samples:7d}  {work:7d}{times}  {auto:4d}")
        rows.append({"grid": grid, "samples": samples, "work": work, "auto_idle": auto,
                     "median_s": {str(w): medians[grid][w] for w in counts}})  # fmt: skip
    verdict = {}
    for w in counts[1:]:
        grid = pays_from(medians, args.grids, w)
        verdict[str(w)] = grid
        print(f"{w} workers pay " + (f"from grid {grid}" if grid else "at no grid tried")
              + f" (auto's threshold: work {PARALLEL_WORK}, samples x configurations)")  # fmt: skip
    if loads:
        print(f"load average during the runs: {min(loads):.2f} to {max(loads):.2f} "
              f"(on {cpus} CPUs; above about {cpus - 1.5:.1f} auto keeps one worker)")  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "fttools": fttools.__version__, "node": platform.node(), "cpus": cpus,
        "repeat": args.repeat, "configs": args.configs, "points": args.points,
        "parallel_work": PARALLEL_WORK, "rows": rows, "pays_from_grid": verdict, "runs": runs,
    }, indent=2))  # fmt: skip
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
