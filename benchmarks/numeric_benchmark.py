"""Benchmark of the numeric engine of §III–§IV for arms with one degree of redundancy (issue 28).

One run measures, for the paper's 3R arm and x_d (where the closed form is the
reference) and for the four-link pose arm of Chapter 12:

(a) the target analysis of §V step 1 — the boxes and the sink range of every joint —
    with ``method="numeric"`` (the tracer from its covering, Newton on eqs. 8–9, the
    sink scan by continuation in the lock angle), and for the 3R arm with the closed
    form beside it, with the largest difference of box bounds and sink-range ends;
(b) its parts: the boxes, and the sink scan of each joint.

Then §V on the class:

(c) the sweep of the 3R arm on the sweep benchmark's subsets (the paper's case, 128 samples,
    and the brute-force case, 4 samples; default discretisation) with the numeric target
    analysis against the closed form's: the counts must be equal, the measures within 1e-9 pp;
(d) the 4R pose sweep at the default grid (x_d's orientation): on ``--pose-samples`` samples
    spread over the grid (default 64), with the compiled chain kernels and with the numpy
    engine and paths (the reference; on a quarter of those samples), extrapolated to the
    whole grid, and what dominates it (the brute-force simulations alone: their time, the
    locks, steps a lock and time a step); ``--full`` runs the whole grid on the kernels.

The issue's targets: numeric target analysis ≤ 1 s for the planar 3R arm, ≤ 2 s for the
4R pose arm; the 4R pose sweep at the default grid ≤ 30 s on one worker. Speed is measured
here, never by a timed test.

Usage::

    .venv/bin/python benchmarks/numeric_benchmark.py [--pose-samples 64] [--full]

Results are also written to ``benchmarks/results/numeric_benchmark.json``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import fttools
from fttools import PlanarArm, analyse_target, bounding_boxes, paper
from fttools.analysis.grid import workspace_grid
from fttools.analysis.procedure import procedure_flags
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import sweep
from fttools.theory.healthy import healthy_motion
from fttools.theory.motion import simulate_motion
from fttools.theory.sampling import self_motion_samples_many
from fttools.theory.sink_scan_numeric import scan_sink_range_numeric

RESULTS = Path(__file__).resolve().parent / "results"
CASES = {
    "3R (paper)": (PlanarArm(paper.LINKS), np.asarray(paper.XD, dtype=np.float64)),
    "4R pose (Chapter 12)": (
        PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose"),
        np.array([1.2, 0.9, 0.5]),
    ),
}


def _timed(function, *args, **kwargs):
    start = time.perf_counter()
    out = function(*args, **kwargs)
    return out, time.perf_counter() - start


def _largest_gap(a, b) -> float:
    """Largest difference of the ends of two analyses' reachable and sink ranges (rad)."""
    gaps = [0.0]
    for x, y in zip((*a.reachable, *a.sink_ranges), (*b.reachable, *b.sink_ranges), strict=True):
        ex, ey = np.array(x.intervals), np.array(y.intervals)
        if ex.shape != ey.shape:
            return float("inf")
        if ex.size:
            gaps.append(float(np.max(np.abs(ex - ey))))
    return max(gaps)


def _sweep_check(report) -> None:
    """(c): the 3R sweep with the numeric target analysis against the closed form's."""
    out = {}
    for name, arm, xd, count in (
        ("paper", PlanarArm(paper.LINKS), np.asarray(paper.XD, dtype=np.float64), 128),
        ("brute-force", PlanarArm([1.0, 0.7, 0.4]), np.array([0.735, 0.735]), 4),
    ):
        grid = workspace_grid(arm)
        grid = grid.subset(np.linspace(0, len(grid) - 1, count).astype(int))
        results = {}
        for method in ("closed_form", "numeric"):
            target = analyse_target(arm, xd, method=method)
            results[method] = sweep(arm, xd, grid=grid, target=target)
        a, b = results["closed_form"], results["numeric"]
        counts_equal = all(np.array_equal(a.counts[k], b.counts[k]) for k in a.counts)
        gap = max(
            float(np.nanmax(np.abs(a.measure(m, c) - b.measure(m, c)), initial=0.0))
            for m in a.MEASURE_NAMES
            for c in a.cases
        )
        out[name] = {"samples": count, "counts_equal": counts_equal, "largest_gap_pp": gap,
                     "brute_force": int(a.brute_force.sum())}  # fmt: skip
        print(f"3R sweep, {name} case ({count} samples, {int(a.brute_force.sum())} brute-force "
              f"checks): numeric target analysis gives equal counts: {counts_equal}; measures "
              f"agree to {gap:.1e} pp")  # fmt: skip
    report["sweep_3r_numeric_target"] = out


