"""Numeric §IV-A for the class (issue 28): rest configurations, the pose task's error and scale.

* The planar 3R arm: ``method="numeric"`` (Newton on Theorem 1's square system
  from a covering) finds the closed form's rest points, within 1e-10 rad.
* The 4R pose arm: every point it returns is at rest (the failed field vanishes),
  and every rest point that scipy's root finder reaches on the field itself, from
  random starts, is among them (the field, not Theorem 1: an independent route).
* The orientation scale changes no joint rate while ``J`` has full rank (the
  minimum-norm solution of ``S J q̇ = S e`` is that of ``J q̇ = e``); it changes the
  speed cap's measure of the error. The field's analytic Jacobian stays right.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import root

import fttools as ft
from fttools import PlanarArm
from fttools.model.field import SINGULAR_RCOND, VelocityField, field_jacobian, locked_mask
from fttools.model.inverse import gram_inverse
from fttools.model.law import ControlLaw
from fttools.theory.stability import stationary_points
from fttools.theory.stationary import rest_configurations
from fttools.util.circle import wrap

#: Closed-form and numeric rest points agree to this (radians), the issue's 1e-10: both
#: solve the conditions to round-off (trigonometric roots; Newton on the square system).
REST_TOL = 1e-10

POSE = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
POSE_XD = np.array([1.2, 0.9, 0.5])


def _cases(count, seed):
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        arm = PlanarArm(rng.uniform(0.3, 1.5, size=3))
        r = rng.uniform(arm.inner_radius, arm.reach)
        if np.min(np.abs(arm.critical_radii() - r)) < 1e-2 * arm.reach:
            continue
        a = rng.uniform(-np.pi, np.pi)
        joint = int(rng.integers(1, 4))
        cases.append((arm, r * np.array([np.cos(a), np.sin(a)]), joint, rng.uniform(-np.pi, np.pi)))
    return cases


@pytest.mark.parametrize("case", range(30))
def test_numeric_rest_points_of_3r_arms_are_the_closed_form(case):
    arm, xd, joint, angle = _cases(30, 2812)[case]
    closed = rest_configurations(arm, xd, joint, angle)
    numeric = rest_configurations(arm, xd, joint, angle, method="numeric")
    assert [p.at_target for p in numeric] == [p.at_target for p in closed]
    for a, b in zip(numeric, closed, strict=True):
        assert np.max(np.abs(wrap(a.q - b.q))) < REST_TOL, (a.q, b.q)


def _field_roots(arm, xd, joint, angle, starts):
    """Rest points of the failed field found by scipy's ``root`` on the field itself."""
    i = joint - 1
    free = [k for k in range(arm.n) if k != i]
    field = VelocityField(arm)
    locked = locked_mask(joint, arm.n)

    def h(z):
        q = np.empty(arm.n)
        q[i], q[free] = angle, z
        return field.gain_free(q, xd, locked)[0][free]

    out = []
    for z0 in starts:
        sol = root(h, z0, method="hybr", tol=1e-14)
        q = np.empty(arm.n)
        q[i], q[free] = angle, sol.x
        if not (sol.success and np.max(np.abs(h(sol.x))) < 1e-12):
            continue
        if gram_inverse(arm.jacob(q), None)[1] < 10 * SINGULAR_RCOND:
            continue
        out.append(wrap(q))
    return np.array(out).reshape(-1, arm.n)


@pytest.mark.parametrize(("joint", "angle"), [(1, 0.4), (2, 0.7), (3, -2.0), (4, 2.5)])
def test_pose_rest_points_are_at_rest_and_every_root_of_the_field_is_among_them(joint, angle, rng):
    points = rest_configurations(POSE, POSE_XD, joint, angle)
    field = VelocityField(POSE)
    locked = locked_mask(joint, POSE.n)
    ours = np.array([p.q for p in points]).reshape(-1, POSE.n)
    for p in points:
        assert np.max(np.abs(field.gain_free(p.q, POSE_XD, locked)[0])) < 1e-12
        assert p.at_target == (POSE.task_distance(POSE_XD, p.q) < 1e-9)
    roots = _field_roots(POSE, POSE_XD, joint, angle, rng.uniform(-np.pi, np.pi, (200, 3)))
    assert len(roots) > 0
    for q in roots:
        assert len(ours) and np.min(np.linalg.norm(wrap(ours - q), axis=-1)) < 1e-8, q


