"""Issue 14 made the engine faster, not different: the full default sweep against the old one.

The compiled kernel (:mod:`fttools.engine.healthy_kernel`, paths at ``HEALTHY_RTOL``), the sink
ranges by scan (:mod:`fttools.theory.sink_scan`), the vectorised sampler and the faster
range tests compute the paper's whole Fig. 4 sweep. Its workspace means must stay
within :data:`MEAN_TOL` of those of the engine before the change, recorded in
``tests/data/before_issue14_means.json`` (when this test was written every
per-sample measure was equal, bit for bit).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fttools import PlanarArm, paper
from fttools.analysis.sweep import sweep

RECORDED = Path(__file__).parent / "data" / "before_issue14_means.json"
#: The issue's bound on a workspace mean, in percentage points: a few points of the
#: 2032 × 48 × 51 flipping at a range end would move a mean by ~1e-4 pp.
MEAN_TOL = 0.05


@pytest.fixture(scope="module")
def full_sweep(paper_target):
    return sweep(PlanarArm(), paper.XD, target=paper_target)


def test_full_sweep_means_unchanged(full_sweep):
    recorded = json.loads(RECORDED.read_text())
    assert int(full_sweep.configurations.sum()) == recorded["configurations"]
    assert int(full_sweep.valid.sum()) == recorded["valid"]
    assert int(full_sweep.brute_force.sum()) == recorded["brute_force"]
    for measure, cases in recorded["means"].items():
        for case, mean in cases.items():
            ours = float(np.nanmean(full_sweep.measure(measure, case)))
            assert abs(ours - mean) <= MEAN_TOL, (measure, case, ours, mean)
