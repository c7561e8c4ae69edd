"""Fast unit tests of a task of moves (`fttools.analysis.sequence`): what it refuses and
counts, on a single start configuration and a few points (for ``make mutation``).

The measures against sums written out by hand are in ``tests/test_sequence_by_hand.py``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from fttools import PlanarArm, paper
from fttools.analysis.sequence import analyse_sequence, task_path
from fttools.analysis.settings import SweepSettings
from fttools.analysis.target import analyse_target
from fttools.errors import MemoryLimitError, UnreachableTargetError
from fttools.theory.sampling import self_motion_samples_many

UNIT = PlanarArm()
Q0 = np.radians([30.0, 40.0, 50.0])
X0 = UNIT.fkine(Q0)
POINTS = 5
#: The tapered arm of Chapter 6 and tasks of it, each analysed at 4 configurations per
#: manifold and 9 points per move.
TAPERED = PlanarArm([1.0, 0.7, 0.4])
#: A task of two moves whose guarantee holds one false claim (tests/test_cli_json.py).
FALSE_CLAIM = np.array([[0.9, 0.7], [-0.5, 1.1], [0.6, -0.9]])
#: Tasks of two moves (found by a search over random tasks) where move 1 has no lock
#: that needs a simulation, or one, which fails.
NONE_IN_MOVE_1 = np.array([[-0.268, 1.818], [-1.353, -0.261], [0.322, 1.163]])
ONE_IN_MOVE_1 = np.array([[0.656, 0.913], [-0.83, -0.257], [-0.029, -0.833]])


@pytest.mark.parametrize(
    "path, error, message",
    [
        ([1.5, 1.5, 0.5], ValueError, "a path is a sequence of positions (x, y), got shape (3,)"),
        ([[1.5, 1.5, 0.0], [1.0, 1.0, 0.0]], ValueError,
         "a path is a sequence of positions (x, y), got shape (2, 3)"),
        ([[1.5, 1.5]], ValueError, "a task needs at least two positions, got 1"),
        ([[1.5, 1.5], [np.nan, 0.5]], ValueError, "path contains NaN or infinite values"),
        # Both limits scale with the reach (3 here): 2e-4 from the base is within
        # CRITICAL_MARGIN (1e-4) of the reach, 2e-9 apart within SAME_POSITION_TOL (1e-9).
        ([[2e-4, 0.0], [1.5, 1.5]], ValueError, "x_0 = [0.0002, 0.0] is at the base"),
        ([[1.5, 1.5], [1.5, 1.5 + 2e-9]], ValueError, "positions x_0 and x_1 of the path are"),
        ([[1.5, 1.5], ["a", 0.5]], ValueError, "path must be numeric"),
        ([[1.5, 1.5], [3.5, 0.0]], UnreachableTargetError, "x_1"),
        ([[0.0, 0.0], [1.5, 1.5]], ValueError,
         "x_0 = [0.0, 0.0] is at the base of the arm, where the stationary manifolds are "
         "degenerate; choose positions away from the base"),
        ([[1.5, 1.5], [0.5, 0.5], [0.5, 0.5]], ValueError,
         "positions x_1 and x_2 of the path are the same, [0.5, 0.5]: a move needs two "
         "different positions"),
    ],
)  # fmt: skip
def test_bad_paths_say_what_is_wrong(path, error, message):
    with pytest.raises(error, match="^" + re.escape(message)):
        task_path(UNIT, path)


def test_a_path_is_returned_as_positions():
    # Consecutive positions 1e-6 apart are different (SAME_POSITION_TOL is 1e-9 of the
    # reach); a return to an earlier position is a move too.
    path = task_path(UNIT, [[1.5, 1.5], [1.5, 1.5 + 1e-6], [1.5, 1.5]])
    assert path.shape == (3, 2) and path.dtype == np.float64


def test_what_a_task_refuses():
    path = [X0, paper.XD]
    with pytest.raises(ValueError, match="^" + re.escape(
            "analyse_sequence has no time budget yet: leave time_budget None")):  # fmt: skip
        analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS, time_budget=10.0)
    with pytest.raises(ValueError, match=r"^q0 contains NaN"):
        analyse_sequence(UNIT, path, q0=[np.nan, 0.0, 0.0], n_points=POINTS)
    with pytest.raises(ValueError, match=re.escape(
            "q0 must be one configuration of 3 angles, got (2, 3)")):  # fmt: skip
        analyse_sequence(UNIT, path, q0=[Q0, Q0], n_points=POINTS)
    where = f"q0 places the end effector at {np.round(X0, 6).tolist()}, not at x_0 = [1.0, 0.5]"
    with pytest.raises(ValueError, match=re.escape(where)):
        analyse_sequence(UNIT, [[1.0, 0.5], paper.XD], q0=Q0, n_points=POINTS)
    target = analyse_target(UNIT, paper.XD)
    with pytest.raises(ValueError, match=re.escape("1 target analyses for 2 moves")):
        analyse_sequence(UNIT, [X0, paper.XD, X0], q0=Q0, n_points=POINTS, targets=[target])
    planar = "the analysis of a sequence of moves (§V): implemented for arms with one degree"
    with pytest.raises(ValueError, match="^" + re.escape(planar)):
        analyse_sequence(PlanarArm([1.0, 1.0, 1.0, 1.0]), path, n_points=POINTS)
    # A misspelt keyword is named with the valid ones, which do not offer time_budget.
    with pytest.raises(TypeError, match=r"^analyse_sequence\(\) got an unexpected") as info:
        analyse_sequence(UNIT, path, q0=Q0, time_budgt=10.0)
    assert "valid keywords: q0, settings, targets, truth, configs" in str(info.value)
    assert "time_budget" not in str(info.value)


def test_counts_breaks_and_targets_of_one_configuration():
    path = np.array([X0, paper.XD, [-1.0, 1.0]])
    task = analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS)
    assert task.truth is None and "truth_failed" not in task.moves  # no truth unless asked
    assert task.configurations == 1 and task.valid == 1 and task.n_moves == 2
    # One configuration: every move has POINTS lock points per joint.
    np.testing.assert_array_equal(task.moves["locks"], np.full((2, 3), POINTS))
    unreachable, simulated = task.moves["unreachable"], task.moves["simulated"]
    assert np.all(unreachable + simulated <= POINTS) and np.all(task.moves["failed"] <= simulated)
    # Breaks per move, point and case: 0 or 1 with one configuration; any joint is the
    # union of the joints.
    assert task.breaks.shape == (2, POINTS, 4)
    assert set(np.unique(task.breaks)) <= {0.0, 1.0}
    np.testing.assert_array_equal(task.breaks[..., 0], task.breaks[..., 1:].max(axis=-1))
    # With one configuration a joint's broken points of a move are its unreachable
    # locks and its simulated chains that failed.
    for j in range(2):
        broken = task.breaks[j, :, 1:].sum(axis=0)
        assert np.all(broken == unreachable[j] + task.moves["failed"][j])
    # The measures of one configuration: R100 is 0 or 100, Ravg in [0, 100].
    assert task.measure("R100") in (0.0, 100.0) and 0.0 <= task.measure("Ravg") <= 100.0
    assert task.measure("Rsens") == 0.0  # one configuration: no spread
    assert len(task.targets) == 2 and task.q0.tolist() == Q0.tolist()
    # The targets analysed here are those analyse_target gives.
    assert task.targets[0].sink_ranges[0] == analyse_target(UNIT, paper.XD).sink_ranges[0]
    given = analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS, targets=list(task.targets))
    np.testing.assert_equal(given.measures, task.measures)  # NaN where undefined


def test_a_repeated_target_is_analysed_once():
    path = np.array([X0, paper.XD, X0, paper.XD])
    task = analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS)
    assert task.targets[0] is task.targets[2]
    assert task.targets[0] is not task.targets[1]


def test_the_settings_are_kept_and_a_given_start_counts_once_for_memory():
    path = [X0, paper.XD]
    task = analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS)
    assert task.settings == SweepSettings(n_points=POINTS)
    # With q0 given the task has one start configuration, whatever configs says: the
    # memory check, before anything is computed, counts one.
    with pytest.raises(MemoryLimitError, match=r"\(1 move from 1 start configurations\)"):
        analyse_sequence(UNIT, path, q0=Q0, n_points=10**9)
    analyse_sequence(UNIT, path, q0=Q0, configs=10**7, n_points=POINTS)  # not refused
    # Without q0, every configuration of x_0: configs per self-motion manifold.
    manifolds = len(self_motion_samples_many(UNIT, [X0], 1)[0])
    starts = rf"\(1 move from {manifolds * 10**5} start configurations\)"
    with pytest.raises(MemoryLimitError, match=starts):
        analyse_sequence(UNIT, path, configs=10**5, n_points=10**5)


def test_the_readings_of_the_settings_reach_the_targets_and_the_guarantee():
    path = FALSE_CLAIM
    box = analyse_sequence(TAPERED, path, configs=4, n_points=9, reachability="box",
                           zero_band=0.2)  # fmt: skip
    assert {t.zero_band for t in box.targets} == {0.2}
    joint = analyse_sequence(TAPERED, path, configs=4, n_points=9)
    # The box reading (B_xd as a box) guarantees less than the joint reading here.
    assert box.moves["unreachable"].sum() > joint.moves["unreachable"].sum()


def test_what_a_task_records():
    """Counts as integers, the truth's names, the version, the key and the time taken."""
    import fttools

    path = np.array([X0, paper.XD])
    task = analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS, truth=True)
    assert all(v.dtype == np.int64 for v in task.moves.values())
    assert set(task.truth) == {"T100", "Tavg", "Tsens"}
    assert task.version == fttools.__version__
    assert re.fullmatch("[0-9a-f]{64}", task.key)
    assert 0.0 < task.elapsed < 600.0
    # The key changes with what determines the result: the truth, the path, q0 (another
    # configuration at x_0, or none), the target analyses passed in.
    other_q0 = self_motion_samples_many(UNIT, [X0], 2)[0][-1]
    assert np.linalg.norm(other_q0 - Q0) > 0.1
    others = [
        analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS),
        analyse_sequence(UNIT, [X0, [-1.0, 1.0]], q0=Q0, n_points=POINTS, truth=True),
        analyse_sequence(UNIT, path, q0=other_q0, n_points=POINTS, truth=True),
        analyse_sequence(UNIT, path, n_points=POINTS, configs=2, truth=True),
        analyse_sequence(
            UNIT, path, q0=Q0, n_points=POINTS, truth=True, targets=list(task.targets)
        ),
    ]
    assert len({task.key, *(o.key for o in others)}) == 1 + len(others)
    again = analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS, truth=True)
    assert again.key == task.key


