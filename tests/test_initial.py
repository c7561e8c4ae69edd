"""The procedure for a given initial position: the dual of the sweep over initial positions."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fttools import PlanarArm, paper
from fttools.analysis.grid import workspace_grid
from fttools.analysis.initial import InitialSweepResult, evaluate_targets, initial_sweep
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import evaluate_samples
from fttools.analysis.target import analyse_target, analyse_targets
from fttools.errors import UnreachableTargetError

ARM = PlanarArm(paper.LINKS)
SETTINGS = SweepSettings(configs=4, n_points=11)
#: Sink-range ends from the scan at a turned target against the scan at the target
#: itself: both bisected to 1e-9 rad from different sample angles (the bound of
#: tests/test_sink_scan.py, TRACED_TOL, for two ways of locating an end).
TURNED_TOL = 1e-7


@pytest.fixture(scope="module")
def small_grid():
    grid = workspace_grid(ARM, 10)
    return grid.subset(np.arange(0, len(grid), 4))


def _measures(out, k):
    return {name: out[name][k] for name in ("R100", "Ravg", "Rsens", "F100", "Favg", "Fsens")}


def test_the_dual_sweeps_agree_exactly(small_grid):
    """The x_d-sweep for target g_b at sample g_a equals the x_i-sweep from g_a at g_b."""
    xs = small_grid.x
    targets = analyse_targets(ARM, xs)
    for a in (3, len(xs) // 2):
        xi = xs[a]
        dual = evaluate_targets(ARM, xi, xs, SETTINGS, targets=targets)
        for b in range(len(xs)):
            if b == a:
                continue
            direct = evaluate_samples(ARM, xs[b], xi[None], targets[b], SETTINGS)
            for name in ("R100", "Ravg", "Rsens", "F100", "Favg", "Fsens"):
                np.testing.assert_array_equal(dual[name][b], direct[name][0], err_msg=name)
            for name in ("configurations", "valid", "brute_force", "brute_force_failed"):
                np.testing.assert_array_equal(dual[name][b], direct[name][0], err_msg=name)


def test_initial_sweep_is_evaluate_targets_over_the_grid(small_grid):
    xi = small_grid.x[5]
    result = initial_sweep(ARM, xi, grid=small_grid, settings=SETTINGS)
    expected = evaluate_targets(
        ARM, xi, small_grid.x, SETTINGS, targets=analyse_targets(ARM, small_grid.x)
    )
    for name in result.MEASURE_NAMES:
        for j, case in enumerate(result.cases):
            np.testing.assert_array_equal(result.measure(name, case), expected[name][:, j])
    # x_i itself is a candidate of its own grid: a move of no length, the empty value.
    assert np.isnan(result.measure("Ravg")[5]) and result.configurations[5] == 0
    assert np.all(result.configurations[np.arange(len(small_grid)) != 5] > 0)


def test_turned_sink_ranges_match_the_direct_analysis():
    rng = np.random.default_rng(5)
    grid = workspace_grid(ARM, 20)
    for xd in grid.x[rng.choice(len(grid), 8, replace=False)]:
        (turned,) = analyse_targets(ARM, [xd])
        direct = analyse_target(ARM, xd)
        for a, b in zip(turned.sink_ranges, direct.sink_ranges, strict=True):
            assert len(a.intervals) == len(b.intervals)
            np.testing.assert_allclose(a.intervals, b.intervals, rtol=0, atol=TURNED_TOL)
        for a, b in zip(turned.reachable, direct.reachable, strict=True):
            np.testing.assert_array_equal(a.intervals, b.intervals)


def test_from_one_configuration(small_grid):
    q0 = np.radians([20.0, 60.0, -40.0])
    one = initial_sweep(ARM, q0=q0, grid=small_grid, settings=SETTINGS)
    np.testing.assert_allclose(one.xi, ARM.fkine(q0))
    assert set(one.configurations.tolist()) <= {0, 1}
    same = initial_sweep(ARM, ARM.fkine(q0), q0=q0, grid=small_grid, settings=SETTINGS)
    np.testing.assert_array_equal(same.measure("Favg"), one.measure("Favg"))
    with pytest.raises(ValueError, match="not at x_i"):
        initial_sweep(ARM, [1.0, 0.5], q0=q0, grid=small_grid, settings=SETTINGS)
    with pytest.raises(ValueError, match="q0 must be one configuration"):
        initial_sweep(ARM, q0=[0.1, 0.2], grid=small_grid, settings=SETTINGS)


def test_bad_initial_positions(small_grid):
    with pytest.raises(UnreachableTargetError, match="x_i"):
        initial_sweep(ARM, [3.5, 0.0], grid=small_grid, settings=SETTINGS)
    with pytest.raises(ValueError, match="give the initial position"):
        initial_sweep(ARM, grid=small_grid, settings=SETTINGS)
    with pytest.raises(ValueError, match="one degree of redundancy"):
        initial_sweep(PlanarArm([1.0, 1.0]), [1.0, 0.5], grid=5)


def test_saved_loaded_and_json(small_grid, tmp_path):
    q0 = np.radians([20.0, 60.0, -40.0])
    first = initial_sweep(ARM, q0=q0, grid=small_grid, settings=SETTINGS, cache=tmp_path)
    again = initial_sweep(ARM, q0=q0, grid=small_grid, settings=SETTINGS, cache=tmp_path)
    assert first.run.source == "computed" and again.run.source == "loaded"
    assert isinstance(again, InitialSweepResult)
    np.testing.assert_array_equal(again.xi, first.xi)
    np.testing.assert_array_equal(again.q0, q0)
    np.testing.assert_array_equal(again.xd, small_grid.x)
    np.testing.assert_array_equal(again.measure("Fsens", 2), first.measure("Fsens", 2))
    doc = json.loads(json.dumps(again.to_dict()))
    assert doc["xi"] == first.xi.tolist() and "xd" not in doc
    np.testing.assert_allclose(doc["q0_deg"], [20.0, 60.0, -40.0])
    assert len(doc["x"]) == len(small_grid) == len(doc["measures"]["Favg"]["any"])
    assert set(doc["brute_force_checks"]) == {"1", "2", "3"}


def test_two_workers_give_the_same(small_grid):
    xi = small_grid.x[7]
    one = initial_sweep(ARM, xi, grid=small_grid, settings=SETTINGS, chunk_size=8)
    two = initial_sweep(ARM, xi, grid=small_grid, settings=SETTINGS, chunk_size=8, workers=2)
    for name in one.MEASURE_NAMES:
        np.testing.assert_array_equal(one.measure(name), two.measure(name))


# The pose task (issue 28): candidates (x, y, φ) at one orientation, each analysed numerically.
POSE_ARM = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
POSE_XI = np.array([1.2, 0.9, 0.5])


@pytest.fixture(scope="module")
def pose_case():
    """x_i and two candidates of a coarse pose grid at x_i's orientation, with their analyses."""
    grid = workspace_grid(POSE_ARM, 12, orientation=POSE_XI[2])
    near = np.argsort(np.linalg.norm(grid.x[:, :2] - POSE_XI[:2], axis=-1))
    rows = np.sort(near[[0, 5, 9]])  # the grid point nearest x_i is x_i's stand-in
    grid = grid.subset(rows)
    a = int(np.flatnonzero(rows == near[0])[0])
    others = [b for b in range(3) if b != a]
    analyses = analyse_targets(POSE_ARM, grid.x[others])
    return grid, a, others, dict(zip(others, analyses, strict=True))


