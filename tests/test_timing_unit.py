"""Fast unit tests of the predicted time to converge (`fttools.theory.timing`), by hand.

The slow statistical checks against simulations are in ``tests/test_timing.py``; these
check the closed forms on a few configurations against formulas worked out here (and
run in ``make mutation``'s selection).

The slowest rate, by hand. With one joint ``i`` of the 3R arm locked at a solution
``q*`` of ``f(q) = x_d``, the error moves by ``ė = −K (I − J_L G_L) e`` (eqs. 3, 5–7);
``J_L G_L`` has rank one, so its eigenvalues are 0 and ``G_L J_L = (G J)_ii``. ``G J``
is the ``W``-orthogonal projector onto the row space of ``J``, so ``1 − (G J)_ii`` is
the ``i``-th diagonal entry of the projector onto the null vector ``n`` of ``J``:
``w_i n_i² / Σ_j w_j n_j²`` for ``W = diag(w)``. The eigenvalues are ``−K`` and
``−K w_i n_i² / Σ_j w_j n_j²``, the second the slowest.
"""

from __future__ import annotations

import numpy as np
import pytest

from fttools import ControlLaw, PlanarArm
from fttools.theory.timing import post_failure_solutions, predicted_time_to_converge

EQUAL = PlanarArm([1.0, 1.0, 1.0])
TAPERED = PlanarArm([1.0, 0.7, 0.4])
XD = np.array([0.735, 0.735])
# Three lock configurations of the tapered arm whose failed arm reaches XD with any of
# the three joints locked (checked in the test by `ok`).
Q_LOCKS = np.array([[-0.1, 2.3, 2.6], [1.8, -1.6, -2.7], [0.4, -1.4, -1.5]])


def _null_vector(J):
    """The unit null vector of a 2 × 3 Jacobian: the cross product of its rows."""
    n = np.cross(J[..., 0, :], J[..., 1, :])
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _rate(arm, q_star, joint, weight=(1.0, 1.0, 1.0), gain=1.0):
    """``K w_i n_i² / Σ_j w_j n_j²`` (the module notes), per solution."""
    n = _null_vector(arm.jacob(q_star))
    w = np.asarray(weight)
    return gain * w[joint] * n[..., joint] ** 2 / np.sum(w * n**2, axis=-1)


def test_joint_one_locked_at_zero_has_the_two_hand_solutions():
    # Links 2 and 3 reach (1, 1) from the end of link 1 at (1, 0): a two-link arm of unit
    # links at distance 1, cos q3 = (1 - 2)/2, q3 = ±120°, q2 = 90° ∓ 60°.
    sols, ok = post_failure_solutions(EQUAL, [0.0, 2.0, -1.0], [1.0, 1.0], failed=1)
    assert ok.tolist() == [True, True]
    got = sorted(np.round(np.degrees(sols), 9).tolist())
    assert got == [[0.0, 30.0, 120.0], [0.0, 150.0, -120.0]]


@pytest.mark.parametrize("joint", [1, 2, 3])
def test_solutions_reach_xd_keep_the_locked_angle_and_differ(joint):
    sols, ok = post_failure_solutions(TAPERED, Q_LOCKS, XD, failed=joint)
    assert ok.all()
    # Closed forms: on x_d to round-off (1e-12 of a reach of 2.1).
    np.testing.assert_allclose(TAPERED.fkine(sols), np.broadcast_to(XD, (3, 2, 2)), atol=1e-12)
    np.testing.assert_array_equal(
        sols[..., joint - 1], Q_LOCKS[:, None, joint - 1] + 0 * sols[..., 0]
    )
    # The two solutions are the two elbows of the two-link arm: different configurations.
    assert np.all(np.linalg.norm(sols[:, 0] - sols[:, 1], axis=-1) > 1e-3)


