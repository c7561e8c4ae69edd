"""Fast unit tests of the attraction certificate (`fttools.model.certificate`).

The numpy certificate is checked against its compiled twin, the 3R kernel's
``_certify`` (:mod:`fttools.engine.failed_kernel`, scalar formulas of the same bounds,
written independently of numpy's eigen-decomposition): a row that starts certified
stops at step 0 as CORRECT with the limit as its final configuration. The slow
soundness checks (certified motions integrated to the end) are in
``tests/test_certificate.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from fttools import ControlLaw, Outcome, PlanarArm, simulate_motion
from fttools.model.certificate import CERTIFY_FROM, attraction_certificate, jacobian_lipschitz
from fttools.theory.timing import post_failure_solutions

# Load the compiled kernel (numba's disk cache) when the module is imported: mutmut's
# fork server imports the test modules once and forks a process per mutant, which then
# shares the loaded kernel instead of loading it again (seconds per mutant).
simulate_motion(PlanarArm(), [0.1, 1.2, 0.4], [1.0, 1.0], failed=3, engine="compiled",
                certify=True, max_steps=1, stiff_steps=0)  # fmt: skip

ARMS = {
    "unit": (PlanarArm(), None),
    "tapered": (PlanarArm([1.0, 0.7, 0.4]), None),
    # ‖L‖ = ‖chol(W⁻¹)‖ = √2 here (1 for any W whose smallest weight is 1): the bounds'
    # factors of ‖L‖ count.
    "weighted": (PlanarArm([1.0, 0.7, 0.4]), ControlLaw(weight=[0.5, 1.0, 2.0])),
}


@pytest.mark.parametrize(
    "links, squared",
    [
        # c² = Σ_j Σ_k t_max(j,k)², tails t = (l1 + l2 + l3, l2 + l3, l3): t1² + 3 t2² + 5 t3².
        ([1.0, 1.0, 1.0], 9.0 + 3 * 4.0 + 5 * 1.0),
        ([1.0, 0.7, 0.4], 2.1**2 + 3 * 1.1**2 + 5 * 0.4**2),
        # Two links: t1² + 3 t2².
        ([2.0, 0.5], 2.5**2 + 3 * 0.5**2),
    ],
)
def test_jacobian_lipschitz_by_hand(links, squared):
    assert jacobian_lipschitz(links) == pytest.approx(np.sqrt(squared), rel=1e-14)  # round-off


def _rows(arm, seed, size=200):
    """Configurations, targets 3e-5 … 3e-2 × reach away (across CERTIFY_FROM), one lock each;
    a few nearly stretched (singular) configurations, and rows with 0 or 2 locked joints."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (size, 3))
    q[:10, 1:] = rng.normal(scale=1e-3, size=(10, 2))  # near the stretched singularity
    step = rng.normal(size=(size, 2))
    step /= np.linalg.norm(step, axis=1)[:, None]
    step *= arm.reach * 10 ** rng.uniform(-4.5, np.log10(3e-2), (size, 1))
    xd = arm.fkine(q) + step
    inside = np.linalg.norm(xd, axis=1) < 0.999 * arm.reach
    locked = np.zeros((size, 3), dtype=bool)
    locked[np.arange(size), rng.integers(0, 3, size)] = True
    locked[-6:-3] = False  # healthy: more free joints than task coordinates
    locked[-3:, 0] = locked[-3:, 2] = True  # two locked: fewer
    return q[inside], xd[inside], locked[inside]