def test_pose_dual_sweeps_agree_exactly(pose_case):
    """As for the 3R arm: from x_i = g_a toward g_b equals the x_d = g_b sweep at g_a."""
    grid, a, others, targets = pose_case
    xs = grid.x
    listed = [targets.get(b, targets[others[0]]) for b in range(len(xs))]  # x_i's own: unused
    dual = evaluate_targets(POSE_ARM, xs[a], xs, SETTINGS, targets=listed)
    assert dual["configurations"][a] == 0  # x_i itself: a move of no length
    for b in others:
        assert targets[b].arm == POSE_ARM and targets[b].xd.tolist() == xs[b].tolist()
        direct = evaluate_samples(POSE_ARM, xs[b], xs[a][None], targets[b], SETTINGS)
        for name in ("R100", "Ravg", "Rsens", "F100", "Favg", "Fsens", "brute_force"):
            np.testing.assert_array_equal(dual[name][b], direct[name][0], err_msg=name)
        assert direct["configurations"][0] > 0


def test_pose_initial_sweep_analyses_every_candidate(pose_case):
    grid, a, others, targets = pose_case
    result = initial_sweep(POSE_ARM, grid.x[a], grid=grid, settings=SETTINGS)
    # Three candidates, one of them x_i itself: two analyses.
    assert result.target == {"sink_scans": 2, "rotational_symmetry": False}
    assert result.xi.shape == (3,) and result.grid.orientation == POSE_XI[2]
    listed = [targets.get(b, targets[others[0]]) for b in range(len(grid))]
    expected = evaluate_targets(POSE_ARM, grid.x[a], grid.x, SETTINGS, targets=listed)
    for name in result.MEASURE_NAMES:
        for j, case in enumerate(result.cases):
            np.testing.assert_array_equal(result.measure(name, case), expected[name][:, j])
    doc = json.loads(json.dumps(result.to_dict()))
    assert doc["task"] == "pose" and len(doc["xi"]) == 3


def test_pose_initial_sweep_counts_the_candidates_it_analysed(pose_case):
    # x_i itself a candidate of its grid: a move of no length, and no analysis.
    grid, a, _, _ = pose_case
    result = initial_sweep(POSE_ARM, grid.x[a], grid=grid.subset([a]), settings=SETTINGS)
    assert result.target["sink_scans"] == 0 and result.configurations.tolist() == [0]


def test_pose_initial_sweep_refuses_bad_input():
    q0 = np.array([0.3, 0.6, -0.4, 0.2])
    with pytest.raises(ValueError, match="not at x_i"):
        initial_sweep(POSE_ARM, POSE_XI, q0=q0, grid=4)
    with pytest.raises(ValueError, match=r"x_i must be one pose of shape \(3,\)"):
        initial_sweep(POSE_ARM, [[1.2, 0.9, 0.5]] * 2, grid=4)
    with pytest.raises(ValueError, match="q0 must be one configuration of 4 angles"):
        initial_sweep(POSE_ARM, POSE_XI, q0=q0[:3], grid=4)
    with pytest.raises(ValueError, match="orientation applies to the pose task only"):
        initial_sweep(ARM, [1.0, 0.5], grid=4, orientation=0.2)
    with pytest.raises(ValueError, match="sink_ranges by distance"):
        analyse_targets(POSE_ARM, [POSE_XI], sink_ranges={})
