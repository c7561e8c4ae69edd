"""Benchmark of the analogous procedure for a given initial position (``fttools sweep --xi``).

One run measures

(a) the analysis of the candidate targets: one ``analyse_target`` per candidate
    (boxes and three sink scans each) against :func:`fttools.analysis.target.analyse_targets`
    (boxes per candidate, one sink scan per distance from the base, turned), on a
    subset of the paper's grid, with the largest difference of the sink-range ends;
(b) ``fttools sweep --xi 1.0 0.5`` over the paper's 2032 candidates in a fresh
    process (wall time including start-up; peak memory), on 1 and on 2 workers.

Usage::

    .venv/bin/python benchmarks/initial_benchmark.py [--subset 48]

Results are also written to ``benchmarks/results/initial_benchmark.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import fttools
from fttools import PlanarArm, paper
from fttools.analysis.grid import workspace_grid
from fttools.analysis.target import RADIUS_DIGITS, analyse_target, analyse_targets

RESULTS = Path(__file__).resolve().parent / "results"
XI = (1.0, 0.5)


def cli_initial(workers: int) -> dict:
    """``fttools sweep --xi 1.0 0.5`` in a fresh process: wall time and peak memory."""
    command = [str(Path(sys.executable).with_name("fttools")), "sweep", "--xi", *map(str, XI),
               "--workers", str(workers), "--quiet"]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"workers": workers, "wall_s": wall, "peak_rss_mib": peak}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--subset", type=int, default=48, help="candidates for comparison (a)")
    args = parser.parse_args(argv)
    print(f"fttools {fttools.__version__}, Python {platform.python_version()}, {platform.node()}")
    arm = PlanarArm(paper.LINKS)
    grid = workspace_grid(arm)
    radii = np.hypot(grid.x[:, 0], grid.x[:, 1])
    scans = len({round(float(r), RADIUS_DIGITS) for r in radii})
    pick = grid.x[np.linspace(0, len(grid) - 1, args.subset).astype(int)]
    analyse_target(arm, paper.XD)  # load the kernels first
    start = time.perf_counter()
    direct = [analyse_target(arm, x) for x in pick]
    t_direct = time.perf_counter() - start
    start = time.perf_counter()
    turned = analyse_targets(arm, pick)
    t_turned = time.perf_counter() - start
    worst = max(
        float(np.max(np.abs(np.subtract(a.intervals, b.intervals)), initial=0.0))
        for d, t in zip(direct, turned, strict=True)
        for a, b in zip(d.sink_ranges, t.sink_ranges, strict=True)
    )
    print(
        f"{args.subset} candidates: analyse_target each {t_direct:.2f} s, analyse_targets "
        f"{t_turned:.2f} s ({t_direct / t_turned:.1f}x); sink-range ends agree to {worst:.1e} rad"
    )
    print(f"the paper's grid: {len(grid)} candidates, {scans} distances from the base (sink scans)")
    runs = [cli_initial(workers) for workers in (1, 2)]
    for run in runs:
        print(
            f"fttools sweep --xi {XI[0]} {XI[1]} --workers {run['workers']}: {run['wall_s']:.1f} s "
            f"wall (start-up included), peak memory {run['peak_rss_mib']:.0f} MiB",
            flush=True,
        )
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "initial_benchmark.json"
    out.write_text(
        json.dumps(
            {
                "subset": args.subset,
                "analyse_target_s": t_direct,
                "analyse_targets_s": t_turned,
                "largest_sink_end_difference_rad": worst,
                "candidates": len(grid),
                "sink_scans": scans,
                "cli": runs,
            },
            indent=2,
        )
    )
    print(f"written to {out}")
    return 0 if worst <= 1e-7 else 1


if __name__ == "__main__":
    sys.exit(main())
