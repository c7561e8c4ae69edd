"""§V for every arm of the class (issue 28): samples, grids and the sweep of the pose arm.

* The sampler: the 4R pose arm's closed-form samples (its wrist reduced to the 3R
  arm, ``q₄ = φ − q₁ − q₂ − q₃``) lie on the tracer's curves, as many manifolds as
  it finds, evenly spaced by arc length in all four joints; for the 3R arm the
  tracer's samples (``method="numeric"``) lie on the closed-form curves.
* The pose grid: initial poses at one orientation, kept where the wrist is reachable
  and away from the critical radii; refused without an orientation, or with one for
  the position task.
* The sweep: on the 3R arm the numeric target analysis gives the closed form's
  measures, counts exactly, on the sweep benchmark's brute-force case; the pose arm's
  sweep runs on the one driver, keyed by its orientation.
"""

from __future__ import annotations

import numpy as np
import pytest

from fttools import PlanarArm
from fttools.analysis.grid import workspace_grid
from fttools.analysis.sweep import sweep
from fttools.analysis.target import analyse_target
from fttools.errors import UnsupportedArmError
from fttools.theory.manifolds import check_self_motion_target, self_motion_manifolds
from fttools.theory.sampling import self_motion_samples, self_motion_samples_many
from fttools.util.circle import wrap

POSE = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
POSE_XD = np.array([1.2, 0.9, 0.5])
POSE_TARGETS = np.array([[1.2, 0.9, 0.5], [0.3, -1.1, 2.0], [1.9, 0.2, -0.3], [0.3, -0.5, 2.0]])
#: The tracer's step (radians): every point of a traced curve lies within half a step of
#: one of its vertices, and a sample projected onto the curve moves by less than the chord
#: sag; a step is therefore a safe bound on a sample's distance from the nearest vertex.
TRACER_STEP = 0.01
#: Samples are evenly spaced by arc length along a polyline of 721 points per branch;
#: chords between neighbours then differ from the arc spacing by the polyline's sag.
SPACING_TOL = 0.05


def _distance_to_curves(q, manifolds) -> float:
    return min(float(np.abs(wrap(m.trace - q)).max(axis=1).min()) for m in manifolds)


@pytest.mark.parametrize("x", POSE_TARGETS.tolist())
def test_pose_samples_lie_on_the_traced_curves(x):
    x = np.asarray(x)
    traced = self_motion_manifolds(POSE, x, method="numeric")
    samples = self_motion_samples(POSE, x, 12)
    assert len(samples) == len(traced)
    for manifold in samples:
        assert manifold.shape == (12, 4)
        assert np.max(POSE.task_distance(x, manifold)) < 1e-12 * POSE.reach
        for q in manifold:
            assert _distance_to_curves(q, traced) < TRACER_STEP
        # Evenly spaced by arc length in all four joints (chords of a closed curve).
        chords = np.linalg.norm(np.diff(np.vstack([manifold, manifold[:1]]), axis=0), axis=1)
        closing = chords[-1]  # the closing chord crosses the joints' 2π windings
        chords = chords[:-1] if closing > 2 * chords[:-1].max() else chords
        assert chords.max() / chords.min() < 1 + SPACING_TOL


@pytest.mark.parametrize("x", POSE_TARGETS.tolist())
def test_the_pose_arms_closed_and_numeric_samples_cover_curves_of_one_length(x):
    x = np.asarray(x)
    closed = self_motion_samples(POSE, x, 64)
    numeric = self_motion_samples(POSE, x, 64, method="numeric")

    def lengths(groups):
        out = []
        for g in groups:
            steps = np.linalg.norm(np.diff(g, axis=0), axis=1)
            out.append(steps.sum() * len(g) / (len(g) - 1))
        return np.sort(out)

    np.testing.assert_allclose(lengths(closed), lengths(numeric), rtol=1e-2)


def test_the_batched_pose_samples_are_the_single_target_ones():
    q, owner = self_motion_samples_many(POSE, POSE_TARGETS, 8)
    for k, x in enumerate(POSE_TARGETS):
        alone = np.concatenate(self_motion_samples(POSE, x, 8))
        np.testing.assert_allclose(q[owner == k], alone, atol=1e-12)


