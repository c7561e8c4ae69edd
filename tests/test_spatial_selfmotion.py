"""Self-motion manifolds and boxes of spatial arms by the numeric tracer (issue 29, §III in 3-D)."""

from __future__ import annotations

import numpy as np
import pytest

from fttools import PlanarArm
from fttools.model.robots import from_dh, robot
from fttools.theory.boxes import bounding_boxes
from fttools.theory.manifolds import self_motion_manifolds
from fttools.theory.tracing import sampled_seeds, torus_distance

#: A Panda pose away from singularities (the tool's pose at this configuration).
PANDA_Q = np.array([0.3, -0.5, 0.2, -2.0, 0.3, 1.9, 0.6])
#: The tracer's step (radians); a point of a traced curve lies within half a step of a
#: vertex, so an inverse-kinematics solution on a traced component is within one step.
STEP = 0.01


@pytest.fixture(scope="module")
def panda():
    return robot("panda")


@pytest.fixture(scope="module")
def panda_motion(panda):
    return self_motion_manifolds(panda, panda.fkine(PANDA_Q))


def test_every_manifold_point_satisfies_the_pose(panda, panda_motion):
    x = panda.fkine(PANDA_Q)
    assert len(panda_motion) >= 2
    for manifold in panda_motion:
        for q in (manifold.q, manifold.trace):
            assert np.max(np.abs(panda.task_error(x, q))) <= 1e-10
        # Closed: the last vertex comes back to the first, shifted by the windings.
        closing = manifold.trace[0] + 2 * np.pi * manifold.winding
        assert np.linalg.norm(manifold.trace[-1] - closing) <= 1.01 * STEP
    # The configuration the pose came from is on one of them.
    assert min(np.min(torus_distance(m.trace, PANDA_Q)) for m in panda_motion) <= STEP


def test_random_start_inverse_kinematics_solutions_all_lie_on_traced_components(
    panda, panda_motion
):
    # Other starts than the tracer's seeds (another generator, 3000 of them).
    x = panda.fkine(PANDA_Q)
    solutions = sampled_seeds(panda, x, count=3000, rng=np.random.default_rng(2029))
    assert len(solutions) > 2000
    nearest = np.full(len(solutions), np.inf)
    for manifold in panda_motion:
        for chunk in range(0, len(solutions), 500):
            rows = solutions[chunk : chunk + 500]
            d = np.min(torus_distance(rows[:, None, :], manifold.trace[None]), axis=-1)
            nearest[chunk : chunk + 500] = np.minimum(nearest[chunk : chunk + 500], d)
    assert nearest.max() <= STEP, nearest.max()


def test_the_panda_boxes_hold_their_manifolds_and_extrema_solve_eqs_8_9(panda, panda_motion):
    x = panda.fkine(PANDA_Q)
    boxes = bounding_boxes(panda, x, motion=panda_motion)
    assert len(boxes) == len(panda_motion)
    for box in boxes:
        assert np.all(box.contains(box.manifold.q, tol=1e-9))
        for i, extrema in enumerate(box.extrema):
            if len(extrema):
                n_i = panda.null_vector(extrema, normalize=False)[:, i]
                assert np.max(np.abs(n_i)) <= 1e-11
                assert np.max(np.abs(panda.task_error(x, extrema))) <= 1e-10


#: A spatial 4R positioner: a base turning about the vertical, and a planar 3R arm in the
#: vertical plane it turns (standard DH, α₁ = 90°). Its manifolds of a point are the planar
#: arm's, of (r, z) with q₁ = atan2(y, x) and of (−r, z) with q₁ turned by π.
LINKS_3R = [1.0, 0.8, 0.5]


def _spatial_4r():
    return from_dh(a=[0.0, *LINKS_3R], d=[0.0] * 4, alpha=[np.pi / 2, 0, 0, 0], task="position")


def test_a_spatial_positioner_has_the_planar_arms_manifolds_and_boxes():
    arm = _spatial_4r()
    planar = PlanarArm(LINKS_3R)
    p = np.array([0.9, 0.6, 0.7])
    r, phi = np.hypot(p[0], p[1]), np.arctan2(p[1], p[0])
    motion = self_motion_manifolds(arm, p)
    boxes = bounding_boxes(arm, p, motion=motion)
    expected = []
    for u, turn in ((r, phi), (-r, phi + np.pi)):
        for box in bounding_boxes(planar, [u, p[2]]):
            expected.append((np.angle(np.exp(1j * turn)), box))
    assert len(boxes) == len(expected)
    for box in boxes:
        q1 = box.manifold.q[:, 0]
        assert np.ptp(q1) < 1e-9  # joint 1 is constant on each curve
        match = [b for turn, b in expected if abs(np.angle(np.exp(1j * (q1[0] - turn)))) < 1e-9]
        assert match, q1[0]
        ours = [box.interval(j + 2) for j in range(3)]
        theirs = [[b.interval(j + 1) for j in range(3)] for b in match]
        assert any(all(_same_arcs(a, c) for a, c in zip(ours, t, strict=True)) for t in theirs), (
            ours,
            theirs,
        )


def _same_arcs(a, b, tol=1e-7):
    """Two angle sets with the same arcs, end for end within ``tol`` (radians)."""
    x, y = np.array(a.intervals), np.array(b.intervals)
    return x.shape == y.shape and np.allclose(x, y, rtol=0, atol=tol)
