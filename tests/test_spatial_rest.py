"""Failed spatial arms: the pose error's derivative, eq. 17, Theorem 1's rest points (issue 29)."""

from __future__ import annotations

import numpy as np
import pytest

import fttools as ft
from fttools.model.field import (
    VelocityField,
    field_jacobian,
    finite_difference_jacobian,
    locked_mask,
)
from fttools.model.robots import robot
from fttools.theory.rest_numeric import erroneous_from, slice_starts
from fttools.theory.stationary import rest_configurations
from fttools.util.circle import unique_on_torus

#: Start and goal of the Panda's failures in these tests (radians).
Q_START = np.array([0.3, -0.5, 0.2, -2.0, 0.3, 1.9, 0.6])
Q_GOAL = np.array([0.5, -0.2, 0.0, -1.7, 0.1, 2.1, 0.3])


@pytest.fixture(scope="module")
def panda():
    return robot("panda")


@pytest.fixture(scope="module")
def goal(panda):
    return panda.fkine(Q_GOAL)


def test_the_error_derivative_is_exact_far_from_the_target(panda):
    # Central differences of e = [p_d - p; log(R_d R^T)] at orientation errors up to 2.5 rad:
    # -J alone is wrong by order one there (the rotation vector does not move as -omega).
    # (Nearer the half turn, the logarithm's cut, the central differences lose digits.)
    rng, h = np.random.default_rng(11), 1e-6
    q = rng.uniform(-np.pi, np.pi, (60, 7))
    xd = panda.fkine(rng.uniform(-np.pi, np.pi, 7))
    q = q[np.linalg.norm(panda.task_error(xd, q)[:, 3:], axis=-1) < 2.5]
    assert len(q) >= 20
    e, J = panda.task_error(xd, q), panda.jacob(q)
    D = panda.error_derivative(e, J)
    for k in range(7):
        dq = h * np.eye(7)[k]
        fd = (panda.task_error(xd, q + dq) - panda.task_error(xd, q - dq)) / (2 * h)
        np.testing.assert_allclose(D[..., k], fd, rtol=0, atol=1e-8)
    assert np.abs(D + J).max() > 0.1
    planar = ft.PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
    qp = rng.uniform(-np.pi, np.pi, (5, 4))
    J = planar.jacob(qp)
    np.testing.assert_array_equal(planar.error_derivative(None, J), -J)


@pytest.mark.parametrize("joint", [1, 4, 7])
def test_the_linearisation_of_eq_17_matches_finite_differences(panda, goal, joint):
    q = Q_START + np.random.default_rng(joint).normal(size=(6, 7)) * 0.3
    lock = locked_mask(joint, 7, (6,))
    A = field_jacobian(panda, q, goal, joint)
    A = np.where(lock[:, :, None] | lock[:, None, :], 0.0, A)
    g = VelocityField(panda)
    F = finite_difference_jacobian(lambda qq: g(qq, goal, lock), q, lock, 1e-6)
    np.testing.assert_allclose(A, F, rtol=0, atol=1e-8)


@pytest.mark.parametrize(("joint", "angle"), [(1, 0.3), (4, -2.5), (2, 1.0)])
def test_rest_points_solve_theorem_1_and_more_starts_find_no_new_one(panda, goal, joint, angle):
    points = rest_configurations(panda, goal, joint, angle)
    g = VelocityField(panda)
    erroneous = np.array([p.q for p in points if not p.at_target]).reshape(-1, 7)
    correct = np.array([p.q for p in points if p.at_target]).reshape(-1, 7)
    assert len(erroneous) > 0
    for q in (erroneous, correct):
        if not len(q):  # no post-failure solution: x_d out of the locked arm's reach
            continue
        np.testing.assert_allclose(q[:, joint - 1], angle, atol=1e-12)
        h, _, _, _ = g.gain_free(q, goal, locked_mask(joint, 7, (len(q),)))
        assert np.abs(h).max() <= 1e-9  # at rest: only the locked joint is commanded
    assert np.all(panda.task_distance(goal, erroneous) > 1e-6)
    assert np.all(panda.task_distance(goal, correct) <= 1e-12)
    # Twice as many starts from another generator: no erroneous point beyond these.
    rng = np.random.default_rng(1000 + joint)
    starts = rng.uniform(-np.pi, np.pi, (4000, 7))
    starts[:, joint - 1] = angle
    q, solved = erroneous_from(panda, goal, joint - 1, angle, starts)
    found = unique_on_torus(q[solved], tol=1e-7)
    known = unique_on_torus(erroneous, tol=1e-7)
    # Singular rest points are left out of rest_configurations: compare the regular ones.
    ratio = ft.model.inverse.gram_inverse(panda.jacob(found), None)[1]
    found = found[ratio >= ft.model.field.SINGULAR_RCOND]
    assert len(unique_on_torus(np.vstack([known, found]), tol=1e-7)) == len(known)


@pytest.mark.parametrize(("joint", "angle"), [(4, -1.5), (1, 0.3), (6, 1.0)])
def test_the_compiled_spatial_newton_finds_the_numpy_newtons_rest_points(panda, goal, joint, angle):
    # The same iteration row by row (fttools.engine.spatial_newton): the same rest points
    # from the same starts, and a row that converges in both ends at the same point to
    # round-off (a start that wanders may take another way: 0.1 % of them here).
    i = joint - 1
    starts = slice_starts(panda, i, angle)
    qn, okn = erroneous_from(panda, goal, i, angle, starts, engine="numpy")
    qc, okc = erroneous_from(panda, goal, i, angle, starts, engine="compiled")
    a, b = unique_on_torus(qn[okn], tol=1e-7), unique_on_torus(qc[okc], tol=1e-7)
    assert len(a) == len(b) == len(unique_on_torus(np.vstack([a, b]), tol=1e-7))
    both = okn & okc
    gap = np.max(np.abs(np.angle(np.exp(1j * (qn[both] - qc[both])))), axis=-1)
    assert np.mean(gap <= 1e-9) >= 0.99
    assert abs(int(okn.sum()) - int(okc.sum())) <= 0.01 * len(starts)
