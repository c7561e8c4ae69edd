"""Validate once, at the boundary (issue 25): the checked target and the arm's capabilities."""

from __future__ import annotations

import collections

import numpy as np
import pytest

import fttools as ft
from fttools import PlanarArm, paper
from fttools.errors import UnreachableTargetError, UnsupportedArmError
from fttools.model.arm import CLOSED_FORM_3R, ONE_REDUNDANCY, PLANAR_CHAIN, WRIST_3R
from fttools.model.checked import CheckedTarget, check_target, target_position

TAPERED = PlanarArm([1.0, 0.7, 0.4])
TAPERED_XD = [0.735, 0.735]


@pytest.fixture
def counted(monkeypatch):
    """Count every call of :meth:`PlanarArm.check_reachable`."""
    calls = collections.Counter()
    original = PlanarArm.check_reachable

    def check_reachable(self, x, name="x_d"):
        calls[name] += 1
        return original(self, x, name)

    monkeypatch.setattr(PlanarArm, "check_reachable", check_reachable)
    return calls


def test_a_checked_target_is_trusted(counted):
    target = check_target(PlanarArm(), paper.XD)
    assert counted["x_d"] == 1
    assert target_position(PlanarArm(), target) is target.xd
    assert check_target(PlanarArm(), target) is target
    assert counted["x_d"] == 1
    np.testing.assert_array_equal(np.asarray(target), paper.XD)
    with pytest.raises(ValueError, match="read-only"):
        target.xd[0] = 0.0


def test_a_target_checked_for_another_arm_is_checked_again(counted):
    target = check_target(PlanarArm(), [2.5, 0.0])
    with pytest.raises(UnreachableTargetError, match="out of reach"):
        target_position(TAPERED, target)


def test_a_batch_splits_into_checked_rows(counted):
    batch = check_target(PlanarArm(), [[1.5, 1.5], [1.0, 0.5]])
    rows = batch.rows()
    assert [type(r) for r in rows] == [CheckedTarget, CheckedTarget]
    np.testing.assert_array_equal(rows[1].xd, [1.0, 0.5])
    assert counted["x_d"] == 1


@pytest.mark.parametrize("grid", [6, 10])
def test_a_sweep_checks_its_target_a_bounded_number_of_times(counted, grid):
    """However fine the grid and however many chunks, x_d is checked once.

    The tapered arm's case needs brute-force simulations (the failed arm run in
    every chunk), so the engine is reached from every chunk.
    """
    settings = ft.SweepSettings(configs=4, n_points=6)
    result = ft.sweep(TAPERED, TAPERED_XD, grid=grid, settings=settings, chunk_size=8)
    assert result.brute_force.sum() > 0
    # Once, by the sweep: the target analysis, the boxes, the manifolds, the chunks'
    # samplers, trajectories and failed-arm simulations all take the checked target
    # (before issue 25 an 8 x 8 grid of the paper's arm checked it 202 times).
    assert dict(counted) == {"x_d": 1}


def test_the_capability_is_reported_by_the_arm():
    assert CLOSED_FORM_3R in PlanarArm().capabilities
    assert CLOSED_FORM_3R in TAPERED.capabilities
    # Every planar arm is a planar chain (the compiled kernels); the 4R positioner no more.
    assert PlanarArm([1, 1, 1, 1]).capabilities == {PLANAR_CHAIN}
    # The 4R pose arm is in the class of one degree of redundancy, without the 3R closed forms
    # but with its wrist's (the samples of the sweep).
    assert PlanarArm([1, 1, 1, 1], task="pose").capabilities == {
        ONE_REDUNDANCY,
        WRIST_3R,
        PLANAR_CHAIN,
    }
    assert ONE_REDUNDANCY in PlanarArm().capabilities
    with pytest.raises(ValueError, match="unknown capability"):
        PlanarArm().require("flying", "the analysis")


FOUR_LINKS = PlanarArm([1.0, 1.0, 1.0, 1.0])
XD4 = [2.0, 1.0]
#: Analyses of the planar 3R positioner: each refuses another arm with the one message.
ANALYSES_3R = {
    "the sink scan": lambda: ft.theory.sink_scan.scan_sink_range(FOUR_LINKS, XD4, 1),
    "post-failure solutions": lambda: ft.theory.timing.post_failure_solutions(
        FOUR_LINKS, np.zeros(4), XD4, 1
    ),
}


def test_an_arm_outside_the_class_is_refused_with_the_class_it_needs():
    # The target analysis starts from the self-motion manifolds, which need n = m + 1.
    with pytest.raises(
        UnsupportedArmError,
        match=r": implemented for arms with one degree of redundancy, n = m \+ 1 \(planar: 3 "
        r"links for the position task, 4 for the pose task; spatial: 4 joints for the position "
        r"task, 7 for the pose task\) only; "
        r"this arm has 4 links and the position task",
    ):
        ft.analyse_target(FOUR_LINKS, XD4)
    with pytest.raises(UnsupportedArmError, match=r"rest configurations: .*one degree of redund"):
        ft.rest_configurations(FOUR_LINKS, XD4, 1, 0.3)
    # §V for the class (the pose arm's sweep): the same message, before any computing.
    with pytest.raises(UnsupportedArmError, match=r"workspace analysis of §V: .*one degree of"):
        ft.sweep(FOUR_LINKS, XD4, grid=4)
    with pytest.raises(UnsupportedArmError, match=r"initial position \(§V\): .*one degree of"):
        ft.initial_sweep(FOUR_LINKS, XD4, grid=4)


@pytest.mark.parametrize("name", sorted(ANALYSES_3R))
def test_every_3r_analysis_refuses_other_arms_with_one_message(name):
    with pytest.raises(
        UnsupportedArmError,
        match=r": implemented for the planar 3R positioner \(3 links, the position task\) "
        r"only; this arm has 4 links and the position task",
    ):
        ANALYSES_3R[name]()
