"""Control law, locked joints and batched integration (paper eqs. 3, 5–7)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fttools import (
    ControlLaw,
    JointNumberError,
    Outcome,
    PlanarArm,
    SingularConfigurationError,
    UnreachableTargetError,
    actual_joint_velocity,
    actual_task_velocity,
    commanded_joint_velocity,
    commanded_task_velocity,
    healthy_motion,
    paper,
    pinv,
    simulate_motion,
)
from fttools.model.field import locked_mask

# Start configurations used throughout (degrees); none meets a singularity on its way to x_d.
STARTS_DEG = np.array([[0.0, 90.0, 45.0], [-60.0, 120.0, 30.0], [120.0, -90.0, -60.0]])

#: Gains and speed limits for the invariance checks: slow, unit, fast, and capped.
LAWS = [
    ControlLaw(gain=0.5),
    ControlLaw(gain=1.0),
    ControlLaw(gain=4.0),
    ControlLaw(gain=3.0, max_speed=0.25),
]


@pytest.fixture
def starts():
    return np.radians(STARTS_DEG)


def reference_time_domain(arm, q0, xd, law, locked, t_eval, t_end):
    """scipy's RK45 at tight tolerances on the time-domain law q̇ = P G ẋ_c."""

    def f(_, q):
        qdot = pinv(arm.jacob(q)) @ law.task_velocity(arm.fkine(q), xd)
        return np.where(locked, 0.0, qdot)

    return solve_ivp(f, (0.0, t_end), q0, t_eval=t_eval, rtol=1e-12, atol=1e-12, method="DOP853")


class TestControlLaw:
    def test_eq6_without_cap(self):
        np.testing.assert_allclose(
            commanded_task_velocity([1.0, 0.0], [1.5, 1.5], law=ControlLaw(gain=2.0)), [1.0, 3.0]
        )

    def test_cap_limits_speed_not_direction(self):
        law = ControlLaw(gain=10.0, max_speed=0.5)
        v = law.task_velocity(np.zeros(2), np.array([3.0, 4.0]))
        assert np.linalg.norm(v) == pytest.approx(0.5, rel=1e-15)
        np.testing.assert_allclose(v / np.linalg.norm(v), [0.6, 0.8], rtol=1e-15)
        # Below the cap the law is the plain gain.
        np.testing.assert_allclose(
            law.task_velocity(np.zeros(2), np.array([0.03, 0.04])), [0.3, 0.4]
        )

    def test_speed_factor_is_finite_at_target(self):
        law = ControlLaw(gain=2.0, max_speed=1.0)
        assert law.speed_factor(0.0) == 2.0

    @pytest.mark.parametrize("gain", [0.0, -1.0, np.nan, np.inf, "fast"])
    def test_bad_gain(self, gain):
        with pytest.raises(ValueError, match="gain"):
            ControlLaw(gain=gain)

    def test_bad_speed_limit(self):
        with pytest.raises(ValueError, match="max_speed"):
            ControlLaw(max_speed=0.0)

    def test_bad_weight(self):
        with pytest.raises(ValueError, match="positive definite"):
            ControlLaw(weight=np.diag([1.0, -2.0, 1.0]))

    def test_weight_size_must_match_arm(self, unit_arm):
        with pytest.raises(ValueError, match=r"\(3, 3\)"):
            commanded_joint_velocity(
                unit_arm, [0.1, 0.2, 0.3], paper.XD, law=ControlLaw(weight=np.eye(4))
            )


