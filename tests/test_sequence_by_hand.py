"""A task's measures and chains against values worked out in the test (issue 26).

How the moves of a task combine (each by its share of the task's length, the points of
a move by the trapezoid rule) and where the next move starts (where the failed arm came
to rest at the previous target) are written out here from §V and the module notes of
:mod:`fttools.analysis.sequence`, with the public pieces only: the healthy motion, the
closed-form annulus of §III (:func:`~fttools.theory.reachable.target_reachable`) and one
plain simulation per lock and move (:func:`~fttools.simulate_motion`, no certificate).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    plain_chains,
    plain_healthy_task,
    plain_reach,
    plain_task_measures,
    trapezoid_weights,
)
from hypothesis import Phase, assume, given, settings
from hypothesis import strategies as st
from test_sequence_unit import NONE_IN_MOVE_1, ONE_IN_MOVE_1

from fttools import ControlLaw, Outcome, PlanarArm, simulate_motion
from fttools.analysis.sequence import analyse_sequence
from fttools.analysis.settings import SweepSettings
from fttools.analysis.target import analyse_target
from fttools.theory.sampling import self_motion_samples_many
from fttools.util.circle import wrap

UNIT = PlanarArm([1.0, 1.0, 1.0])
TAPERED = PlanarArm([1.0, 0.7, 0.4])

#: Measures (percent) recomputed here against the module's: the same sums of weights in
#: another order, measured to differ by at most 2e-14; 1e-9 leaves round-off room and is
#: far below the smallest change one lock point makes (100 · ½ / (n_points − 1) · L_j / L,
#: above 1 percent for the tasks here).
MEASURE_TOL = 1e-9
#: A rest point from the simulation against its closed form: the motion stops within the
#: engine's arrival tolerance of x_d; measured 6e-11 rad at most on the task below (2.7e-8
#: on the unit arm's). 1e-6 rad leaves that margin and still tells the two elbow
#: solutions apart (measured at least 2.2 rad apart here).
REST_TOL = 1e-6

#: Tasks with move lengths that are round numbers (axis-parallel moves):
#: lengths 0.5, 1.5 and 0.5, 1.5, 1.0.
TWO_MOVES = np.array([[2.0, 0.0], [2.0, 0.5], [0.5, 0.5]])
THREE_MOVES = np.array([[2.0, 0.0], [2.0, 0.5], [0.5, 0.5], [0.5, 1.5]])
TWO_LENGTHS = np.array([0.5, 1.5])
THREE_LENGTHS = np.array([0.5, 1.5, 1.0])
#: A task shorter than 1 in all, from another configuration (found by a search over
#: random short tasks on which the weighting shows): lengths 0.12 and 0.37.
SHORT_Q0 = np.radians([49.306, -82.877, -165.25])
SHORT_LENGTHS = np.array([0.12, 0.37])
_SHORT_DIRECTIONS = np.array([[0.1922, -0.9814], [0.2672, 0.9636]])
SHORT_MOVES = PlanarArm([1.0, 1.0, 1.0]).fkine(SHORT_Q0) + np.vstack(
    [[0.0, 0.0], np.cumsum(SHORT_LENGTHS[:, None] * _SHORT_DIRECTIONS
                           / np.linalg.norm(_SHORT_DIRECTIONS, axis=1, keepdims=True), axis=0)]
)  # fmt: skip
#: A configuration of the unit arm at x_0 = (2, 0), elbows bent the same way.
Q0 = np.array([-np.pi / 3, np.pi / 3, np.pi / 3])
POINTS = 11
#: A two-move task of the tapered arm from this configuration, on which a joint-1 lock's
#: second move succeeds or fails by where it starts (found by a search over random tasks).
REST_Q0 = np.radians([67.0, 22.0, 59.0])
REST_TARGETS = np.array([[0.73, 1.65], [1.18, 0.49]])
#: A weighted law with a gain and a speed cap: the chains of a task must use the task's law.
WEIGHTED = ControlLaw(gain=2.0, max_speed=1.0, weight=[1.0, 2.0, 3.0])


@pytest.mark.parametrize(
    "path, lengths, q0",
    [(TWO_MOVES, TWO_LENGTHS, Q0), (THREE_MOVES, THREE_LENGTHS, Q0),
     (SHORT_MOVES, SHORT_LENGTHS, SHORT_Q0)],
    ids=["two", "three", "short"],
)  # fmt: skip
def test_moves_weigh_by_their_share_of_the_task_length(path, lengths, q0):
    """f_R = Σ_j (L_j / L) Σ_p w_p r_jp with the lengths known by construction."""
    np.testing.assert_allclose(np.linalg.norm(np.diff(path, axis=0), axis=-1), lengths)
    np.testing.assert_allclose(UNIT.fkine(q0), path[0], atol=1e-12)
    task = analyse_sequence(UNIT, path, q0=q0, n_points=POINTS)
    moves = plain_healthy_task(UNIT, path, q0, POINTS)
    reach = plain_reach(UNIT, path, moves)
    w = trapezoid_weights(POINTS)
    # per_move[j, c, p]: case c (any, 1, 2, 3) at point p of move j, the one configuration.
    per_move = np.array([np.vstack([r[0].all(axis=-1), r[0].T]) for r in reach])
    by_move = per_move @ w  # the fraction of each move, per case
    expected = 100 * (lengths / lengths.sum()) @ by_move
    equal = 100 * by_move.mean(axis=0)
    for col, case in enumerate(task.cases):
        assert task.measure("Ravg", case) == pytest.approx(expected[col], abs=MEASURE_TOL), case
    # The task is one where the weighting shows: by points (every move has POINTS) or
    # equally the measure would be off by more than a percent for some case.
    assert np.max(np.abs(equal - expected)) > 1.0
    # And one whose moves are neither all guaranteed nor all lost.
    assert np.any((by_move > 0) & (by_move < 1))


@st.composite
def unit_tasks(draw):
    """Two or three moves of the unit arm from Q0, positions in an annulus of its workspace.

    The annulus keeps clear of the arm's critical radii 1 and 3 (every link collinear),
    where the self-motion manifolds, and so the targets' analyses, are degenerate.
    """
    k = draw(st.integers(2, 3))
    radius = st.floats(1.2, 2.7)
    angle = st.floats(-np.pi, np.pi)
    xs = [draw(st.tuples(radius, angle)) for _ in range(k)]
    path = np.array([UNIT.fkine(Q0), *[[r * np.cos(a), r * np.sin(a)] for r, a in xs]])
    assume(np.all(np.linalg.norm(np.diff(path, axis=0), axis=-1) > 0.2))
    return path


# About 1 s an example (the targets' analyses): 8 examples, and no shrinking, which took
# minutes on a planted bug (the failing task is reported as drawn).
@settings(max_examples=8, phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(path=unit_tasks())
def test_random_tasks_weigh_their_moves_by_length(path):
    """The same formula on random tasks: each move's share is its task-space length."""
    moves = plain_healthy_task(UNIT, path, Q0, POINTS, require_regular=False)
    assume(moves is not None)
    task = analyse_sequence(UNIT, path, q0=Q0, n_points=POINTS)
    assert task.valid == 1
    reach = plain_reach(UNIT, path, moves)
    lengths = np.linalg.norm(np.diff(path, axis=0), axis=-1)
    per_move = np.array([np.vstack([r[0].all(axis=-1), r[0].T]) @ trapezoid_weights(POINTS)
                         for r in reach])  # fmt: skip
    expected = 100 * (lengths / lengths.sum()) @ per_move
    full = 100 * np.all([np.vstack([r[0].all(axis=-1), r[0].T]).all(axis=-1) for r in reach], 0)
    for col, case in enumerate(task.cases):
        assert task.measure("Ravg", case) == pytest.approx(expected[col], abs=MEASURE_TOL)
        assert task.measure("R100", case) == full[col]