def test_locks_inside_a_sink_range_are_simulated():
    """The tapered arm's joint 1 has a sink range that trajectories cross (Chapter 6)."""
    task = analyse_sequence(TAPERED, [[0.9, 0.7], [0.735, 0.735]], configs=4, n_points=11)
    simulated = task.moves["simulated"]
    assert simulated[0, 0] > 0  # joint 1
    assert np.all(simulated <= task.moves["locks"] - task.moves["unreachable"])


def test_q0_is_at_x0_within_a_tolerance_that_scales_with_the_reach():
    """q0 may miss x_0 by 1e-9 of the reach (round-off of a user's x_0), no more."""
    for scale in (1.0, 100.0):
        arm = PlanarArm(scale * np.ones(3))
        x0 = arm.fkine(Q0)
        shift = np.array([1e-9 * arm.reach, 0.0])
        near = analyse_sequence(arm, [x0 + shift / 2, scale * paper.XD], q0=Q0, n_points=POINTS)
        assert near.valid == 1
        with pytest.raises(ValueError, match=r"^q0 places the end effector at"):
            analyse_sequence(arm, [x0 + 2 * shift, scale * paper.XD], q0=Q0, n_points=POINTS)


def test_a_finding_names_its_lock_as_a_user_counts():
    """The one false claim of a two-move task of the tapered arm (tests/test_cli_json.py).

    Joint 3 locks at the first point of move 1, where the arm is still at x_0; the
    guarantee covers it, but on move 2, started where the arm came to rest at x_1 with
    joint 3 still locked, it ends singular.
    """
    path = FALSE_CLAIM
    task = analyse_sequence(TAPERED, path, configs=4, n_points=9, truth=True)
    (finding,) = task.findings
    assert analyse_sequence(TAPERED, path, configs=4, n_points=9).findings == []  # truth only
    assert set(finding) == {"move", "joint", "point", "q_deg", "failed_move", "start_deg",
                            "outcome", "q_final_deg"}  # fmt: skip
    named = [finding[k] for k in ("move", "joint", "point", "failed_move", "outcome")]
    assert named == [1, 3, 1, 2, "singular"]
    q_lock, start = np.radians(finding["q_deg"]), np.radians(finding["start_deg"])
    np.testing.assert_allclose(TAPERED.fkine(q_lock), path[0], atol=1e-9)
    np.testing.assert_allclose(TAPERED.fkine(start), path[1], atol=1e-6)
    assert start[2] == q_lock[2]  # joint 3 stays locked from move 1 on
    # It ends singular: all links in line (σ_min of J near 0), joint 3 still locked.
    q_final = np.radians(finding["q_final_deg"])
    assert q_final[2] == q_lock[2]
    assert np.linalg.svd(TAPERED.jacob(q_final), compute_uv=False)[-1] < 1e-3


