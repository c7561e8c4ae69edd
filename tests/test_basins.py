"""Separatrices and basin maps (paper §IV-B, Fig. 2)."""

from __future__ import annotations

import numpy as np
import pytest

from fttools import PlanarArm, paper, simulate_motion
from fttools.basins import basin_map, boundary_distance, separatrices
from fttools.circle import wrap
from fttools.stability import stationary_points

ARM = PlanarArm()
JOINT = paper.FIG2_JOINT  # Fig. 2: joint 2 locked at 45°
ANGLE = np.radians(paper.FIG2_ANGLE_DEG)


@pytest.fixture(scope="module")
def fig2():
    points = stationary_points(ARM, paper.XD, JOINT, ANGLE)
    curves = separatrices(ARM, paper.XD, JOINT, ANGLE, points=points)
    bmap = basin_map(ARM, paper.XD, JOINT, ANGLE, grid=40, points=points)
    return points, curves, bmap


def test_separatrices_leave_the_saddles(fig2):
    points, curves, _ = fig2
    assert len(curves) == 4
    for c in curves:
        assert points[c.saddle].stability == "saddle"
        assert np.linalg.norm(wrap(c.q[0] - points[c.saddle].q)) < 1e-5
        np.testing.assert_allclose(c.q[:, JOINT - 1], ANGLE)  # they stay in the slice


def test_basins_are_those_of_the_two_solutions(fig2):
    points, _, bmap = fig2
    sinks = [k for k, p in enumerate(points) if p.stability == "sink"]
    assert sorted(np.unique(bmap.labels).tolist()) == sinks
    assert all(points[k].at_target for k in sinks)
    assert sum(bmap.fraction(k) for k in sinks) == pytest.approx(1.0)


def test_traced_boundaries_agree_with_brute_force(fig2):
    _, curves, bmap = fig2
    d = boundary_distance(bmap, curves)
    cell = 2 * np.pi / len(bmap.axes[0])
    assert len(d) > 0
    # The midpoint between two differently labelled cells is at most half a cell
    # diagonal from the true boundary: allow one cell.
    assert d.max() <= cell


def test_start_in_a_basin_ends_at_its_solution(fig2):
    points, _, bmap = fig2
    rng = np.random.default_rng(5)
    ii, jj = rng.integers(0, 40, 25), rng.integers(0, 40, 25)
    q0 = np.stack([bmap.axes[0][ii], np.full(25, ANGLE), bmap.axes[1][jj]], axis=-1)
    res = simulate_motion(ARM, q0, paper.XD, failed=JOINT)
    for k in range(25):
        target = points[bmap.labels[ii[k], jj[k]]].q
        assert np.linalg.norm(wrap(res.q_final[k] - target)) < 1e-4
