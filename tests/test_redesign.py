"""The redesign of issue 12 changed no result: measures equal to those recorded before it.

``tests/data/before_redesign.npz`` holds every output of the §V engine and of
the truth on the benchmark subsets (``benchmarks/sweep_benchmark.py``: the
paper's case and the brute-force case), recorded on the commit before the
redesign by ``tests/data/record_before_redesign.py``. The comparison is exact
for every measure, count and outcome: the same arithmetic in a new house must
give the same bits. Since issue 14 two things are computed differently on
purpose, and are compared to what the new method promises instead:

* the healthy paths of the 3R arm come from the compiled kernel
  (:mod:`fttools.engine.healthy_kernel`): configurations the truth records, taken from
  them, agree to round-off (:data:`CONFIGURATION_TOL`), the ends the failed
  arms come to rest at to the rest test's residual (:data:`REST_TOL`);
* the sink ranges come from a scan of the lock angle (:mod:`fttools.theory.sink_scan`),
  whose ends are bisected to :data:`~fttools.theory.sink_scan.DEFAULT_TOL` where the
  traced manifolds' were bisected along the curve: they agree to
  :data:`SINK_END_TOL`.

Since issue 16 the failed arms are integrated in a field without the singular
band (:data:`fttools.theory.options.FIELD_RCOND_RATIO`): a motion that meets a singularity
stops at its first accepted step past the threshold, now taken in a continuous
field, so those ends (outcome SINGULAR, the same as recorded) move along the
singular passage by :data:`SINGULAR_END_TOL`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fttools import Outcome, PlanarArm, paper
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import evaluate_samples
from fttools.analysis.truth import evaluate_truth
from fttools.model.field import SINGULAR_RCOND

RECORDED = Path(__file__).parent / "data" / "before_redesign.npz"
CASES = {
    "paper": (PlanarArm(paper.LINKS), paper.XD, SweepSettings()),
    "tapered": (PlanarArm([1.0, 0.7, 0.4]), np.array([0.735, 0.735]), None),
}
TAPERED_SETTINGS = SweepSettings(configs=8, n_points=21)
TRUTH_SETTINGS = SweepSettings(configs=4, n_points=6)
#: The truth's recorded start configurations and positions, points of the nominal
#: paths: the kernel's differ from the recorded ones in the last digits (measured
#: 1.2e-15 rad) ...
CONFIGURATION_TOL = 1e-13
#: ... and the ends the failed arms come to rest at, polished by Newton's method to
#: a residual of 1e-3·rest_tol = 1e-9 of the gain-free field, move with those last
#: digits by up to that residual over the field's conditioning (measured 2.0e-10).
REST_TOL = 1e-8
#: Both sink-range methods locate an end to ~1e-9 rad (the scan by bisection in the
#: lock angle, the trace along the curve, each from its own side of a target
#: solution; measured 6.3e-10 between them here), except next to a degenerate lock
#: angle (±180° for the unit arm: a whole curve stationary), where the trace stops
#: up to 1.9e-8 rad short and the scan closes the range over the point. The bound of
#: tests/test_sink_scan.py (TRACED_TOL).
SINK_END_TOL = 1e-7
#: A singular end: both singular and on the same passage, within one of its last
#: steps (measured 5.1e-5 rad on these subsets; the stop is where the first accepted
#: step lands past σ_min/σ_max = 1e-4, which the old field's zeroed band moved).
SINGULAR_END_TOL = 1e-3
CLOSE_KEYS = {"records_q": CONFIGURATION_TOL, "records_x": CONFIGURATION_TOL,
              "records_q_final": REST_TOL}  # fmt: skip


@pytest.fixture(scope="module")
def recorded():
    with np.load(RECORDED) as data:
        return {k: data[k] for k in data.files}


def _target(name, request):
    return request.getfixturevalue("paper_target" if name == "paper" else "unequal_target")


def _fold_outcomes(counts):
    """Per-outcome counts (..., codes) as (correct, not correct): issue 16 split the
    arms that never reach x_d into new outcomes (cycling; unreachable, decided
    unsimulated), so only that division is comparable with the recorded run."""
    counts = np.asarray(counts)
    correct = counts[..., Outcome.CORRECT]
    return np.stack([correct, counts.sum(axis=-1) - correct], axis=-1)


def _assert_same_ends(got, recorded, prefix):
    """Rest points to :data:`REST_TOL`; singular ends singular, within :data:`SINGULAR_END_TOL`."""
    ends, expected = got["records_q_final"], recorded[prefix + "records_q_final"]
    singular = np.asarray(got["records_outcome"]) == Outcome.SINGULAR
    was_singular = recorded[prefix + "records_outcome"] == Outcome.SINGULAR
    np.testing.assert_array_equal(singular, was_singular)
    np.testing.assert_allclose(ends[~singular], expected[~singular], rtol=0, atol=REST_TOL)
    np.testing.assert_allclose(ends[singular], expected[singular], rtol=0, atol=SINGULAR_END_TOL)
    arm = CASES[prefix.split("/")[1]][0]
    sv = np.linalg.svd(arm.jacob(ends[singular]), compute_uv=False)
    assert np.all(sv[..., -1] / sv[..., 0] < SINGULAR_RCOND)


#: Outputs added after the recording: without a time budget (issue 19) no simulation is
#: added for it, so the count is zero everywhere.
ADDED_SINCE = {"time_checks"}


def _assert_same(recorded, prefix, got):
    keys = sorted(k[len(prefix) :] for k in recorded if k.startswith(prefix) and k != prefix + "x")
    for k in ADDED_SINCE & set(got):
        assert not np.any(got[k]), k
    got = {k: v for k, v in got.items() if k not in ADDED_SINCE}
    assert sorted(got) == keys
    for k in keys:
        if k == "outcomes":
            np.testing.assert_array_equal(
                _fold_outcomes(got[k]), _fold_outcomes(recorded[prefix + k]), err_msg=prefix + k
            )
        elif k == "records_q_final":
            _assert_same_ends(got, recorded, prefix)
        elif k in CLOSE_KEYS:
            np.testing.assert_allclose(
                got[k], recorded[prefix + k], rtol=0, atol=CLOSE_KEYS[k], err_msg=prefix + k
            )
        else:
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
        expected = recorded[f"target/{name}/sink_range/{i + 1}"]
        got = np.array(target.sink_ranges[i].intervals, dtype=np.float64).reshape(expected.shape)
        np.testing.assert_allclose(got, expected, rtol=0, atol=SINK_END_TOL)
        np.testing.assert_array_equal(
            target.reachable[i].intervals, recorded[f"target/{name}/reachable/{i + 1}"]
        )