class TestVelocities:
    def test_commanded_joint_rates_realise_commanded_task_velocity(self, unit_arm, starts):
        law = ControlLaw(gain=2.0, weight=[1.0, 2.0, 3.0])
        qdot = commanded_joint_velocity(unit_arm, starts, paper.XD, law=law)
        xdot = law.task_velocity(unit_arm.fkine(starts), paper.XD)
        np.testing.assert_allclose(
            (unit_arm.jacob(starts) @ qdot[..., None])[..., 0], xdot, atol=1e-12
        )

    @pytest.mark.parametrize("joint", [1, 2, 3])
    def test_eq3_and_eq7(self, unit_arm, starts, joint):
        qc = commanded_joint_velocity(unit_arm, starts, paper.XD)
        qa = actual_joint_velocity(unit_arm, starts, paper.XD, failed=joint)
        np.testing.assert_array_equal(qa[:, joint - 1], 0.0)
        keep = [k for k in range(3) if k != joint - 1]
        np.testing.assert_array_equal(qa[:, keep], qc[:, keep])
        xa = actual_task_velocity(unit_arm, starts, paper.XD, failed=joint)
        iJ = unit_arm.failed_jacob(starts, joint)
        np.testing.assert_allclose(xa, (iJ @ qc[..., None])[..., 0], atol=1e-13)

    def test_several_locked_joints(self, unit_arm, starts):
        qa = actual_joint_velocity(unit_arm, starts, paper.XD, failed=[1, 3])
        np.testing.assert_array_equal(qa[:, [0, 2]], 0.0)

    def test_singular_configuration_raises(self, unit_arm):
        with pytest.raises(SingularConfigurationError):
            commanded_joint_velocity(unit_arm, [0.2, 0.0, 0.0], [1.0, 1.0])

    def test_locked_mask_forms(self):
        np.testing.assert_array_equal(locked_mask((), 3), [False, False, False])
        mask = np.array([[True, False, False], [False, False, True]])
        np.testing.assert_array_equal(locked_mask(mask, 3, (2,)), mask)
        with pytest.raises(ValueError, match=r"shape \(\.\.\., 3\)"):
            locked_mask(np.array([True, False]), 3)
        with pytest.raises(ValueError, match="batch shape"):
            locked_mask(mask, 3, (4,))
        with pytest.raises(JointNumberError):
            locked_mask(0, 3)