@pytest.mark.parametrize(
    "length, law",
    [("task", None), ("joint", None), ("task", WEIGHTED)],
    ids=["task", "joint", "weighted"],
)
def test_a_cycle_is_its_plain_chains(length, law):
    """Every reachable lock of a three-move cycle simulated plainly, move after move.

    The truth T of the task (every reachable lock through its remaining moves) and R
    against the same sums written out here; the per-move counts of misses too. With a
    weighted law both the nominal moves and the failed arm's motions use it.
    """
    path = np.array([[0.9, 0.7], [-0.5, 1.1], [0.6, -0.9], [0.9, 0.7]])
    settings = SweepSettings(configs=3, n_points=POINTS, length=length, law=law or ControlLaw())
    task = analyse_sequence(TAPERED, path, settings=settings, truth=True)
    starts = self_motion_samples_many(TAPERED, path[:1], settings.configs)[0]
    assert task.valid == len(starts)
    hand, reach, ok = plain_task_measures(TAPERED, path, starts, POINTS, length, law=law)
    for name, values in hand.items():
        for col, case in enumerate(task.cases):
            assert task.measure(name, case) == pytest.approx(
                values[col], abs=MEASURE_TOL, nan_ok=True
            ), (name, case)
    missed = np.array([(r & ~c).sum(axis=(0, 1)) for r, c in zip(reach, ok, strict=True)])
    np.testing.assert_array_equal(task.moves["truth_failed"], missed)
    assert missed.sum() > 0  # some chains miss: the comparison sees which


