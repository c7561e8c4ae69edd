"""Record the measures of the benchmark subsets before the redesign of issue 12.

Run once, on the commit before the redesign, with
``.venv/bin/python tests/data/record_before_redesign.py``; ``tests/test_redesign.py``
checks that the engine still gives exactly these values.
"""

from pathlib import Path

import numpy as np

from fttools import PlanarArm
from fttools.analysis.grid import workspace_grid
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import evaluate_samples
from fttools.analysis.target import analyse_target
from fttools.analysis.truth import evaluate_truth

CASES = {
    # benchmarks/sweep_benchmark.py: the paper's case and the brute-force case
    "paper": (PlanarArm(), [1.5, 1.5], 128, SweepSettings()),
    "tapered": (
        PlanarArm([1.0, 0.7, 0.4]),
        [0.735, 0.735],
        4,
        SweepSettings(configs=8, n_points=21),
    ),
}
#: The truth on up to four of the same samples, coarser.
TRUTH_SETTINGS = SweepSettings(configs=4, n_points=6)


def main():
    out = {}
    for name, (arm, xd, n, settings) in CASES.items():
        target = analyse_target(arm, xd)
        grid = workspace_grid(arm)
        x = grid.x[np.linspace(0, len(grid) - 1, n).astype(int)]
        for k, v in evaluate_samples(arm, xd, x, target, settings).items():
            out[f"sweep/{name}/{k}"] = v
        out[f"sweep/{name}/x"] = x
        tx = x[:: max(1, n // 4)][:4]
        for k, v in evaluate_truth(arm, xd, tx, target, TRUTH_SETTINGS).items():
            out[f"truth/{name}/{k}"] = v
        out[f"truth/{name}/x"] = tx
        for i, s in enumerate(target.sink_ranges):
            out[f"target/{name}/sink_range/{i + 1}"] = s.intervals
            out[f"target/{name}/reachable/{i + 1}"] = target.reachable[i].intervals
    np.savez_compressed(Path(__file__).with_name("before_redesign.npz"), **out)


if __name__ == "__main__":
    main()