class TestHealthyMotion:
    def test_follows_the_straight_line(self, unit_arm, starts):
        traj = healthy_motion(unit_arm, starts, paper.XD, n_points=41)
        x0 = unit_arm.fkine(starts)
        line = x0[:, None, :] + traj.s[None, :, None] * (paper.XD - x0)[:, None, :]
        np.testing.assert_allclose(traj.x, line, rtol=0, atol=1e-12)
        assert not traj.singular.any()

    def test_accuracy_against_tight_solve_ivp(self, unit_arm, starts):
        # At HEALTHY_RTOL (1e-10) the paths from these starts are within 2.5e-12 rad of
        # the reference (itself at rtol 1e-12); 1e-10 leaves room. The sweep-wide error
        # bound, over random start configurations, is tested in tests/test_compiled.py.
        traj = healthy_motion(unit_arm, starts, paper.XD, n_points=101)
        for q0, q_path in zip(starts, traj.q, strict=True):
            d = paper.XD - unit_arm.fkine(q0)
            ref = solve_ivp(
                lambda _, q, d=d: pinv(unit_arm.jacob(q)) @ d,
                (0.0, 1.0),
                q0,
                t_eval=traj.s,
                rtol=1e-12,
                atol=1e-12,
                method="DOP853",
            )
            np.testing.assert_allclose(q_path, ref.y.T, rtol=0, atol=1e-10)

    @pytest.mark.parametrize("law", LAWS, ids=["K=0.5", "K=1", "K=4", "K=3,vmax=0.25"])
    def test_gain_and_speed_limit_only_rescale_time(self, unit_arm, starts, law):
        # The time-domain law (eq. 6) integrated by scipy passes through the same
        # configurations as the gain-free path, at the times HealthyMotion.time predicts.
        traj = healthy_motion(unit_arm, starts, paper.XD, n_points=21)
        t = traj.time(law)
        for i, q0 in enumerate(starts):
            ts = t[i, :-1]
            ref = reference_time_domain(unit_arm, q0, paper.XD, law, np.zeros(3, bool), ts, ts[-1])
            # Measured 7.2e-11 (the two integrations' errors, rtol 1e-9 and 1e-12); 10× allowed.
            np.testing.assert_allclose(ref.y.T, traj.q[i, :-1], rtol=0, atol=1e-9)

    def test_time_mapping(self, unit_arm, starts):
        traj = healthy_motion(unit_arm, starts[0], paper.XD, n_points=5)
        np.testing.assert_allclose(
            traj.time(ControlLaw(gain=2.0))[:-1], -np.log1p(-traj.s[:-1]) / 2.0
        )
        assert np.isinf(traj.time()[-1])

    def test_weighted_inverse_changes_path_not_line(self, unit_arm, starts):
        plain = healthy_motion(unit_arm, starts, paper.XD, n_points=21)
        weighted = healthy_motion(
            unit_arm, starts, paper.XD, n_points=21, law=ControlLaw(weight=[1.0, 5.0, 5.0])
        )
        np.testing.assert_allclose(weighted.x, plain.x, atol=1e-12)
        assert np.max(np.abs(weighted.q - plain.q)) > 0.03

    def test_batch_and_broadcast(self, unit_arm, rng):
        q0 = rng.uniform(-1, 1, (2, 3, 3))
        xd = np.array([[1.5, 1.5], [1.0, -1.0], [0.5, 0.2]])
        traj = healthy_motion(unit_arm, q0, xd, n_points=6)
        assert traj.q.shape == (2, 3, 6, 3)
        single = healthy_motion(unit_arm, q0[1, 2], xd[2], n_points=6)
        np.testing.assert_allclose(traj.q[1, 2], single.q, atol=1e-14)

    def test_singular_start_is_reported_not_nan(self, unit_arm):
        traj = healthy_motion(unit_arm, [[0.3, 0.0, 0.0], [0.3, 0.5, 0.5]], [1.0, 1.0], n_points=5)
        assert traj.singular.tolist() == [True, False]
        assert traj.singular_index[0] == 0
        assert np.all(np.isfinite(traj.q))

    @pytest.mark.parametrize("xd", [[3.0, 0.5], [0.0, 3.0]])
    def test_unreachable_target(self, unit_arm, xd):
        with pytest.raises(UnreachableTargetError, match="out of reach"):
            healthy_motion(unit_arm, [0.1, 0.2, 0.3], xd)

    @pytest.mark.parametrize(
        "kw", [{"n_points": 1}, {"n_points": 2.5}, {"rtol": 0.0}, {"atol": -1.0}]
    )
    def test_bad_discretisation(self, unit_arm, kw):
        with pytest.raises(ValueError):
            healthy_motion(unit_arm, [0.1, 0.2, 0.3], paper.XD, **kw)