def _pose_sweep(report, samples: int, full: bool) -> None:
    """(d): the 4R pose sweep at the default grid, kernels and numpy reference."""
    arm, xd = CASES["4R pose (Chapter 12)"]
    target = analyse_target(arm, xd)
    grid = workspace_grid(arm, orientation=float(xd[2]))
    pick = grid.subset(np.linspace(0, len(grid) - 1, samples).astype(int))
    sweep(arm, xd, grid=pick.subset([0]), target=target)  # warm: the kernels' first load
    kernel, t_kernel = _timed(sweep, arm, xd, grid=pick, target=target)
    # The reference on a quarter of the samples, stage by stage as procedure_flags runs
    # them, on the numpy engine and paths; its outcomes against the kernels' at every point.
    few = pick.subset(np.arange(0, samples, 4))
    settings = SweepSettings()
    flags = procedure_flags(arm, xd, few.x, target, settings)
    start = time.perf_counter()
    q0, _ = self_motion_samples_many(arm, few.x, settings.configs)
    nominal = healthy_motion(arm, q0, xd, n_points=settings.n_points, engine="numpy")
    q = nominal.q[~nominal.singular]
    where = np.nonzero(flags.check[..., 0])  # this arm's sink ranges: joint 1's only
    locked = np.zeros((where[0].size, arm.n), dtype=bool)
    locked[:, 0] = True
    motions = simulate_motion(arm, q[where], xd, failed=locked, unreachable="stop", certify=True,
                              engine="numpy")  # fmt: skip
    t_reference = time.perf_counter() - start
    assert not flags.check[..., 1:].any(), "the benchmark compares joint 1's checks only"
    equal = bool(np.array_equal(motions.outcome, flags.outcome[where[0], where[1], 0]))
    # What dominates: the brute-force simulations of the same samples on the kernels, alone
    # (as the sweep runs them: certified where provable), with their steps.
    everything = procedure_flags(arm, xd, pick.x, target, settings)
    t_brute, locks, steps = 0.0, 0, 0
    for i in range(arm.n):
        at = np.nonzero(everything.check[..., i])
        if not at[0].size:
            continue
        lock = np.zeros((at[0].size, arm.n), dtype=bool)
        lock[:, i] = True
        done, t = _timed(simulate_motion, arm, everything.q[at], xd, failed=lock,
                         unreachable="stop", certify=True)  # fmt: skip
        t_brute, locks, steps = t_brute + t, locks + at[0].size, steps + int(done.steps.sum())
    per_kernel, per_reference = t_kernel / len(pick), t_reference / len(few)
    out = {
        "grid_samples": len(grid), "samples": len(pick), "kernel_s": t_kernel,
        "kernel_whole_grid_estimate_s": per_kernel * len(grid),
        "numpy_samples": len(few), "numpy_s": t_reference,
        "numpy_whole_grid_estimate_s": per_reference * len(grid),
        "brute_force_per_sample": float(kernel.brute_force.sum() / len(pick)),
        "numpy_outcomes_equal_kernels": equal,
        "brute_force_s": t_brute, "brute_force_locks": locks,
        "brute_force_steps_per_lock": steps / max(locks, 1),
        "brute_force_us_per_step": 1e6 * t_brute / max(steps, 1),
    }  # fmt: skip
    print(f"4R pose sweep, default grid ({len(grid)} samples): kernels {t_kernel:.1f} s on "
          f"{len(pick)} samples -> {per_kernel * len(grid):.0f} s for the grid; numpy "
          f"{t_reference:.1f} s on {len(few)} -> {per_reference * len(grid):.0f} s; the same "
          f"outcomes: {equal}; {out['brute_force_per_sample']:.0f} brute-force checks a "
          "sample")  # fmt: skip
    print(f"  of which the brute force: {t_brute:.1f} s ({100 * t_brute / t_kernel:.0f} %), "
          f"{locks} simulated locks, {out['brute_force_steps_per_lock']:.0f} steps a lock, "
          f"{out['brute_force_us_per_step']:.1f} us a step")  # fmt: skip
    if full:
        _, t_whole = _timed(sweep, arm, xd, grid=grid, target=target)
        out["kernel_whole_grid_s"] = t_whole
        print(f"4R pose sweep, whole default grid on the kernels: {t_whole:.1f} s")
    report["pose_sweep"] = out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pose-samples", type=int, default=64)
    parser.add_argument("--full", action="store_true", help="the whole pose grid on the kernels")
    args = parser.parse_args()
    print(f"fttools {fttools.__version__}, Python {platform.python_version()}, {platform.node()}")
    report = {"fttools": fttools.__version__, "cases": {}}
    for name, (arm, xd) in CASES.items():
        analyse_target(arm, xd, method="numeric")  # warm: imports, first-call costs
        numeric, t_numeric = _timed(analyse_target, arm, xd, method="numeric")
        _, t_boxes = _timed(bounding_boxes, arm, xd, method="numeric")
        scans = [_timed(scan_sink_range_numeric, arm, xd, j)[1] for j in range(1, arm.n + 1)]
        case = {"numeric_s": t_numeric, "boxes_s": t_boxes, "sink_scans_s": scans}
        line = (
            f"{name}: numeric target analysis {t_numeric:.2f} s (boxes {t_boxes:.2f} s, sink "
            f"scans {', '.join(f'{t:.2f}' for t in scans)} s)"
        )
        if "closed_form_3r" in arm.capabilities:
            closed, t_closed = _timed(analyse_target, arm, xd)
            gap = _largest_gap(numeric, closed)
            case |= {"closed_form_s": t_closed, "largest_gap_rad": gap}
            line += f"; closed form {t_closed:.3f} s; ranges agree to {gap:.1e} rad"
        print(line)
        report["cases"][name] = case
    _sweep_check(report)
    _pose_sweep(report, args.pose_samples, args.full)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "numeric_benchmark.json").write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
