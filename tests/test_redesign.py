"""The redesign of issue 12 changed no result: measures equal to those recorded before it.

``tests/data/before_redesign.npz`` holds every output of the §V engine and of
the truth on the benchmark subsets (``benchmarks/sweep_benchmark.py``: the
paper's case and the brute-force case), recorded on the commit before the
redesign by ``tests/data/record_before_redesign.py``. The comparison is exact:
the same arithmetic in a new house must give the same bits.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fttools import PlanarArm, paper
from fttools.truth import evaluate_truth
from fttools.workspace import SweepSettings, evaluate_samples

RECORDED = Path(__file__).parent / "data" / "before_redesign.npz"
CASES = {
    "paper": (PlanarArm(paper.LINKS), paper.XD, SweepSettings()),
    "tapered": (PlanarArm([1.0, 0.7, 0.4]), np.array([0.735, 0.735]), None),
}
TAPERED_SETTINGS = SweepSettings(configs=8, points=21)
TRUTH_SETTINGS = SweepSettings(configs=4, points=6)


@pytest.fixture(scope="module")
def recorded():
    with np.load(RECORDED) as data:
        return {k: data[k] for k in data.files}


def _target(name, request):
    return request.getfixturevalue("paper_target" if name == "paper" else "unequal_target")


def _assert_same(recorded, prefix, got):
    keys = sorted(k[len(prefix) :] for k in recorded if k.startswith(prefix) and k != prefix + "x")
    assert sorted(got) == keys
    for k in keys:
        np.testing.assert_array_equal(got[k], recorded[prefix + k], err_msg=prefix + k)


@pytest.mark.parametrize("name", sorted(CASES))
def test_sweep_measures_unchanged(name, recorded, request):
    arm, xd, settings = CASES[name]
    settings = settings or TAPERED_SETTINGS
    x = recorded[f"sweep/{name}/x"]
    got = evaluate_samples(arm, xd, x, _target(name, request), settings)
    _assert_same(recorded, f"sweep/{name}/", got)


@pytest.mark.parametrize("name", sorted(CASES))
def test_truth_unchanged(name, recorded, request):
    arm, xd, _ = CASES[name]
    x = recorded[f"truth/{name}/x"]
    got = evaluate_truth(arm, xd, x, _target(name, request), TRUTH_SETTINGS)
    _assert_same(recorded, f"truth/{name}/", got)


@pytest.mark.parametrize("name", sorted(CASES))
def test_target_unchanged(name, recorded, request):
    target = _target(name, request)
    for i in range(target.arm.n):
        np.testing.assert_array_equal(
            target.sink_ranges[i].intervals, recorded[f"target/{name}/sink_range/{i + 1}"]
        )
        np.testing.assert_array_equal(
            target.reachable[i].intervals, recorded[f"target/{name}/reachable/{i + 1}"]
        )
