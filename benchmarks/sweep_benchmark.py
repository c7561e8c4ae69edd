"""Benchmark of the §V workspace sweep: the fttools engine against a plain reference.

One run measures

(a) the plain reference (:func:`fttools.reference.reference_evaluate`: one
    ``scipy.integrate.solve_ivp`` call per nominal trajectory and per
    brute-force failure, scalar range tests; fed the engine's start
    configurations and analysis of x_d, so both evaluate the same points) and
(b) the batched engine (:func:`fttools.workspace.evaluate_samples`)

on the same subset of initial positions, checks that both give the same
measures and prints the speed ratio — for the paper's case (unit arm,
x_d = [1.5, 1.5], default discretisation) and for an arm whose target needs
brute-force checks (links 1, 0.7, 0.4; x_d = [0.735, 0.735]). The analysis of
x_d (boxes, sink ranges) is shared and timed on its own.

It then runs the whole default sweep of the paper's case (2032 samples, every
measure for every joint and an arbitrary joint, brute-force checks included)
in a fresh process and prints its wall time and peak memory (maximum
resident set size).

Usage::

    .venv/bin/python benchmarks/sweep_benchmark.py [--subset 128] [--brute-subset 4] [--workers 1]

Results are also written to ``benchmarks/results/sweep_benchmark.json``.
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
from fttools.measures import MEASURES
from fttools.reference import reference_evaluate
from fttools.selfmotion import self_motion_samples
from fttools.workspace import SweepSettings, analyse_target, evaluate_samples, sweep, workspace_grid

RESULTS = Path(__file__).resolve().parent / "results"


def timed(fn, *args, **kw):
    start = time.perf_counter()
    out = fn(*args, **kw)
    return out, time.perf_counter() - start


def largest_difference(a: dict, b: dict) -> float:
    diffs = [np.nanmax(np.abs(a[m] - b[m]), initial=0.0) for m in MEASURES]
    nan_mismatch = any(np.any(np.isnan(a[m]) != np.isnan(b[m])) for m in MEASURES)
    return float("inf") if nan_mismatch else float(max(diffs))


def compare(label, arm, xd, n_samples, settings):
    target, t_target = timed(analyse_target, arm, xd)
    grid = workspace_grid(arm)
    x = grid.x[np.linspace(0, len(grid) - 1, n_samples).astype(int)]
    fast, t_fast = timed(evaluate_samples, arm, xd, x, target, settings)
    # The engine's start configurations and target, so that "same measures" means exact
    # agreement of the trajectories, range tests, brute force and measures.
    starts = [np.vstack(self_motion_samples(arm, xi, settings.configs)) for xi in x]
    plain, t_plain = timed(
        reference_evaluate, arm, xd, x, settings, target=target, configurations=starts
    )
    diff = largest_difference(fast, plain)
    row = {
        "case": label,
        "samples": int(n_samples),
        "configurations": int(fast["configurations"].sum()),
        "brute_force_checks": int(fast["brute_force"].sum()),
        "settings": settings.to_dict(),
        "target_analysis_s": t_target,
        "reference_s": t_plain,
        "engine_s": t_fast,
        "speedup": t_plain / t_fast,
        "largest_measure_difference_pct": diff,
        "same_counts": all(
            np.array_equal(fast[k], plain[k])
            for k in ("configurations", "valid", "brute_force", "brute_force_failed")
        ),
    }
    print(
        f"{label}: {n_samples} samples, {row['configurations']} configurations, "
        f"{row['brute_force_checks']} brute-force checks\n"
        f"  reference {t_plain:8.2f} s | engine {t_fast:6.3f} s | "
        f"speed-up {row['speedup']:6.0f}x | largest measure difference {diff:.2e} pp | "
        f"counts equal: {row['same_counts']}\n"
        f"  (analysis of x_d, shared: {t_target:.1f} s)",
        flush=True,
    )
    return row


def full_sweep(workers: int) -> dict:
    arm = PlanarArm()
    result, wall = timed(sweep, arm, paper.XD, workers=workers)
    usage = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {
        "samples": len(result),
        "configurations": int(result.configurations.sum()),
        "brute_force_checks": int(result.brute_force.sum()),
        "workers": workers,
        "wall_s": wall,
        "peak_rss_mib": max(usage, children) / 1024,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--subset", type=int, default=128, help="samples for the paper's case")
    parser.add_argument(
        "--brute-subset", type=int, default=4, help="samples for the brute-force case"
    )
    parser.add_argument("--workers", type=int, default=1, help="processes for the full sweep")
    parser.add_argument("--full-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.full_only:
        print(json.dumps(full_sweep(args.workers)))
        return 0

    print(f"fttools {fttools.__version__}, Python {platform.python_version()}, {platform.node()}")
    rows = [
        compare(f"paper (unit arm, x_d = {paper.XD.tolist()})", PlanarArm(), paper.XD, args.subset,
                SweepSettings()),
        compare("brute force (links 1, 0.7, 0.4; x_d = [0.735, 0.735])",
                PlanarArm([1.0, 0.7, 0.4]), [0.735, 0.735], args.brute_subset,
                SweepSettings(configs=8, points=21)),
    ]  # fmt: skip
    child = subprocess.run(
        [sys.executable, __file__, "--full-only", "--workers", str(args.workers)],
        capture_output=True,
        text=True,
        check=True,
    )
    full = json.loads(child.stdout.strip().splitlines()[-1])
    print(
        f"full default sweep ({full['samples']} samples, {full['configurations']} configurations, "
        f"{full['brute_force_checks']} brute-force checks, {full['workers']} worker(s)): "
        f"{full['wall_s']:.1f} s wall, peak memory {full['peak_rss_mib']:.0f} MiB"
    )
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "sweep_benchmark.json"
    out.write_text(json.dumps({"comparisons": rows, "full_sweep": full}, indent=2))
    print(f"written to {out}")
    ok = all(r["largest_measure_difference_pct"] <= 1e-9 and r["same_counts"] for r in rows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
