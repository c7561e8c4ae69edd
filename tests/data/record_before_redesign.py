"""Record the measures before the redesign (issue 12)."""
from pathlib import Path

import numpy as np
from fttools import PlanarArm
from fttools.workspace import SweepSettings, analyse_target, evaluate_samples, workspace_grid
from fttools.truth import evaluate_truth

out = {}
cases = {
    "paper": (PlanarArm(), [1.5, 1.5], 128, SweepSettings()),
    "tapered": (PlanarArm([1.0, 0.7, 0.4]), [0.735, 0.735], 4, SweepSettings(configs=8, points=21)),
}
for name, (arm, xd, n, settings) in cases.items():
    target = analyse_target(arm, xd)
    grid = workspace_grid(arm)
    x = grid.x[np.linspace(0, len(grid) - 1, n).astype(int)]
    res = evaluate_samples(arm, xd, x, target, settings)
    for k, v in res.items():
        out[f"sweep/{name}/{k}"] = v
    out[f"sweep/{name}/x"] = x
    # the truth on a few of the same samples, coarser
    tx = x[:: max(1, n // 4)][:4]
    tset = SweepSettings(configs=4, points=6)
    tr = evaluate_truth(arm, xd, tx, target, tset)
    for k, v in tr.items():
        out[f"truth/{name}/{k}"] = v
    out[f"truth/{name}/x"] = tx
    for i, s in enumerate(target.sink_ranges):
        out[f"target/{name}/sink_range/{i+1}"] = s.intervals
        out[f"target/{name}/reachable/{i+1}"] = target.reachable[i].intervals
np.savez_compressed(Path(__file__).with_name("before_redesign.npz"), **out)
print(len(out), "arrays")
for k in out:
    if k.endswith("brute_force") or k.endswith("false_claims"):
        print(k, out[k].sum())