def test_rows_lock_different_joints_and_batches_keep_their_shape():
    locked = np.eye(3, dtype=bool)  # row r locks joint r + 1
    sols, ok = post_failure_solutions(TAPERED, Q_LOCKS, XD, failed=locked)
    for r in range(3):
        alone, ok_alone = post_failure_solutions(TAPERED, Q_LOCKS[r], XD, failed=r + 1)
        np.testing.assert_array_equal(sols[r], alone)
        np.testing.assert_array_equal(ok[r], ok_alone)
    sols2, ok2 = post_failure_solutions(TAPERED, Q_LOCKS.reshape(3, 1, 3), XD, failed=2)
    assert sols2.shape == (3, 1, 2, 3) and ok2.shape == (3, 1, 2)


@pytest.mark.parametrize("joint", [1, 2, 3])
def test_no_solution_where_the_failed_arm_cannot_reach(joint):
    # Joint 1 locked at 0: links 2 and 3 (1.1 together) start at (1, 0) and cannot reach
    # (-1.5, 0), 2.5 away. Joint 2 locked at 0: links 1 and 2 welded into 1.7, with link 3
    # the annulus 1.3 … 2.1 misses (0.2, 0). Joint 3 locked at 0: links 2 and 3 welded
    # into 1.1, with link 1 the annulus 0.1 … 2.1 misses (0.05, 0).
    xd = {1: [-1.5, 0.0], 2: [0.2, 0.0], 3: [0.05, 0.0]}[joint]
    _, ok = post_failure_solutions(TAPERED, [0.0, 0.0, 0.0], xd, failed=joint)
    assert ok.tolist() == [False, False]
    low, high = predicted_time_to_converge(TAPERED, [0.0, 0.0, 0.0], xd, failed=joint)
    assert np.isnan(low) and np.isnan(high)


@pytest.mark.parametrize("joint, q", [(2, [0.3, np.pi, 0.2]), (3, [0.3, 0.2, np.pi])])
def test_a_welded_link_of_length_zero_has_no_solution(joint, q):
    # Equal links folded back: the welded link has length 0 (cos π = −1 exactly), the
    # two-link arm is ill-posed, and x_d = (cos 0.7, sin 0.7) at distance l1 = 1 would
    # otherwise pass the two-link test.
    xd = [np.cos(0.7), np.sin(0.7)]
    _, ok = post_failure_solutions(EQUAL, q, xd, failed=joint)
    assert ok.tolist() == [False, False]


@pytest.mark.parametrize("failed", [[], [1, 2]])
def test_exactly_one_locked_joint(failed):
    with pytest.raises(
        ValueError, match=r"^post_failure_solutions needs exactly one locked joint per row$"
    ):
        post_failure_solutions(TAPERED, Q_LOCKS[0], XD, failed=failed)


def test_other_arms_are_refused():
    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])
    refused = "^the closed-form post-failure solutions: implemented for the planar 3R"
    with pytest.raises(ValueError, match=refused):
        post_failure_solutions(arm, np.zeros(4), [1.0, 1.0], failed=1)
    with pytest.raises(ValueError, match=refused):
        predicted_time_to_converge(arm, np.zeros(4), [1.0, 1.0], failed=1)


def test_a_configuration_has_three_angles():
    with pytest.raises(ValueError, match=r"^q must have shape \(3,\)"):
        post_failure_solutions(TAPERED, [0.0, 0.0], XD, failed=1)
    with pytest.raises(ValueError, match=r"^q must have shape \(3,\)"):
        predicted_time_to_converge(TAPERED, [0.0, 0.0], XD, failed=1)


@pytest.mark.parametrize("joint", [1, 2, 3])
def test_the_predicted_times_are_the_hand_formula(joint):
    sols, _ = post_failure_solutions(TAPERED, Q_LOCKS, XD, failed=joint)
    error = np.linalg.norm(XD - TAPERED.fkine(Q_LOCKS), axis=-1)
    tol = 1e-8 * TAPERED.reach  # the default: the simulation's "at x_d"
    times = np.log(error / tol)[:, None] / _rate(TAPERED, sols, joint - 1)
    low, high = predicted_time_to_converge(TAPERED, Q_LOCKS, XD, failed=joint)
    # The eigenvalues are computed numerically: agree to 1e-9 relative.
    np.testing.assert_allclose(low, times.min(axis=-1), rtol=1e-9)
    np.testing.assert_allclose(high, times.max(axis=-1), rtol=1e-9)
    assert np.all(times.max(axis=-1) > times.min(axis=-1) * (1 + 1e-6))  # two distinct times