def _elbow_solution(arm, theta1, x, elbow_sign):
    """Joint 1 locked at θ1: the 2R sub-arm (links 2, 3) at x, the elbow bent ``elbow_sign``."""
    l1, l2, l3 = arm.links
    d = x - l1 * np.array([np.cos(theta1), np.sin(theta1)])
    c3 = (d @ d - l2**2 - l3**2) / (2 * l2 * l3)
    t3 = elbow_sign * np.arccos(np.clip(c3, -1.0, 1.0))
    phi = np.arctan2(d[1], d[0]) - np.arctan2(l3 * np.sin(t3), l2 + l3 * np.cos(t3))
    return np.array([theta1, phi - theta1, t3])


def test_the_next_move_starts_where_the_failed_arm_came_to_rest():
    """Joint 1 locked during move 1: the arm rests at the sub-arm's inverse kinematics.

    With joint 1 locked at θ1 the rest of the arm is a 2R arm from l1 (cos θ1, sin θ1):
    it comes to rest at x_1 in the closed-form solution with its elbow bent as at the
    lock, and move 2 starts there. A lock at the last point of move 1 (the arm at x_1
    already) rests where it locked. On this task where move 2 starts decides it: from
    the rest points 8 of the 11 locks miss x_2, from the lock configurations all 11 would.
    The module's misses are those of the chains that start at the rest points.
    """
    path = np.array([TAPERED.fkine(REST_Q0), *REST_TARGETS])
    task = analyse_sequence(TAPERED, path, q0=REST_Q0, n_points=POINTS, truth=True)
    moves = plain_healthy_task(TAPERED, path, REST_Q0, POINTS)
    reach = plain_reach(TAPERED, path, moves)
    assert reach[0][..., 0].all()  # every joint-1 lock of move 1 can reach both targets
    ok, rest = plain_chains(TAPERED, path, moves, reach)
    where, at_x1 = rest[0][0, 1]  # move 1, joint 1: where the arm rests at x_1
    locks = moves[0][where]
    assert not np.isnan(at_x1).any()  # every one reaches x_1
    for q_lock, q_rest in zip(locks, at_x1, strict=True):
        expected = _elbow_solution(TAPERED, q_lock[0], path[1], np.sign(q_lock[2]))
        np.testing.assert_allclose(wrap(q_rest - expected), 0.0, atol=REST_TOL)
    last = where[1] == POINTS - 1
    np.testing.assert_allclose(at_x1[last], locks[last], atol=REST_TOL)
    # Where move 2 starts matters here: from the rest points, or from the locks.
    from_rest = simulate_motion(TAPERED, at_x1, path[2], failed=1, unreachable="stop")
    from_lock = simulate_motion(TAPERED, locks, path[2], failed=1, unreachable="stop")
    assert np.sum(from_rest.outcome != Outcome.CORRECT) == 8
    assert np.all(from_lock.outcome != Outcome.CORRECT)
    missed = np.array([(r & ~c).sum(axis=(0, 1)) for r, c in zip(reach, ok, strict=True)])
    np.testing.assert_array_equal(missed[0], [8, 0, 0])
    np.testing.assert_array_equal(task.moves["truth_failed"], missed)


@pytest.mark.parametrize(
    "path", [NONE_IN_MOVE_1, ONE_IN_MOVE_1], ids=["none-in-move-1", "one-in-move-1"]
)
def test_a_lock_is_simulated_where_a_sink_range_of_a_remaining_target_holds_it(path):
    """The guarantee (§V) simulates a lock that can reach every remaining target and whose
    angle lies in the sink range of one of them; what fails among those is what the
    plain chains say. On these tasks (tests/test_sequence_unit.py) move 1 has no such
    lock, or one.
    """
    task = analyse_sequence(TAPERED, path, configs=4, n_points=POINTS)
    starts = self_motion_samples_many(TAPERED, path[:1], 4)[0]
    moves = plain_healthy_task(TAPERED, path, starts, POINTS)
    reach = plain_reach(TAPERED, path, moves)
    ok, _ = plain_chains(TAPERED, path, moves, reach)
    targets = [analyse_target(TAPERED, x) for x in path[1:]]
    for j, (qm, r, c) in enumerate(zip(moves, reach, ok, strict=True)):
        held = np.zeros(qm.shape, dtype=bool)
        for target in targets[j:]:
            for i in range(3):
                held[..., i] |= target.sink_ranges[i].contains(qm[..., i])
        need = r & held
        np.testing.assert_array_equal(task.moves["simulated"][j], need.sum(axis=(0, 1)))
        np.testing.assert_array_equal(task.moves["failed"][j], (need & ~c).sum(axis=(0, 1)))
    assert task.moves["simulated"].sum() > 0
