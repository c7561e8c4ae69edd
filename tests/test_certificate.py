"""The attraction certificate: sound (certified motions do reach x_d), and both engines agree."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fttools import ControlLaw, Outcome, PlanarArm, simulate_motion
from fttools.model.certificate import CERTIFY_FROM, attraction_certificate, jacobian_lipschitz

ARMS = {
    "unit": (PlanarArm(), None),
    "tapered": (PlanarArm([1.0, 0.7, 0.4]), None),
    "weighted": (PlanarArm(), ControlLaw(weight=np.diag([1.0, 2.0, 3.0]))),
}
#: A certified motion's limit against the end of the whole integration, which stops
#: at ‖x_d − x‖ ≤ xtol = 1e-8 × reach: a distance of xtol over the smallest singular
#: value of the free joints' Jacobian (above 1e-2 here) bounds the difference.
LIMIT_TOL = 1e-5


def _near_targets(arm, rng, size):
    """Configurations, targets within 1e-5 … 3e-2 of them, one locked joint each."""
    q = rng.uniform(-np.pi, np.pi, (size, arm.n))
    step = rng.normal(size=(size, 2))
    step *= 10 ** rng.uniform(-5, -1.5, (size, 1)) / np.linalg.norm(step, axis=1)[:, None]
    xd = arm.fkine(q) + step
    keep = np.linalg.norm(xd, axis=1) < 0.999 * arm.reach
    locked = np.zeros((size, arm.n), dtype=bool)
    locked[np.arange(size), rng.integers(0, arm.n, size)] = True
    return q[keep], xd[keep], locked[keep]


@given(
    st.lists(st.floats(0.1, 3.0), min_size=2, max_size=5),
    st.integers(0, 2**32 - 1),
)
@settings(max_examples=50, deadline=None)
def test_jacobian_lipschitz_bounds_the_jacobian_change(links, seed):
    arm = PlanarArm(links)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (20, arm.n))
    p = q + rng.normal(size=q.shape) * 10 ** rng.uniform(-4, 0, (20, 1))
    change = np.linalg.norm(arm.jacob(p) - arm.jacob(q), axis=(-2, -1))
    assert np.all(
        change <= jacobian_lipschitz(links) * np.linalg.norm(p - q, axis=-1) * (1 + 1e-12)
    )


@pytest.mark.parametrize("name", sorted(ARMS))
def test_certified_motions_reach_their_limit(name):
    """Soundness: every certified arm, integrated the whole way, reaches x_d at the limit."""
    arm, law = ARMS[name]
    q, xd, locked = _near_targets(arm, np.random.default_rng(7), 1500)
    ok, q_limit = attraction_certificate(arm, q, xd, locked, law=law)
    assert 0.1 < ok.mean() < 1.0  # the test has both kinds of rows
    whole = simulate_motion(arm, q[ok], xd[ok], failed=locked[ok], law=law, rtol=1e-10, atol=1e-12)
    assert np.all(whole.outcome == Outcome.CORRECT)
    np.testing.assert_allclose(whole.q_final, q_limit[ok], rtol=0, atol=LIMIT_TOL)
    np.testing.assert_array_equal(q_limit[~ok], q[~ok])
    # The locked joints keep their angles.
    np.testing.assert_array_equal(q_limit[locked], q[locked])


def test_what_cannot_be_certified():
    arm = PlanarArm()
    q = np.array([0.1, 1.2, 0.4])
    near = arm.fkine(q) + np.array([1e-4, -2e-4])
    assert attraction_certificate(arm, q, near, failed=3)[0]
    assert not attraction_certificate(arm, q, near, failed=())[0]  # healthy: no unique limit
    assert not attraction_certificate(arm, q, near, failed=[1, 3])[0]
    far = arm.fkine(q) + np.array([2 * CERTIFY_FROM * arm.reach, 0.0])
    assert not attraction_certificate(arm, q, far, failed=3)[0]
    singular = np.array([0.3, 0.0, 0.0])
    assert not attraction_certificate(
        arm, singular, arm.fkine(singular) - np.array([1e-6, 0.0]), 3
    )[0]
    masks = np.array([[False, False, True], [True, False, True]])
    ok, q_limit = attraction_certificate(arm, np.stack([q, q]), near, failed=masks)
    assert ok.tolist() == [True, False] and q_limit.shape == (2, 3)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_certify_keeps_every_outcome_and_both_engines_agree(name):
    arm, law = ARMS[name]
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, (400, 3))
    xd = 0.55 * arm.reach * np.array([np.cos(0.7), np.sin(0.7)])
    locked = np.zeros((400, 3), dtype=bool)
    locked[np.arange(400), rng.integers(0, 3, 400)] = True
    plain = simulate_motion(arm, q, xd, failed=locked, law=law)
    fast = simulate_motion(arm, q, xd, failed=locked, law=law, certify=True)
    np.testing.assert_array_equal(fast.outcome, plain.outcome)
    correct = plain.outcome == Outcome.CORRECT
    assert fast.certified[correct].mean() > 0.7 and not fast.certified[~correct].any()
    assert not plain.certified.any()
    assert np.all(fast.steps[fast.certified] <= plain.steps[fast.certified])
    np.testing.assert_allclose(
        fast.q_final[correct], plain.q_final[correct], rtol=0, atol=LIMIT_TOL
    )
    # The numpy engine (record=True) certifies the same rows at the same step.
    sub = slice(0, 80)
    numpy_engine = simulate_motion(
        arm, q[sub], xd, failed=locked[sub], law=law, certify=True, record=True
    )
    np.testing.assert_array_equal(numpy_engine.certified, fast.certified[sub])
    done = numpy_engine.certified
    np.testing.assert_array_equal(numpy_engine.outcome[done], fast.outcome[sub][done])
    np.testing.assert_allclose(numpy_engine.q_final[done], fast.q_final[sub][done], atol=1e-9)


def test_certify_is_a_flag():
    with pytest.raises(TypeError, match="certify"):
        simulate_motion(PlanarArm(), [0.1, 1.2, 0.4], [1.0, 1.0], failed=3, certify="yes")
