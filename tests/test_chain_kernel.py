"""The compiled kernel of any planar chain (issue 28), against the numpy engine and the 3R kernel.

* Its field is the numpy engine's (``VelocityField``): position and pose tasks, the
  pseudoinverse and a weight, an orientation scale, configurations a whole turn apart.
* Its singular rule is the SVD's, ``σ_min/σ_max < rcond``, on both sides of the rule:
  the Cholesky bound decides only where it clears it, the Jacobi SVD elsewhere.
* Its motions are the numpy engine's on the 4R pose arm (the same outcomes; the same
  ends at rest) and the 3R kernel's on the paper's arm.
"""

from __future__ import annotations

import numpy as np
import pytest

from fttools import PlanarArm, paper
from fttools.engine import chain_kernel
from fttools.model.field import SINGULAR_RCOND, VelocityField
from fttools.model.law import ControlLaw
from fttools.theory.compiled_engine import _KERNEL_CODES, _KERNEL_REST
from fttools.theory.healthy import healthy_motion
from fttools.theory.motion import simulate_motion
from fttools.theory.outcomes import Outcome
from fttools.util.circle import wrap

POSE = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
POSE_XD = np.array([1.2, 0.9, 0.5])
#: Two evaluations of one field in a different order of operations: round-off of a
#: solve with condition number up to ~1e3 on these random configurations.
FIELD_RTOL = 1e-10


def _locks(size, n, seed):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (size, n))
    locked = np.zeros((size, n), dtype=bool)
    locked[np.arange(size), rng.integers(0, n, size)] = True
    return q0, locked