class TestSimulateMotion:
    def test_healthy_arm_reaches_target_where_the_path_ends(self, unit_arm, starts):
        res = simulate_motion(unit_arm, starts, paper.XD)
        assert (res.outcome == Outcome.CORRECT).all()
        traj = healthy_motion(unit_arm, starts, paper.XD)
        # The time-domain run stops once within xtol = 3e-8 of x_d, a few 1e-8 rad short of
        # the end of the path (G's norm is a few here): measured 1.6e-7; 6× allowed.
        np.testing.assert_allclose(res.q_final, traj.q[:, -1], rtol=0, atol=1e-6)

    @pytest.mark.parametrize("joint", [1, 2, 3])
    def test_accuracy_against_tight_solve_ivp(self, unit_arm, starts, joint):
        res = simulate_motion(unit_arm, starts, paper.XD, failed=joint, record=True)
        locked = locked_mask(joint, 3)
        for i, q0 in enumerate(starts):
            t, q = res.path(i)
            ref = reference_time_domain(unit_arm, q0, paper.XD, ControlLaw(), locked, t, t[-1])
            # rtol=1e-8 per step over a few hundred steps of a contracting flow: measured
            # 1.0e-8; 10× allowed.
            np.testing.assert_allclose(q, ref.y.T, rtol=0, atol=1e-7)

    def test_failed_joint_stays_locked(self, unit_arm, starts):
        res = simulate_motion(unit_arm, starts, paper.XD, failed=2, record=True)
        np.testing.assert_array_equal(res.q_final[:, 1], starts[:, 1])
        for i in range(len(starts)):
            np.testing.assert_array_equal(res.path(i)[1][:, 1], starts[i, 1])
            np.testing.assert_array_equal(res.path(i)[1][0], starts[i])

    def test_gain_and_speed_limit_do_not_change_outcomes(self, unit_arm, rng):
        q0 = rng.uniform(-np.pi, np.pi, (40, 3))
        results = [simulate_motion(unit_arm, q0, paper.XD, failed=1, law=law) for law in LAWS]
        base = results[1]
        assert len(set(base.outcome.tolist())) == 2  # both correct and erroneous cases present
        for res in results:
            np.testing.assert_array_equal(res.outcome, base.outcome)
            # Polished rest points agree to Newton's tolerance; runs stopped at x_d
            # (within xtol) differ by at most xtol/σ_min of the healthy sub-arm: measured
            # 1.8e-9; 50× allowed.
            np.testing.assert_allclose(res.q_final, base.q_final, rtol=0, atol=1e-7)

    def test_time_scales_inversely_with_gain(self, unit_arm, starts):
        slow = simulate_motion(unit_arm, starts, paper.XD, failed=3, law=ControlLaw(gain=0.5))
        fast = simulate_motion(unit_arm, starts, paper.XD, failed=3, law=ControlLaw(gain=5.0))
        # Stop times are those of the first accepted step past the stop test, so
        # they agree with the 10x ratio only to within a step or two.
        np.testing.assert_allclose(slow.time / fast.time, 10.0, rtol=0.1)

    def test_erroneous_convergence_is_a_rest_point(self, unit_arm):
        # Joint 1 locked at -174°: the two healthy links cannot reach x_d and come
        # to rest stretched towards it (q3 = 0), the closest they can get.
        q0 = np.radians([-174.1, 112.8, 148.6])
        res = simulate_motion(unit_arm, q0, paper.XD, failed=1)
        assert res.outcome == Outcome.ERRONEOUS
        assert float(res.distance) > 0.5
        qdot = actual_joint_velocity(unit_arm, res.q_final, paper.XD, failed=1)
        np.testing.assert_allclose(qdot, 0.0, atol=1e-9)
        assert abs(np.sin(res.q_final[2])) < 1e-7

    def test_start_at_target_stops_immediately(self, unit_arm):
        traj = healthy_motion(unit_arm, np.radians(STARTS_DEG[0]), paper.XD)
        res = simulate_motion(unit_arm, traj.q[-1], paper.XD, failed=2)
        assert res.outcome == Outcome.CORRECT
        assert res.steps == 0

    def test_singular_is_reported(self, unit_arm):
        res = simulate_motion(unit_arm, [0.3, 0.0, 0.0], [1.0, 1.0], failed=2)
        assert res.outcome == Outcome.SINGULAR
        assert np.all(np.isfinite(res.q_final))

    def test_step_budget(self, unit_arm, starts):
        res = simulate_motion(unit_arm, starts, paper.XD, failed=2, max_steps=3, stiff_steps=0)
        assert (res.outcome == Outcome.NOT_CONVERGED).all()
        assert (res.steps == 3).all()
        # The implicit method integrates them again from their start and decides them.
        more = simulate_motion(unit_arm, starts, paper.XD, failed=2, max_steps=3)
        assert more.stiff.all() and (more.steps > 3).all()
        full = simulate_motion(unit_arm, starts, paper.XD, failed=2)
        np.testing.assert_array_equal(more.outcome, full.outcome)

    def test_per_configuration_masks(self, unit_arm, starts):
        mask = np.eye(3, dtype=bool)
        res = simulate_motion(unit_arm, starts, paper.XD, failed=mask)
        for i in range(3):
            single = simulate_motion(unit_arm, starts[i], paper.XD, failed=i + 1)
            np.testing.assert_allclose(res.q_final[i], single.q_final, atol=1e-12)

    def test_unreachable_target(self, unit_arm, starts):
        with pytest.raises(UnreachableTargetError):
            simulate_motion(unit_arm, starts, [2.5, 2.5], failed=1)

    def test_bad_joint_number(self, unit_arm, starts):
        with pytest.raises(JointNumberError, match=r"out of range 1\.\.3"):
            simulate_motion(unit_arm, starts, paper.XD, failed=4)

    def test_paths_require_recording(self, unit_arm, starts):
        res = simulate_motion(unit_arm, starts, paper.XD, failed=1)
        with pytest.raises(ValueError, match="record=True"):
            res.path(0)

    def test_unequal_links(self):
        arm = PlanarArm([1.2, 0.9, 0.6])
        q0 = np.radians([10.0, 70.0, 40.0])
        res = simulate_motion(arm, q0, [1.2, 1.1], failed=3)
        assert res.outcome == Outcome.CORRECT
        np.testing.assert_allclose(res.x_final, [1.2, 1.1], atol=3e-8)

    def test_to_dict_uses_joint_numbers_and_degrees(self, unit_arm):
        res = simulate_motion(unit_arm, np.radians([0.0, 90.0, 45.0]), paper.XD, failed=3)
        d = res.to_dict()
        assert d["failed_joints"] == [3]
        assert d["q0_deg"] == pytest.approx([0.0, 90.0, 45.0])
        assert d["outcome"] == "correct"


