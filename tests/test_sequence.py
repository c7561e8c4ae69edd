"""Tasks of several moves: one move is the sweep, more moves can only lose guarantees."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import plain_task_measures

from fttools import PlanarArm, paper
from fttools.analysis.measures import MEASURES
from fttools.analysis.sequence import analyse_sequence, task_path
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import evaluate_samples
from fttools.analysis.target import analyse_target
from fttools.errors import MemoryLimitError, UnreachableTargetError
from fttools.theory.sampling import self_motion_samples_many

UNIT = PlanarArm(paper.LINKS)
TAPERED = PlanarArm([1.0, 0.7, 0.4])
TAPERED_XD = np.array([0.735, 0.735])
SMALL = SweepSettings(configs=6, n_points=11)


@pytest.mark.parametrize(
    "arm, xi, xd, settings",
    [
        (UNIT, [-1.2, 0.4], paper.XD, SMALL),
        (UNIT, [0.3, -2.1], paper.XD, SweepSettings(configs=6, n_points=11, length="joint")),
        (TAPERED, [-1.0, 0.6], TAPERED_XD, SMALL),
        (TAPERED, [0.9, -0.9], TAPERED_XD,
         SweepSettings(configs=6, n_points=11, convergence_base="trajectory")),
    ],
)  # fmt: skip
def test_one_move_is_the_sweep_exactly(arm, xi, xd, settings):
    target = analyse_target(arm, xd)
    task = analyse_sequence(arm, [xi, xd], settings=settings, targets=[target])
    sweep = evaluate_samples(arm, xd, np.array([xi]), target, settings)
    for name in MEASURES:
        for col, case in enumerate(task.cases):
            assert task.measure(name, case) == sweep[name][0, col] or (
                np.isnan(task.measure(name, case)) and np.isnan(sweep[name][0, col])
            ), (name, case)
    np.testing.assert_array_equal(task.moves["simulated"][0], sweep["brute_force"][0])
    np.testing.assert_array_equal(task.moves["failed"][0], sweep["brute_force_failed"][0])
    assert task.valid == sweep["valid"][0] and task.configurations == sweep["configurations"][0]


def test_one_move_with_brute_force_checks():
    """The tapered arm's case needs simulations: the equality above covers them."""
    target = analyse_target(TAPERED, TAPERED_XD)
    task = analyse_sequence(TAPERED, [[-1.0, 0.6], TAPERED_XD], settings=SMALL, targets=[target])
    assert task.moves["simulated"].sum() > 0


@pytest.fixture(scope="module")
def cycle():
    """A pick-and-place cycle of three positions on the tapered arm, with its truth."""
    path = [[0.9, 0.7], [-0.5, 1.1], [0.6, -0.9], [0.9, 0.7]]
    return analyse_sequence(TAPERED, path, settings=SMALL, truth=True)


#: The cycle's truth against its plain chains (conftest.plain_task_measures): the same
#: sums in another order, measured 1.4e-14 apart at most; one lock point moves a measure
#: by more than 0.1 percent here, so 1e-9 tells any changed lock from round-off.
TRUTH_TOL = 1e-9


def test_a_longer_task_keeps_fewer_guarantees(cycle):
    first = analyse_sequence(TAPERED, cycle.path[:2], settings=SMALL)
    for case in cycle.cases:
        assert cycle.measure("R100", case) <= first.measure("R100", case)
        assert cycle.measure("Ravg", case) <= 100.0
    # The truth T, relative to the reachable portion (the default base), is that of every
    # reachable lock simulated plainly through its remaining moves.
    assert cycle.settings.convergence_base == "reachable"
    starts = self_motion_samples_many(TAPERED, cycle.path[:1], SMALL.configs)[0]
    hand, _, _ = plain_task_measures(TAPERED, cycle.path, starts, SMALL.n_points)
    for name in ("Tavg", "T100", "Ravg", "R100"):
        for col, case in enumerate(cycle.cases):
            assert cycle.measure(name, case) == pytest.approx(
                hand[name][col], abs=TRUTH_TOL, nan_ok=True
            ), (name, case)
    assert np.isfinite(hand["Tavg"]).all() and np.nanmin(hand["Tavg"]) < 100.0
    assert cycle.moves["locks"].shape == (3, 3)
    assert np.all(cycle.moves["truth_failed"] >= cycle.moves["failed"])
    assert cycle.breaks.shape == (3, SMALL.n_points, 4)
    assert np.all((cycle.breaks >= 0) & (cycle.breaks <= 1))
    # An arbitrary joint breaks the task wherever some joint does.
    assert np.all(cycle.breaks[..., 0] >= cycle.breaks[..., 1:].max(axis=-1) - 1e-12)


def test_json_and_tables(cycle):
    doc = json.loads(json.dumps(cycle.to_dict()))
    assert len(doc["moves"]) == 3 and doc["moves"][0]["from"] == [0.9, 0.7]
    assert set(doc["measures"]) == set(MEASURES) and set(doc["truth"]) == {"T100", "Tavg", "Tsens"}
    assert set(doc["moves"][1]["locks"]) == {"1", "2", "3"}
    assert len(doc["breaks"]["any"]) == 3
    assert "T100" in cycle.summary().to_markdown()
    assert cycle.moves_table().to_markdown().count("\n") >= 9


def test_from_one_configuration():
    q0 = np.radians([30.0, 40.0, 50.0])
    x0 = UNIT.fkine(q0)
    task = analyse_sequence(UNIT, [x0, paper.XD, [-1.0, 1.0]], q0=q0, settings=SMALL)
    assert task.configurations == 1 and task.measure("R100") in (0.0, 100.0)
    with pytest.raises(ValueError, match="not at x_0"):
        analyse_sequence(UNIT, [[1.0, 0.5], paper.XD], q0=q0, settings=SMALL)


