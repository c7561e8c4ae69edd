"""Benchmark of the §V workspace sweep: the fttools engine against a plain reference.

One run measures

(a) the plain reference (:func:`fttools.reference.reference_evaluate`: one
    ``scipy.integrate.solve_ivp`` call per nominal trajectory and per
    brute-force failure, scalar range tests; fed the engine's start
    configurations and analysis of x_d, so both evaluate the same points) and
(b) the batched engine (:func:`fttools.analysis.sweep.evaluate_samples`)

on the same subset of initial positions, checks that both give the same
measures and prints the speed ratio — for the paper's case (unit arm,
x_d = [1.5, 1.5], default discretisation) and for an arm whose target needs
brute-force checks (links 1, 0.7, 0.4; x_d = [0.735, 0.735]). The analysis of
x_d (boxes, sink ranges) is shared and timed on its own.

It then times the whole default sweep of the paper's case (2032 samples, every
measure for every joint and an arbitrary joint, brute-force checks included):

* stage by stage, in one process, chunk by chunk as the sweep runs them — the
  analysis of x_d, the sampling of the self-motion manifolds, the nominal
  trajectories, the range tests, the brute-force checks and the measures
  (the public functions :func:`fttools.analysis.procedure.procedure_flags` calls, in
  its order);
* as a user runs it, ``fttools sweep --xd 1.5 1.5`` in a fresh process (wall
  time including start-up, imports and the analysis of x_d), on 1 and on 2
  worker processes, with its peak memory (maximum resident set size).

Usage::

    .venv/bin/python benchmarks/sweep_benchmark.py [--subset 128] [--brute-subset 4]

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
from fttools.analysis.chunked import DEFAULT_CHUNK_SIZE
from fttools.analysis.grid import workspace_grid
from fttools.analysis.measures import MEASURES, case_measures
from fttools.analysis.procedure import NOT_SIMULATED, PointFlags, point_guarantees
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import evaluate_samples
from fttools.analysis.target import analyse_target
from fttools.reference import reference_evaluate
from fttools.theory.healthy import healthy_motion
from fttools.theory.motion import simulate_motion
from fttools.theory.outcomes import Outcome
from fttools.theory.sampling import self_motion_samples, self_motion_samples_many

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


def breakdown(arm, xd, settings, chunk_size=DEFAULT_CHUNK_SIZE) -> dict:
    """Seconds per stage of the default sweep, chunk by chunk as :func:`sweep` runs it."""
    seconds = dict.fromkeys(STAGES, 0.0)
    last = [time.perf_counter()]

    def lap(stage):
        now = time.perf_counter()
        seconds[stage] += now - last[0]
        last[0] = now

    target = analyse_target(arm, xd, law=settings.law, zero_band=settings.zero_band)
    lap("target analysis")
    grid = workspace_grid(arm)
    for a in range(0, len(grid), chunk_size):
        x = grid.x[a : a + chunk_size]
        q0, owner = self_motion_samples_many(arm, x, settings.configs)
        lap("sampling")
        nominal = healthy_motion(arm, q0, xd, n_points=settings.n_points, law=settings.law)
        valid = ~nominal.singular
        q = nominal.q[valid]
        lap("trajectories")
        reach, check = point_guarantees(target, q, settings.reachability)
        lap("range tests")
        converge = reach.copy()
        outcome = np.full(reach.shape, NOT_SIMULATED)
        for i in range(arm.n):
            where = np.nonzero(check[..., i])
            if where[0].size:
                locked = np.zeros((where[0].size, arm.n), dtype=bool)
                locked[:, i] = True
                result = simulate_motion(arm, q[where], xd, failed=locked, law=settings.law)
                converge[where[0], where[1], i] = result.outcome == Outcome.CORRECT
                outcome[where[0], where[1], i] = result.outcome
        lap("brute force")
        flags = PointFlags(
            q=q,
            owner=owner[valid],
            n_samples=len(x),
            configurations=np.bincount(owner, minlength=len(x)),
            reach=reach,
            check=check,
            converge=converge,
            outcome=outcome,
        )
        case_measures(flags, reach, converge, settings)
        lap("measures")
    return seconds


#: The stages of procedure_flags and case_measures, in order.
STAGES = ("target analysis", "sampling", "trajectories", "range tests", "brute force", "measures")


def cli_sweep(workers: int) -> dict:
    """``fttools sweep --xd 1.5 1.5`` in a fresh process: wall time and peak memory."""
    command = [str(Path(sys.executable).with_name("fttools")), "sweep", "--xd",
               *map(str, paper.XD), "--workers", str(workers), "--quiet"]  # fmt: skip
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"workers": workers, "wall_s": wall, "peak_rss_mib": peak}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--subset", type=int, default=128, help="samples for the paper's case")
    parser.add_argument(
        "--brute-subset", type=int, default=4, help="samples for the brute-force case"
    )
    args = parser.parse_args(argv)

    print(f"fttools {fttools.__version__}, Python {platform.python_version()}, {platform.node()}")
    rows = [
        compare(f"paper (unit arm, x_d = {paper.XD.tolist()})", PlanarArm(), paper.XD, args.subset,
                SweepSettings()),
        compare("brute force (links 1, 0.7, 0.4; x_d = [0.735, 0.735])",
                PlanarArm([1.0, 0.7, 0.4]), [0.735, 0.735], args.brute_subset,
                SweepSettings(configs=8, n_points=21)),
    ]  # fmt: skip
    stages = breakdown(PlanarArm(), paper.XD, SweepSettings())
    total = sum(stages.values())
    print(f"default sweep of the paper's case, stage by stage (1 process): {total:.2f} s")
    for name, sec in stages.items():
        print(f"  {name:16s} {sec:7.2f} s  ({100 * sec / total:4.1f} %)")
    runs = [cli_sweep(workers) for workers in (1, 2)]
    for run in runs:
        print(
            f"fttools sweep --xd 1.5 1.5 --workers {run['workers']}: {run['wall_s']:.1f} s wall "
            f"(start-up and analysis of x_d included), peak memory {run['peak_rss_mib']:.0f} MiB",
            flush=True,
        )
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "sweep_benchmark.json"
    out.write_text(
        json.dumps({"comparisons": rows, "stages_s": stages, "cli_sweep": runs}, indent=2)
    )
    print(f"written to {out}")
    ok = all(r["largest_measure_difference_pct"] <= 1e-9 and r["same_counts"] for r in rows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