def test_3r_numeric_samples_lie_on_the_closed_form_curves(unit_arm):
    x = np.array([1.2, 0.6])
    closed = self_motion_manifolds(unit_arm, x, method="closed_form")
    q, owner = self_motion_samples_many(unit_arm, x[None, :], 8, method="numeric")
    assert len(q) == 8 * len(closed) and set(owner.tolist()) == {0}
    for sample in q:
        assert _distance_to_curves(sample, closed) < TRACER_STEP


def test_a_bad_sampling_method_is_refused(unit_arm):
    with pytest.raises(ValueError, match="method must be one of"):
        self_motion_samples_many(unit_arm, [[1.0, 1.0]], 4, method="trace")
    with pytest.raises(UnsupportedArmError, match="one degree of redundancy"):
        self_motion_samples(PlanarArm([1, 1, 1, 1]), [1.0, 1.0], 4)


class TestPoseGrid:
    def test_its_poses_have_the_orientation_and_a_reachable_wrist(self):
        grid = workspace_grid(POSE, 20, orientation=0.5)
        assert grid.x.shape[1] == 3 and np.all(grid.x[:, 2] == 0.5)
        assert grid.to_dict()["orientation"] == 0.5
        for x in grid.x:
            check_self_motion_target(POSE, x)  # reachable, away from the critical radii
        # The kept points are the square grid's points with a reachable, regular wrist.
        assert 0 < len(grid) < 20 * 20

    def test_an_orientation_turned_once_more_is_the_same_grid(self):
        turned = workspace_grid(POSE, 12, orientation=0.5 + 4 * np.pi)
        plain = workspace_grid(POSE, 12, orientation=0.5)
        assert turned.orientation == pytest.approx(0.5, abs=1e-14)
        np.testing.assert_allclose(turned.x, plain.x, rtol=0, atol=1e-14)
        # The default orientation of an initial-position sweep from q0 is f(q0)'s, wrapped.
        from fttools.analysis.sweep import grid_orientation

        q0 = np.radians([100.0, 100.0, 100.0, 100.0])  # phi = 400 degrees: 40 degrees
        phi = grid_orientation(POSE, 8, POSE.fkine(q0))
        assert phi == pytest.approx(np.radians(40.0), abs=1e-12)

    def test_an_orientation_that_is_no_angle_is_refused(self):
        for bad in (np.inf, np.nan):
            with pytest.raises(ValueError, match="orientation must be a finite angle"):
                workspace_grid(POSE, 12, orientation=bad)

    def test_a_position_grid_has_no_orientation_key(self, unit_arm):
        assert "orientation" not in workspace_grid(unit_arm, 12).to_dict()

    def test_the_orientation_is_required_for_a_pose_and_refused_for_a_position(self, unit_arm):
        with pytest.raises(ValueError, match="orientation φ"):
            workspace_grid(POSE, 12)
        with pytest.raises(ValueError, match="orientation applies to the pose task only"):
            workspace_grid(unit_arm, 12, orientation=0.5)


def test_3r_sweep_with_the_numeric_target_analysis_gives_the_closed_forms_counts():
    # The sweep benchmark's brute-force case: an arm whose x_d needs brute-force checks.
    arm, xd = PlanarArm([1.0, 0.7, 0.4]), np.array([0.735, 0.735])
    grid = workspace_grid(arm, 16)
    grid = grid.subset(np.linspace(0, len(grid) - 1, 12).astype(int))
    results = []
    for method in ("closed_form", "numeric"):
        target = analyse_target(arm, xd, method=method)
        results.append(sweep(arm, xd, grid=grid, target=target, configs=8, n_points=11))
    closed, numeric = results
    assert int(closed.brute_force.sum()) > 0  # the case exercises the sink ranges
    for name in closed.counts:
        np.testing.assert_array_equal(numeric.counts[name], closed.counts[name])
    for name in closed.MEASURE_NAMES:
        for case in closed.cases:
            np.testing.assert_allclose(
                numeric.measure(name, case), closed.measure(name, case), atol=1e-9,
                equal_nan=True,
            )  # fmt: skip


