"""Benchmark of the analysis of a spatial arm: the Franka Panda's target analysis (issue 29).

One run measures, at the pose of Chapter 13 (the Panda read from its URDF by pinocchio,
the pose task, joint limits not applied):

(a) the kinematics: forward kinematics and Jacobian of 10⁴ configurations, compiled;
(b) the self-motion manifolds and their boxes (the tracer from random seeds);
(c) the sink range of each of the seven joints (continuation in the lock angle);
(d) the target analysis of §V step 1, ``analyse_target``: (b) and (c) together.

The issue's target: the Panda's target analysis (boxes and all seven sink ranges at one
pose) ≤ 10 s. Speed is measured here, never by a timed test.

Usage::

    .venv/bin/python benchmarks/spatial_benchmark.py

Results are also written to ``benchmarks/results/spatial_benchmark.json``.
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import numpy as np

import fttools
from fttools import analyse_target, bounding_boxes
from fttools.model.robots import robot
from fttools.theory.sink_scan_numeric import scan_sink_range_numeric

RESULTS = Path(__file__).resolve().parent / "results"
#: Chapter 13's target configuration (degrees).
GOAL_DEG = [28.6, -11.5, 0.0, -97.4, 5.7, 120.3, 17.2]


def _timed(function, *args, **kwargs):
    start = time.perf_counter()
    out = function(*args, **kwargs)
    return out, time.perf_counter() - start


def main() -> None:
    panda = robot("panda")
    xd = panda.fkine(np.radians(GOAL_DEG))
    report = {"fttools": fttools.__version__, "python": platform.python_version(),
              "machine": platform.machine(), "pose": xd.tolist()}  # fmt: skip
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (10_000, 7))
    panda.fkine(q[:1])  # warm: the compiled kernel's first load
    _, t_fk = _timed(panda.fkine, q)
    _, t_jac = _timed(panda.jacob, q)
    report["kinematics_1e4_s"] = {"fkine": t_fk, "jacob": t_jac}
    print(f"(a) kinematics of 10^4 configurations: fkine {t_fk:.4f} s, jacob {t_jac:.4f} s")
    boxes, t_boxes = _timed(bounding_boxes, panda, xd)
    report["boxes_s"] = t_boxes
    print(f"(b) {len(boxes)} self-motion manifolds and their boxes: {t_boxes:.2f} s")
    scans = {}
    for j in range(1, 8):
        found, seconds = _timed(scan_sink_range_numeric, panda, xd, j)
        scans[str(j)] = seconds
        share = 100 * found.measure / (2 * np.pi)
        print(f"(c) joint {j}: sink range {share:.1f} % of the circle in {seconds:.2f} s")
    report["sink_scan_s"] = scans
    _, t_target = _timed(analyse_target, panda, xd)
    report["target_analysis_s"] = t_target
    print(f"(d) the target analysis (boxes and seven sink ranges): {t_target:.2f} s "
          "(target ≤ 10 s)")  # fmt: skip
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "spatial_benchmark.json").write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