def test_gain_weight_and_tolerance_enter_the_hand_formula():
    law = ControlLaw(gain=2.5, weight=[1.0, 2.0, 3.0])
    joint = 2
    sols, _ = post_failure_solutions(TAPERED, Q_LOCKS, XD, failed=joint)
    error = np.linalg.norm(XD - TAPERED.fkine(Q_LOCKS), axis=-1)
    rate = _rate(TAPERED, sols, joint - 1, weight=[1.0, 2.0, 3.0], gain=2.5)
    times = np.log(error / 1e-5)[:, None] / rate
    low, high = predicted_time_to_converge(TAPERED, Q_LOCKS, XD, joint, law=law, tol=1e-5)
    np.testing.assert_allclose(low, times.min(axis=-1), rtol=1e-9)  # eigenvalues: numerical
    np.testing.assert_allclose(high, times.max(axis=-1), rtol=1e-9)


def test_a_speed_cap_adds_the_capped_stretch():
    # Capped while ‖e‖ > v/K = 0.15: the error shrinks at v ρ, ρ = rate/K (the module
    # notes), then exponentially from 0.15; uncapped rows as without the cap.
    law = ControlLaw(gain=2.0, max_speed=0.3)
    joint, tol = 3, 1e-6
    q = np.vstack([Q_LOCKS, XD_NEAR_Q])
    sols, ok = post_failure_solutions(TAPERED, q, XD, failed=joint)
    assert ok.all()
    error = np.linalg.norm(XD - TAPERED.fkine(q), axis=-1)[:, None]
    assert np.all(error[:3] > 0.15) and error[3] < 0.15
    rate = _rate(TAPERED, sols, joint - 1, gain=2.0)
    knee = 0.15
    times = np.where(
        error > knee,
        (error - knee) / (0.3 * rate / 2.0) + np.log(knee / tol) / rate,
        np.log(error / tol) / rate,
    )
    low, high = predicted_time_to_converge(TAPERED, q, XD, joint, law=law, tol=tol)
    np.testing.assert_allclose(low, times.min(axis=-1), rtol=1e-9)  # eigenvalues: numerical
    np.testing.assert_allclose(high, times.max(axis=-1), rtol=1e-9)


#: A lock configuration 0.05 from XD (inside the cap's knee of 0.15): a solution of XD
#: with joint 3 at 0.5, turned about the base by 2 arcsin(0.05 / (2 ‖XD‖)).
XD_NEAR_Q = np.array([-0.26863872, 1.90993336, 0.5])


def test_an_arm_already_within_tol_needs_no_time():
    q = np.array([0.2, 1.0, 0.5])
    xd = TAPERED.fkine(q) + np.array([3e-9, 0.0])
    for law in (None, ControlLaw(max_speed=0.5)):
        low, high = predicted_time_to_converge(TAPERED, q, xd, 2, law=law, tol=1e-8)
        assert low == 0.0 and high == 0.0


def test_singular_solutions_do_not_attract():
    # rcond near 1 leaves every solution singular by the rule: no attracting solution.
    low, high = predicted_time_to_converge(TAPERED, Q_LOCKS, XD, 1, rcond=0.99)
    assert np.all(np.isnan(low)) and np.all(np.isnan(high))


def test_bad_tolerance():
    with pytest.raises(ValueError, match=r"^tol must be a positive number, got 0\.0$"):
        predicted_time_to_converge(TAPERED, Q_LOCKS, XD, 1, tol=0.0)