@pytest.fixture(scope="module")
def pose_target():
    return analyse_target(POSE, POSE_XD)


class TestPoseSweep:
    def test_it_runs_on_the_one_driver_with_a_measure_per_joint(self, pose_target):
        grid = workspace_grid(POSE, 10, orientation=float(POSE_XD[2]))
        grid = grid.subset(np.arange(0, len(grid), 6))
        result = sweep(POSE, POSE_XD, grid=grid, target=pose_target, configs=4, n_points=6)
        assert result.cases == ("any", "1", "2", "3", "4")
        assert result.to_dict()["task"] == "pose"
        assert np.all(result.valid <= result.configurations) and result.valid.sum() > 0
        for name in result.MEASURE_NAMES:
            for case in result.cases:
                values = result.measure(name, case)
                assert values.shape == (len(grid),)
                # Percentages of the samples' points or trajectories.
                defined = values[~np.isnan(values)]
                assert np.all((defined >= 0) & (defined <= 100))
        # The brute-force checks that missed x_d are some of those made.
        assert np.all(result.brute_force_failed <= result.brute_force)

    def test_the_default_grid_is_at_the_targets_orientation(self, pose_target):
        # An int grid becomes the pose grid at x_d's φ, built after the memory check.
        from fttools.analysis.sweep import grid_orientation
        from fttools.errors import MemoryLimitError

        assert grid_orientation(POSE, 10, POSE_XD) == float(POSE_XD[2])
        assert grid_orientation(POSE, 10, POSE_XD, orientation=1.0) == 1.0
        with pytest.raises(MemoryLimitError, match="grid"):
            sweep(POSE, POSE_XD, grid=100_000, target=pose_target)

    def test_an_orientation_that_is_not_the_grids_is_refused(self, pose_target, unit_arm):
        grid = workspace_grid(POSE, 10, orientation=0.2)
        with pytest.raises(ValueError, match="differs from the grid's own"):
            sweep(POSE, POSE_XD, grid=grid, target=pose_target, orientation=0.3)
        with pytest.raises(ValueError, match="a position grid"):
            sweep(POSE, POSE_XD, grid=workspace_grid(unit_arm, 10), target=pose_target)
        with pytest.raises(ValueError, match="orientation applies to the pose task only"):
            sweep(unit_arm, [1.5, 1.5], grid=10, orientation=0.3)

    def test_a_pose_of_the_wrong_shape_is_refused(self, pose_target):
        with pytest.raises(ValueError, match="shape"):
            sweep(POSE, [1.2, 0.9], grid=10)


POSE_PATH = [[1.2, 0.9, 0.5], [0.3, -1.1, 2.0]]


def test_a_sequence_of_poses_runs_with_its_truth(pose_target):
    from fttools.analysis.sequence import analyse_sequence

    result = analyse_sequence(POSE, POSE_PATH, configs=2, n_points=6, truth=True,
                              convergence_base="trajectory",
                              targets=[analyse_target(POSE, POSE_PATH[1])])  # fmt: skip
    assert result.to_dict()["path"] == POSE_PATH
    assert set(result.to_dict()["measures"]["Ravg"]) == {"any", "1", "2", "3", "4"}
    # Over the whole trajectory, a lock the truth finds converging was reachable: T ≤ R.
    for case in ("any", "1", "2", "3", "4"):
        assert result.measure("Tavg", case) <= result.measure("Ravg", case) + 1e-9


@pytest.mark.parametrize(
    "path, q0, match",
    [
        ([[1.2, 0.9], [0.3, -1.1]], None, r"a path is a sequence of poses \(x, y, phi\)"),
        ([[1.2, 0.9, 0.5], [1.2, 0.9, 0.5 + 2 * np.pi]], None, "are the same"),
        (POSE_PATH, [0.1, 0.2, 0.3, 0.4], "not at x_0"),
    ],
)
def test_a_bad_pose_path_is_refused(path, q0, match):
    from fttools.analysis.sequence import analyse_sequence

    with pytest.raises(ValueError, match=match):
        analyse_sequence(POSE, path, q0=q0, configs=2, n_points=6)