@pytest.mark.parametrize(
    "path, simulated, failed",
    [
        (NONE_IN_MOVE_1, [[0, 0, 0], [10, 0, 0]], [[0, 0, 0], [3, 0, 0]]),
        (ONE_IN_MOVE_1, [[1, 0, 0], [2, 0, 0]], [[1, 0, 0], [0, 0, 0]]),
    ],
    ids=["none-in-move-1", "one-in-move-1"],
)  # fmt: skip
def test_simulated_locks_end_alike_with_or_without_the_others(path, simulated, failed):
    """The guarantee's simulated locks fail alike whether or not every other lock runs too.

    On these tasks (found by a search over random tasks) move 1 has no lock to simulate,
    or one, that fails: the chains must simulate a move with no lock or a single one of
    its own as any other.
    """
    alone = analyse_sequence(TAPERED, path, configs=4, n_points=9)
    assert alone.moves["simulated"].tolist() == simulated
    assert alone.moves["failed"].tolist() == failed
    every = analyse_sequence(TAPERED, path, configs=4, n_points=9, truth=True)
    np.testing.assert_array_equal(every.moves["failed"], alone.moves["failed"])
    np.testing.assert_array_equal(every.moves["simulated"], alone.moves["simulated"])


def test_the_second_memory_check_counts_the_locks_to_simulate(monkeypatch):
    """Before it simulates, the task checks its memory again with the locks to simulate.

    The budget is set between the first estimate (trajectories and flags) and the
    second (with every reachable lock simulated, as with the truth).
    """
    import fttools.analysis.memory as memory

    path = NONE_IN_MOVE_1
    task = analyse_sequence(TAPERED, path, configs=4, n_points=9, truth=True)
    simulated = int((task.moves["locks"] - task.moves["unreachable"]).sum())
    C = task.configurations
    first = memory.sequence_memory_estimate(TAPERED, 2, task.settings, configurations=C)
    second = memory.sequence_memory_estimate(
        TAPERED, 2, task.settings, configurations=C, simulated=simulated
    )
    assert first.total < second.total
    budget = (first.total + second.total) // 2
    monkeypatch.setattr(memory, "memory_budget", lambda: (budget, 10 * budget))
    with pytest.raises(MemoryLimitError, match=f", {simulated} locks simulated"):
        analyse_sequence(TAPERED, path, configs=4, n_points=9, truth=True)