@pytest.mark.parametrize(
    "name, rcond",
    # A strict singular rule (0.3) makes the ball's σ_min/σ_max bound decide rows.
    [("unit", None), ("tapered", None), ("weighted", None), ("tapered", 0.3)],
)
def test_the_numpy_certificate_is_its_compiled_twin(name, rcond):
    arm, law = ARMS[name]
    # 2 000 rows: the bounds' factors of ‖L‖ decide a few rows in a thousand.
    q, xd, locked = _rows(arm, seed=len(name), size=2000)
    rule = {} if rcond is None else {"rcond": rcond}
    ok, q_limit = attraction_certificate(arm, q, xd, locked, law=law, **rule)
    assert 10 <= ok.sum() < len(ok) - 10  # both kinds of rows
    compiled = simulate_motion(
        arm, q, xd, failed=locked, law=law, engine="compiled", certify=True,
        max_steps=1, stiff_steps=0, **rule,
    )  # fmt: skip
    # At the start the kernel's stop test comes first: a row that starts stopped otherwise
    # (the nearly stretched, singular ones; a few at rest at x_d) is not tried. The
    # singular ones are not certified; the others are compared.
    stopped = (compiled.steps == 0) & ~compiled.certified
    singular = stopped & (compiled.outcome == Outcome.SINGULAR)
    assert not ok[singular].any()
    assert (stopped & ~singular).sum() <= 3
    at_start = compiled.certified & (compiled.steps == 0)
    np.testing.assert_array_equal(ok[~stopped], at_start[~stopped])
    ok = ok & ~stopped
    # Newton's limits of the two agree to round-off (both solve f(q) = x_d to ~1e-16).
    np.testing.assert_allclose(q_limit[ok], compiled.q_final[ok], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(q_limit[~ok], q[~ok])


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_limit_is_the_nearer_closed_form_solution(name):
    arm, law = ARMS[name]
    q, xd, locked = _rows(arm, seed=3 + len(name))
    one = locked.sum(axis=-1) == 1
    q, xd, locked = q[one], xd[one], locked[one]
    ok, q_limit = attraction_certificate(arm, q, xd, locked, law=law)
    sols, exists = post_failure_solutions(arm, q[ok], xd[ok], locked[ok])
    gap = np.linalg.norm(np.angle(np.exp(1j * (sols - q_limit[ok][:, None]))), axis=-1)
    gap = np.where(exists, gap, np.inf)
    # Two independent solvers of f(q) = x_d with the locked angle: round-off apart.
    assert np.all(gap.min(axis=-1) < 1e-9)
    np.testing.assert_allclose(arm.fkine(q_limit[ok]), xd[ok], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(q_limit[locked], q[locked])


def test_what_cannot_be_certified_and_why():
    arm = PlanarArm()
    q = np.array([0.1, 1.2, 0.4])
    near = arm.fkine(q) + np.array([1e-4, -2e-4])
    assert attraction_certificate(arm, q, near, failed=3)[0]
    # Farther than CERTIFY_FROM of the reach: not tried, whatever the bounds.
    edge = arm.fkine(q) + np.array([1.001 * CERTIFY_FROM * arm.reach, 0.0])
    assert not attraction_certificate(arm, q, edge, failed=3)[0]
    # The singular rule: a ball clear of σ_min/σ_max ≥ 0.99 does not exist here.
    assert not attraction_certificate(arm, q, near, failed=3, rcond=0.99)[0]
    with pytest.raises(ValueError, match="rcond"):
        attraction_certificate(arm, q, near, failed=3, rcond=0.0)
    with pytest.raises(ValueError, match=r"^xtol must be a positive number"):
        attraction_certificate(arm, q, near, failed=3, xtol=-1.0)


def test_batches_broadcast_and_keep_their_shape():
    arm = PlanarArm()
    q = np.array([[0.1, 1.2, 0.4], [0.3, 0.0, 0.0]])  # the second stretched: singular
    xd = arm.fkine(np.array([0.1, 1.2, 0.4])) + np.array([1e-4, -2e-4])
    ok, q_limit = attraction_certificate(arm, q[:, None, :], xd, failed=3)
    assert ok.shape == (2, 1) and q_limit.shape == (2, 1, 3)
    assert ok[:, 0].tolist() == [True, False]
    alone, limit = attraction_certificate(arm, q[0], xd, failed=3)
    assert alone.shape == () and np.array_equal(limit, q_limit[0, 0])


def test_one_configuration_against_many_targets_and_bad_shapes():
    arm = PlanarArm()
    q = np.array([0.1, 1.2, 0.4])
    xd = arm.fkine(q) + np.array([[1e-4, -2e-4], [0.3, 0.0]])  # near, and too far
    ok, q_limit = attraction_certificate(arm, q, xd, failed=3)
    assert ok.tolist() == [True, False] and q_limit.shape == (2, 3)
    np.testing.assert_array_equal(q_limit[1], q)
    with pytest.raises(ValueError, match=r"^q must have shape \(3,\)"):
        attraction_certificate(arm, q[:2], xd, failed=3)
    with pytest.raises(ValueError, match=r"^x_d must have shape \(2,\)"):
        attraction_certificate(arm, q, [1.0, 1.0, 1.0], failed=3)
    with pytest.raises(ValueError, match=r"^rcond must be a positive number"):
        attraction_certificate(arm, q, xd, failed=3, rcond=-1.0)


def test_the_pose_arm_is_certified_through_its_repeated_zero_eigenvalue():
    """m = 3: one lock's C = j gᵀ has the eigenvalue 0 twice. Its eigenvectors span g⊥ and
    need no gap: certified rows end where the whole motion does, with the same outcomes, and
    a pose a whole turn away is the same configuration to the certificate."""
    pose = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")
    xd = np.array([1.2, 0.9, 0.5])
    rng = np.random.default_rng(1)
    q0 = rng.uniform(-np.pi, np.pi, (60, 4))
    locked = np.zeros((60, 4), dtype=bool)
    locked[np.arange(60), rng.integers(0, 4, 60)] = True
    runs = [simulate_motion(pose, q0, xd, failed=locked, engine="numpy", certify=certify,
                            unreachable="stop", max_steps=1500, stiff_steps=0)
            for certify in (False, True)]  # fmt: skip
    plain, fast = runs
    np.testing.assert_array_equal(fast.outcome, plain.outcome)
    correct = plain.outcome == Outcome.CORRECT
    # Measured on twice these locks: 64 of 90 (19 before the zero eigenvalue's pairs were
    # exempt from the gap).
    assert fast.certified[correct].mean() > 0.6 and not fast.certified[~correct].any()
    np.testing.assert_allclose(fast.q_final[correct], plain.q_final[correct], rtol=0, atol=1e-5)
    row = np.flatnonzero(correct & fast.certified)[0]
    near = fast.q_final[row] + 1e-6 * rng.standard_normal(4) * ~locked[row]
    turn = np.array([0.0, 0.0, 0.0, 2 * np.pi])
    turned = near + turn
    decisions = [attraction_certificate(pose, q, xd, failed=locked[row]) for q in (near, turned)]
    assert bool(decisions[0][0]) and bool(decisions[1][0])
    np.testing.assert_allclose(decisions[1][1] - turn, decisions[0][1], atol=1e-12)