@pytest.mark.parametrize(
    "path, error, message",
    [
        ([[1.5, 1.5]], ValueError, "at least two positions"),
        ([[1.5, 1.5], [3.5, 0.0]], UnreachableTargetError, "x_1"),
        ([[1.5, 1.5], [0.0, 0.0]], ValueError, "x_1 = [0.0, 0.0] is at the base"),
        ([[1.5, 1.5], [0.5, 0.5], [0.5, 0.5]], ValueError, "x_1 and x_2 of the path are the same"),
        ([1.5, 1.5, 0.5], ValueError, "sequence of positions"),
    ],
)
def test_bad_paths(path, error, message):
    with pytest.raises(error, match=message.replace("[", r"\[").replace("]", r"\]")):
        task_path(UNIT, path)


class TestMemory:
    """The memory of a task is estimated, and a task that cannot fit refused, first."""

    PATH = ((1.5, 1.5), (-0.5, 1.8))

    def test_a_huge_task_is_refused_before_anything_is_computed(self, monkeypatch):
        import time

        import fttools.analysis.sequence as sequence

        def never(*args, **kw):
            raise AssertionError("the trajectories were computed")

        monkeypatch.setattr(sequence, "healthy_motion", never)
        monkeypatch.setattr(sequence, "analyse_target", never)
        q0 = self_motion_samples_many(UNIT, np.array(self.PATH[:1]), 1)[0][0]
        start = time.monotonic()
        for start_at, points, truth in [(None, 100_000, False), (None, 100_000, True),
                                        (q0, 1_000_000_000, False)]:  # fmt: skip
            settings = SweepSettings(configs=100_000, n_points=points)
            with pytest.raises(MemoryLimitError, match="the task would need about") as info:
                analyse_sequence(UNIT, self.PATH, q0=start_at, settings=settings, truth=truth)
            assert info.value.parameters == {
                "configs": settings.configs,
                "n_points": settings.n_points,
            }
        assert time.monotonic() - start < 10

    def test_a_normal_task_passes(self):
        from fttools.analysis.memory import check_sequence_memory

        estimate = check_sequence_memory(UNIT, 3, SweepSettings(), truth=True)
        assert 0 < estimate.total < 1e9
        task = analyse_sequence(UNIT, self.PATH, settings=SMALL)
        assert task.valid > 0

    def test_the_estimate_is_linear_in_configurations_points_and_moves(self):
        from fttools.analysis.memory import sequence_memory_estimate

        def total(configs, points, moves, **kw):
            settings = SweepSettings(configs=configs, n_points=points)
            return sequence_memory_estimate(UNIT, moves, settings, **kw).total

        base = total(10, 20, 1)
        assert base > 0
        for configs, points, moves in [(20, 20, 1), (10, 40, 1), (10, 20, 2), (30, 60, 4)]:
            factor = configs * points * moves / (10 * 20)
            assert total(configs, points, moves) == pytest.approx(factor * base, rel=1e-12)
            # Every lock simulated: still linear, and more per point.
            truth = total(configs, points, moves, truth=True)
            assert truth == pytest.approx(factor * total(10, 20, 1, truth=True), rel=1e-12)
            assert truth > total(configs, points, moves)
        assert total(10, 20, 1, configurations=1) * 20 == pytest.approx(base, rel=1e-12)

    def test_the_locks_to_simulate_are_counted_before_they_are_simulated(self, monkeypatch):
        """A budget the trajectories fit in but their brute-force chains do not."""
        import fttools.analysis.memory as memory
        import fttools.analysis.sequence as sequence

        path = [[0.9, 0.7], [-0.5, 1.1], [0.6, -0.9], [0.9, 0.7]]
        settings = SweepSettings(configs=12, n_points=21)
        task = analyse_sequence(TAPERED, path, settings=settings)
        simulated = int(task.moves["simulated"].sum())
        assert simulated > 0
        fits = memory.sequence_memory_estimate(
            TAPERED, 3, settings, configurations=task.configurations
        ).total
        monkeypatch.setattr(memory, "memory_budget", lambda: (fits, 2 * fits))

        def never(*args, **kw):
            raise AssertionError("the locks were simulated")

        monkeypatch.setattr(sequence, "simulate_motion", never)
        with pytest.raises(MemoryLimitError, match=f"{simulated} locks simulated"):
            analyse_sequence(TAPERED, path, settings=settings)

    def test_a_truth_that_fits_is_not_refused_by_counting_every_lock(self, monkeypatch):
        """Only the reachable locks are simulated: a budget they fit in runs the truth."""
        import fttools.analysis.memory as memory

        path = [[0.9, 0.7], [1.6, 0.2]]  # x_1 near the edge: many locks leave it unreachable
        settings = SweepSettings(configs=6, n_points=11)
        task = analyse_sequence(TAPERED, path, settings=settings, truth=True)
        # With the truth every reachable lock is simulated.
        simulated = int((task.moves["locks"] - task.moves["unreachable"]).sum())
        every = int(task.moves["locks"].sum())
        assert 0 < simulated < every
        fits = memory.sequence_memory_estimate(
            TAPERED, 1, settings, configurations=task.configurations, simulated=simulated
        ).total
        all_locks = memory.sequence_memory_estimate(
            TAPERED, 1, settings, configurations=task.configurations, truth=True
        ).total
        assert fits < all_locks
        monkeypatch.setattr(memory, "memory_budget", lambda: (fits, 2 * fits))
        again = analyse_sequence(TAPERED, path, settings=settings, truth=True)
        np.testing.assert_array_equal(again.moves["locks"], task.moves["locks"])