def test_review_input_checks(unit_arm):
    with pytest.raises(ValueError, match="gain"):
        ControlLaw(gain=True)
    with pytest.raises(ValueError, match=r"\(n, n\)"):
        ControlLaw(weight=2.0)
    with pytest.raises(JointNumberError, match="boolean array"):
        simulate_motion(unit_arm, [0.1, 0.2, 0.3], paper.XD, failed=np.array([1, 0, 0]))
    with pytest.raises(ValueError, match="NaN"):
        commanded_task_velocity([np.nan, 0.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="same dimension"):
        commanded_task_velocity([1.0, 0.0], [1.0, 2.0, 3.0])


def test_singular_trajectory_keeps_its_last_complete_sample(unit_arm):
    # The second start is stretched out (singular): it never leaves its start sample, and
    # the regular trajectory next to it in the batch is unaffected.
    traj = healthy_motion(unit_arm, [[0.0, 0.5, 0.5], [0.3, 0.0, 0.0]], [2.0, 0.0], n_points=11)
    assert traj.singular.tolist() == [False, True] and traj.singular_index[1] == 0
    np.testing.assert_array_equal(traj.q[1], np.broadcast_to(traj.q[1, 0], traj.q[1].shape))
    x0 = traj.x[0, :1]
    line = x0 + traj.s[:, None] * (np.array([2.0, 0.0]) - x0)
    np.testing.assert_allclose(traj.x[0], line, atol=1e-12)


def test_angles_beyond_ten_thousand_turns_are_refused():
    """As the CLI refuses them: modulo a turn such an angle has lost its precision."""
    arm = PlanarArm()
    with pytest.raises(ValueError, match="ten thousand turns"):
        simulate_motion(arm, [1e20, 0.5, 0.5], paper.XD, failed=1)
    with pytest.raises(ValueError, match="ten thousand turns"):
        healthy_motion(arm, [0.1, -1e9, 0.5], paper.XD)
