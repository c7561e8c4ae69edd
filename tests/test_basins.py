"""Separatrices and basin maps (paper §IV-B, Fig. 2)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fttools import PlanarArm, paper
from fttools.theory.basins import basin_map, boundary_distance, separatrices
from fttools.theory.stability import stationary_points
from fttools.util.circle import wrap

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
        # They start offset = 1e-6 from the saddle (basins.separatrices; measured 1.0e-6):
        # 10× allowed.
        assert np.linalg.norm(wrap(c.q[0] - points[c.saddle].q)) < 1e-5
        # They stay in the slice: the locked joint is not integrated (measured error 0).
        np.testing.assert_array_equal(c.q[:, JOINT - 1], ANGLE)


def test_basins_are_those_of_the_two_solutions(fig2):
    points, _, bmap = fig2
    sinks = [k for k, p in enumerate(points) if p.stability == "sink"]
    assert sorted(np.unique(bmap.labels).tolist()) == sinks
    assert all(points[k].at_target for k in sinks)
    # A sum of two count ratios: rounding of ≤ 2 ulp (measured 0); 1e-14 allowed.
    assert sum(bmap.fraction(k) for k in sinks) == pytest.approx(1.0, abs=1e-14)


def test_traced_boundaries_agree_with_brute_force(fig2):
    _, curves, bmap = fig2
    d = boundary_distance(bmap, curves)
    cell = 2 * np.pi / len(bmap.axes[0])
    assert len(d) > 0
    # The midpoint between two differently labelled cells is at most half a cell
    # diagonal from the true boundary: allow one cell.
    assert d.max() <= cell


def _rest_by_lsoda(q0):
    """Where the failed arm of Fig. 2 comes to rest, by scipy's LSODA on the plain law.

    Independent of the map's integrator (fttools' batched Dormand–Prince) and of
    its velocity field: ``q̇ = P J⁺ (x_d − f(q))`` written here with NumPy's pinv.
    """
    free = np.ones(3)
    free[JOINT - 1] = 0.0

    def f(_, q):
        return free * (np.linalg.pinv(ARM.jacob(q)) @ (paper.XD - ARM.fkine(q)))

    sol = solve_ivp(f, (0.0, 60.0), q0, method="LSODA", rtol=1e-10, atol=1e-12)
    return sol.y[:, -1]


def test_start_in_a_basin_ends_at_its_solution(fig2):
    """Starts off the cell centres the map simulated, run by another integrator, end at the
    rest point the map labels their cell with (cells next to a boundary left out)."""
    points, _, bmap = fig2
    labels = bmap.labels
    # Interior cells: all eight neighbours (on the torus) carry the same label.
    same = np.ones_like(labels, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            same &= np.roll(np.roll(labels, di, axis=0), dj, axis=1) == labels
    rng = np.random.default_rng(5)
    ii, jj = np.nonzero(same & (labels >= 0))
    pick = rng.choice(len(ii), 12, replace=False)
    cell = 2 * np.pi / len(bmap.axes[0])
    for k in pick:
        offset = rng.uniform(-0.4, 0.4, 2) * cell  # inside the cell, not at its centre
        q0 = np.array([bmap.axes[0][ii[k]] + offset[0], ANGLE, bmap.axes[1][jj[k]] + offset[1]])
        q_rest = _rest_by_lsoda(q0)
        # Measured ≤ 8.5e-12 rad over these 12 starts: LSODA's tolerances (rtol 1e-10,
        # atol 1e-12) dominate, the slowest decay left, e^{-0.49·60} ≈ 2e-13, is below them.
        # 1e-10 allowed (12×), far below the distance between the two solutions (> 1 rad).
        assert np.linalg.norm(wrap(q_rest - points[labels[ii[k], jj[k]]].q)) < 1e-10


@pytest.mark.parametrize("grid", [0, -1, 1, 2.5, "90"])
def test_basin_map_names_a_bad_grid(grid):
    with pytest.raises(ValueError, match="grid must be an integer >= 2"):
        basin_map(ARM, paper.XD, JOINT, ANGLE, grid=grid)