@pytest.mark.parametrize(
    "arm, xd, weight",
    [
        (PlanarArm(), paper.XD, None),
        (PlanarArm(), paper.XD, [1.0, 2.0, 3.0]),
        (POSE, POSE_XD, None),
        (POSE, POSE_XD, [1.0, 0.5, 2.0, 1.5]),
        (PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose", orientation_scale=0.3), POSE_XD, None),
        (PlanarArm([0.9, 0.7, 0.5, 0.4, 0.3]), [1.1, 0.6], None),
    ],
)
def test_the_kernels_field_is_the_numpy_engines(arm, xd, weight):
    law = ControlLaw(weight=weight, max_speed=0.7)
    field = VelocityField(arm, law)
    q, locked = _locks(200, arm.n, 4)
    q[::7] += 2 * np.pi  # a whole turn: the same configuration to both
    L = np.eye(arm.n) if field.cholesky is None else field.cholesky
    xd = np.asarray(xd, dtype=np.float64)
    ours = np.array([
        chain_kernel.chain_rhs(arm.links, L, arm.task_scale, qi, xd, lk, field.rcond, law.gain,
                               law.max_speed)
        for qi, lk in zip(q, locked, strict=True)
    ])  # fmt: skip
    theirs = field(q, xd, locked)
    _, bad = field.singular(q)
    np.testing.assert_allclose(ours[~bad], theirs[~bad], rtol=FIELD_RTOL, atol=1e-12)


def _near_singular_pose(ratios):
    """Pose configurations with σ_min/σ_max of J at the given values (links 2, 3 almost aligned)."""
    out = []
    for target in ratios:
        lo, hi = 0.0, 0.5
        for _ in range(200):  # bisection on q3 for the ratio (monotone near 0)
            mid = 0.5 * (lo + hi)
            q = np.array([0.3, 0.0, mid, 0.4])
            sv = np.linalg.svd(POSE.jacob(q), compute_uv=False)
            if sv[-1] / sv[0] < target:
                lo = mid
            else:
                hi = mid
        out.append(np.array([0.3, 0.0, 0.5 * (lo + hi), 0.4]))
    return np.array(out)


def test_the_singular_rule_is_the_svds_on_both_sides():
    ratios = SINGULAR_RCOND * np.array([0.5, 0.9, 0.99, 1.01, 1.1, 2.0, 5.0])
    q = _near_singular_pose(ratios)
    # q1 = 0.3 with q2 = 0: links 1 and 2 aligned too, so sweep q2 a little as well.
    rng = np.random.default_rng(0)
    q = np.vstack([q, q + rng.normal(0, 1e-6, q.shape)])
    rest, codes = np.array(_KERNEL_REST), np.array(_KERNEL_CODES)
    locked = np.array([True, False, False, False])
    sv = np.linalg.svd(POSE.jacob(q), compute_uv=False)
    expected = sv[:, -1] / sv[:, 0] < SINGULAR_RCOND
    got = []
    for qi in q:
        code, _ = chain_kernel.chain_check(
            POSE.links, np.eye(4), POSE.task_scale, qi, POSE_XD, locked, SINGULAR_RCOND, 1e-8,
            1e-6, rest, codes,
        )  # fmt: skip
        got.append(code == Outcome.SINGULAR)
    assert expected.any() and not expected.all()
    np.testing.assert_array_equal(got, expected)


@pytest.fixture(scope="module")
def pose_runs():
    q0, locked = _locks(60, 4, 1)
    return q0, locked, {
        engine: simulate_motion(POSE, q0, POSE_XD, failed=locked, engine=engine,
                                unreachable="stop", max_steps=1500, stiff_steps=0)
        for engine in ("chain", "numpy")
    }  # fmt: skip


def test_the_pose_arms_motions_are_the_numpy_engines(pose_runs):
    _, _, runs = pose_runs
    a, b = runs["chain"], runs["numpy"]
    np.testing.assert_array_equal(a.outcome, b.outcome)
    assert {Outcome.CORRECT, Outcome.ERRONEOUS} <= set(a.outcome.tolist())
    rest = a.at_rest
    np.testing.assert_allclose(wrap(a.q_final[rest] - b.q_final[rest]), 0.0, atol=1e-6)
    # The same method on a field equal to round-off: the same steps but on a few rows.
    differ = a.steps != b.steps
    assert differ.sum() <= 3 and np.all(np.abs(a.steps - b.steps)[differ] <= 10)
    # Where the steps are the same the arrival is interpolated between the same steps, in
    # log ‖e‖: share = log(e_old/tol)/log(e_old/e) amplifies the fields' round-off in ‖e‖
    # (the two engines' ends differ by ~1e-9 rad) where e_old and e are close — 1e-5
    # (a row found at rest short of the ball adds log(‖e‖/tol)/|λ| with λ at the polished
    # point, as close). Where the steps differ, the arrival is interpolated between other
    # steps (measured against scipy to 1.5e-4, tests/test_engines.py): 1e-3.
    for rows, rtol in ((a.reached & ~differ, 1e-5), (a.reached & differ, 1e-3)):
        np.testing.assert_allclose(a.time_to_converge[rows], b.time_to_converge[rows], rtol=rtol)


def test_the_chain_kernel_is_the_3r_kernel_on_the_3r_arm():
    q0, locked = _locks(120, 3, 2)
    a = simulate_motion(PlanarArm(), q0, paper.XD, failed=locked, engine="chain")
    b = simulate_motion(PlanarArm(), q0, paper.XD, failed=locked, engine="compiled")
    np.testing.assert_array_equal(a.outcome, b.outcome)
    rest = a.at_rest
    np.testing.assert_allclose(wrap(a.q_final[rest] - b.q_final[rest]), 0.0, atol=1e-6)
    cycling = a.outcome == Outcome.CYCLING
    np.testing.assert_allclose(a.period[cycling], b.period[cycling], rtol=1e-6)


def test_a_chain_beyond_the_kernels_size_is_refused():
    with pytest.raises(ValueError, match=r"2\.\.7 joints"):
        chain_kernel.chain_failed_motions(
            np.ones(8), None, [1.0, 1.0], np.zeros((1, 8)), np.zeros((1, 2)),
            np.zeros((1, 8), dtype=bool), gain=1.0, max_speed=np.inf, rtol=1e-8, atol=1e-10,
            xtol=1e-8, rest_tol=1e-6, max_steps=10, rcond=1e-4, field_rcond=1e-8,
            rest=_KERNEL_REST, cycle=(500, 0.5, 1e-6, 1e-6, 1e-3), codes=_KERNEL_CODES,
        )  # fmt: skip
    with pytest.raises(ValueError, match="engine 'chain' does not do an arm of 8 joints"):
        simulate_motion(PlanarArm(np.ones(8)), np.full(8, 0.3), [2.0, 1.0], failed=1,
                        engine="chain")  # fmt: skip


# --------------------------------------------------------------------------- healthy paths
@pytest.mark.parametrize(
    "arm, xd",
    [
        (POSE, POSE_XD),
        (PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose", orientation_scale=2.0), [0.4, -1.5, 2.5]),
        (PlanarArm([0.9, 0.7, 0.5, 0.4, 0.3]), [1.1, 0.6]),
    ],
)
def test_the_chain_paths_are_the_numpy_paths(arm, xd):
    """The same method, steps and correction: the paths agree to round-off amplified by
    the steps (the two evaluate one field in a different order), and end singular alike."""
    q0, _ = _locks(40, arm.n, 6)
    q0[:3] = [0.0] * arm.n  # straight out: singular at the start
    law = ControlLaw(weight=np.linspace(1.0, 2.0, arm.n))
    a = healthy_motion(arm, q0, xd, n_points=21, law=law, engine="compiled")
    b = healthy_motion(arm, q0, xd, n_points=21, law=law, engine="numpy")
    np.testing.assert_array_equal(a.singular_index, b.singular_index)
    assert a.singular[:3].all()
    np.testing.assert_allclose(wrap(a.q - b.q), 0.0, atol=1e-10)
    np.testing.assert_allclose(a.x, b.x, atol=1e-10)


def test_the_3r_kernels_paths_are_the_numpy_paths_within_the_tolerance(unit_arm):
    """Two methods (DOP853 against DP5(4)) at rtol 1e-10, each corrected onto the line."""
    q0, _ = _locks(40, 3, 7)
    a = healthy_motion(unit_arm, q0, paper.XD, n_points=21, engine="compiled")
    b = healthy_motion(unit_arm, q0, paper.XD, n_points=21, engine="numpy")
    np.testing.assert_array_equal(a.singular_index, b.singular_index)
    ok = ~a.singular
    np.testing.assert_allclose(wrap(a.q[ok] - b.q[ok]), 0.0, atol=1e-7)


def test_a_compiled_path_beyond_the_kernels_size_is_refused():
    arm = PlanarArm(np.ones(8))
    with pytest.raises(ValueError, match="at most 7 joints; this arm has 8"):
        healthy_motion(arm, np.full(8, 0.3), [2.0, 1.0], engine="compiled")
    with pytest.raises(ValueError, match="engine must be one of"):
        healthy_motion(POSE, np.full(4, 0.3), POSE_XD, engine="numba")
    # "auto" takes the numpy path for a chain the kernel does not run.
    assert healthy_motion(arm, np.full(8, 0.3), [2.0, 1.0], n_points=3).q.shape == (3, 8)