def test_pose_stationary_points_are_classified():
    points = stationary_points(POSE, POSE_XD, 2, 0.7)
    assert [p.at_target for p in points] == [True, True, False, False]
    # Post-failure solutions attract along the free joints (eigenvalues −1, −1 and the slow one).
    assert [p.stability for p in points[:2]] == ["sink", "sink"]
    assert all(p.linearization.eigenvalues.shape == (3,) for p in points)


# --------------------------------------------------------------------------- the pose task's error
def test_the_orientation_error_is_wrapped():
    q = np.array([0.1, 0.2, 0.3, 0.4])
    turned = q + np.array([0.0, 0.0, 2 * np.pi, 0.0])
    assert np.allclose(POSE.task_error(POSE_XD, q), POSE.task_error(POSE_XD, turned), atol=1e-12)
    assert np.allclose(
        POSE.task_error(POSE_XD + np.array([0, 0, 2 * np.pi]), q), POSE.task_error(POSE_XD, q)
    )
    assert -np.pi < POSE.task_error([0.0, 0.0, 3.0], [0.0, 0.0, 0.0, -3.0])[2] <= np.pi


@settings(max_examples=30, deadline=None)
@given(
    q=st.lists(st.floats(-np.pi, np.pi), min_size=4, max_size=4),
    scale=st.floats(0.05, 20.0),
    joint=st.integers(1, 4),
)
def test_the_orientation_scale_changes_no_joint_rate(q, scale, joint):
    # Against the controller that inverts the scaled task itself, (S J)⁺ S e by numpy's
    # pinv: fttools' field never applies S, so comparing two of its fields would prove
    # nothing. Away from singularities (σ ratio ≥ 1e-3) the two inverses agree to
    # eps × condition ≲ 1e-12 relative; the bound leaves two orders of margin.
    q = np.array(q)
    arm = PlanarArm(POSE.links, task="pose", orientation_scale=scale)
    field = VelocityField(arm)
    locked = locked_mask(joint, 4)
    if field.singular(q)[0] < 1e-3:
        return
    S = np.diag(arm.task_scale)
    expected = np.linalg.pinv(S @ arm.jacob(q)) @ (S @ arm.task_error(POSE_XD, q))
    expected[joint - 1] = 0.0
    got = field(q, POSE_XD, locked)
    assert np.allclose(got, expected, rtol=0, atol=1e-10 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("scale", [0.2, 1.0, 5.0])
def test_the_field_jacobian_with_a_cap_and_a_scale_matches_central_differences(scale):
    arm = PlanarArm(POSE.links, task="pose", orientation_scale=scale)
    law = ControlLaw(gain=2.0, max_speed=0.3)
    field = VelocityField(arm, law)
    q = np.array([0.3, 0.7, 1.1, -0.4])
    locked = locked_mask(2, 4)
    analytic = field_jacobian(arm, q, POSE_XD, 2, law=law)
    h = 1e-6
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        fd = (field(q + e, POSE_XD, locked) - field(q - e, POSE_XD, locked)) / (2 * h)
        assert np.allclose(analytic[:, k], fd, atol=1e-7)
    # The cap measures ‖S e‖: a different scale caps a different speed.
    speed = np.linalg.norm(arm.task_scale * arm.task_error(POSE_XD, q))
    assert np.isclose(arm.task_distance(POSE_XD, q), speed)


def test_the_arm_keeps_its_scale():
    arm = PlanarArm([1, 1, 1, 1], task="pose", orientation_scale=0.5)
    assert arm.orientation_scale == 0.5 and arm.task_scale.tolist() == [1.0, 1.0, 0.5]
    assert PlanarArm.from_dict(arm.to_dict()) == arm
    assert arm != PlanarArm([1, 1, 1, 1], task="pose")
    assert "orientation_scale=0.5" in repr(arm)
    for bad in (0.0, -1.0, np.inf, np.nan, "x", None):
        with pytest.raises(ValueError, match="orientation_scale must be a positive finite"):
            PlanarArm([1, 1, 1, 1], task="pose", orientation_scale=bad)
    with pytest.raises(ValueError, match="pose task only"):
        PlanarArm([1, 1, 1], orientation_scale=2.0)


def test_a_healthy_pose_path_turns_the_short_way():
    # From φ = 0 to φ_d = 2π − 0.3: the straight task-space line turns by −0.3, not 2π − 0.3.
    q0 = np.array([0.3, 1.4, -0.9, -0.8])
    x0 = POSE.fkine(q0)
    xd = np.array([x0[0] + 0.1, x0[1] - 0.1, 2 * np.pi - 0.3])
    path = ft.healthy_motion(POSE, q0, xd, n_points=11)
    turn = path.x[-1, 2] - path.x[0, 2]
    assert abs(turn - (-0.3)) < 1e-6
    assert np.allclose(POSE.task_error(xd, path.q[-1]), 0.0, atol=1e-6)
    result = ft.simulate_motion(
        POSE, q0 + np.array([0.0, 0.0, 0.0, 2 * np.pi]), xd - [0, 0, 2 * np.pi], failed=[]
    )
    # A whole turn of joint 4 is no error: the motion's distance is wrapped as its field is.
    assert float(result.distance) < 1e-6


#: The compiled Newton against the numpy one from starts near solutions (the continuation's
#: use): the same iteration row by row, so the same rows converge and land within round-off
#: of each other (determinants and solves in another order; 1e-12 rad is some 5 000 ulps
#: of π). From a covering's far starts, which wander for dozens of clipped steps, round-off
#: grows along the way: there the two find the same set of rest points, not row for row.
TWIN_TOL = 1e-12


@pytest.mark.parametrize("case", ["3R", "pose"])
def test_the_compiled_newton_is_the_numpy_newton(case):
    from fttools.theory.rest_numeric import erroneous_from, slice_starts
    from fttools.util.circle import unique_on_torus

    rng = np.random.default_rng(11)
    if case == "pose":
        cases = [(POSE, POSE_XD)]
    else:
        cases = [(arm, xd) for arm, xd, _, _ in _cases(3, 77)]
    for arm, xd in cases:
        for i in range(arm.n):
            found_a = []
            while not len(found_a):  # a slice with erroneous rest points (most have some)
                theta = rng.uniform(-np.pi, np.pi)
                starts = slice_starts(arm, i, theta, 8)
                a, ok_a = erroneous_from(arm, xd, i, theta, starts, engine="numpy")
                b, ok_b = erroneous_from(arm, xd, i, theta, starts, engine="compiled")
                found_a = unique_on_torus(wrap(a[ok_a]), tol=1e-7)
                found_b = unique_on_torus(wrap(b[ok_b]), tol=1e-7)
                assert len(found_a) == len(found_b)
            for point in found_a:
                assert np.min(np.max(np.abs(wrap(found_b - point)), axis=-1)) < TWIN_TOL
            # Continuation: the points moved a little and the lock angle with them.
            near = found_a + rng.normal(scale=1e-3, size=found_a.shape)
            step = theta + 1e-3
            a, ok_a = erroneous_from(arm, xd, i, step, near, engine="numpy")
            b, ok_b = erroneous_from(arm, xd, i, step, near, engine="compiled")
            np.testing.assert_array_equal(ok_a, ok_b)
            assert np.max(np.abs(wrap(a - b))) < TWIN_TOL
    with pytest.raises(ValueError, match="engine"):
        erroneous_from(POSE, POSE_XD, 0, 0.0, POSE_XD[None].repeat(4, 1)[:, :4], engine="fast")
