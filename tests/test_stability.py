"""Linearisation, classification and the python-control system (paper §IV-B, eq. 17)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from fttools import ControlLaw, PlanarArm, paper
from fttools.model.inverse import singular_value_ratio
from fttools.theory.stability import (
    classify,
    failed_arm_system,
    field_jacobian,
    linearize,
    stationary_points,
    velocity_field,
)

ARM = PlanarArm()
#: Fig. 2's setting: joint 2 locked at 45°.
JOINT, ANGLE = paper.FIG2_JOINT, np.radians(paper.FIG2_ANGLE_DEG)
LAWS = [
    ControlLaw(),
    ControlLaw(gain=3.0, weight=[1.0, 2.0, 3.0]),
    ControlLaw(gain=2.0, max_speed=0.3),
]


@given(
    st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3),
    st.sampled_from([1, 2, 3]),
    st.sampled_from(range(len(LAWS))),
)
def test_analytic_jacobian_matches_finite_differences(q, joint, law_index):
    q = np.array(q)
    # A selection: near singularities |g'''| ~ 1/σ_min⁴ swamps any fixed difference step.
    assume(float(singular_value_ratio(ARM.jacob(q))) > 0.05)
    law = LAWS[law_index]
    analytic = field_jacobian(ARM, q, paper.XD, joint, law=law)
    h = 1e-6
    numerical = np.stack(
        [
            (velocity_field(ARM, q + h * e, paper.XD, joint, law=law)
             - velocity_field(ARM, q - h * e, paper.XD, joint, law=law)) / (2 * h)
            for e in np.eye(3)
        ],
        axis=-1,
    )  # fmt: skip
    # Central differences: error ~h² |g'''| plus round-off ~eps |g|/h; g' is at most ~1/σ_min² here.
    # Measured ≤ 35% of rtol = atol = 1e-6 over 4000 draws (worst near q₃ = π, weighted law),
    # 1.2% on the drawn examples: the tail leaves no room to tighten.
    np.testing.assert_allclose(analytic, numerical, rtol=1e-6, atol=1e-6)


def test_locked_joint_row_is_zero():
    J = field_jacobian(ARM, [0.2, 0.9, -0.4], paper.XD, 2)
    np.testing.assert_array_equal(J[1], 0.0)


@pytest.mark.parametrize(
    "joint, angle_deg", [(JOINT, paper.FIG2_ANGLE_DEG), (1, 150.0), (3, -60.0), (2, 170.0)]
)
def test_classification_does_not_depend_on_the_gain(joint, angle_deg):
    base = stationary_points(ARM, paper.XD, joint, np.radians(angle_deg))
    for gain in (0.2, 7.0):
        scaled = stationary_points(
            ARM, paper.XD, joint, np.radians(angle_deg), law=ControlLaw(gain=gain)
        )
        assert [p.stability for p in scaled] == [p.stability for p in base]
        for p, b in zip(scaled, base, strict=True):
            expected = gain * b.linearization.eigenvalues
            # Eigensolver round-off: measured 2.0e-15 relative; 2e-14 allowed.
            np.testing.assert_allclose(p.linearization.eigenvalues, expected, rtol=2e-14, atol=0)
    capped = stationary_points(
        ARM, paper.XD, joint, np.radians(angle_deg), law=ControlLaw(gain=4.0, max_speed=0.2)
    )
    assert [p.stability for p in capped] == [p.stability for p in base]


def test_post_failure_solutions_are_sinks_with_the_predicted_rates():
    # At x_d, J̄_i = −(J⁺J) restricted to the healthy joints: eigenvalues −1 and −n_i².
    for p in stationary_points(ARM, paper.XD, JOINT, ANGLE):
        if p.at_target:
            n2 = ARM.null_vector(p.q)[JOINT - 1]
            # Closed-form q, so round-off only: measured 4.2e-16 relative; 1e-14 allowed.
            np.testing.assert_allclose(sorted(p.linearization.eigenvalues.real), [-1.0, -(n2**2)],
                                       rtol=1e-14)  # fmt: skip
            assert p.stability == "sink"


def test_fig2_stationary_configurations_are_saddles():
    kinds = [p.stability for p in stationary_points(ARM, paper.XD, JOINT, ANGLE)]
    assert kinds == ["sink", "sink", "saddle", "saddle"]


def test_classify():
    assert classify([-1.0 + 2j, -1.0 - 2j]) == "sink"
    assert classify([0.5 + 1j, 0.5 - 1j]) == "source"
    assert classify([1e-14, -1.0]) == "degenerate"
    assert classify([-3.0, 2.0]) == "saddle"


def test_nlsys_matches_the_library():
    sys = failed_arm_system(ARM, paper.XD, JOINT, ANGLE, law=ControlLaw(gain=2.0))
    assert sys.nstates == 2 and sys.ninputs == 0
    for p in stationary_points(ARM, paper.XD, JOINT, ANGLE, law=ControlLaw(gain=2.0)):
        start = p.q[[0, 2]] + 1e-3
        op = control.find_operating_point(sys, start)
        # scipy.optimize.root (hybr) stops at xtol = 1.49e-8 relative, its documented
        # accuracy, though it lands at 2.3e-12 here (measured): 1e-8 allowed.
        np.testing.assert_allclose(op.states, p.q[[0, 2]], atol=1e-8)
        poles = np.sort_complex(control.linearize(sys, op.states, []).poles())
        # control.linearize takes forward differences, eps = 1e-6: error ~eps|f''|, measured
        # 4.6e-6 relative (1.8e-4 absolute, at most 45% of the allowance).
        np.testing.assert_allclose(poles, np.sort_complex(p.linearization.eigenvalues), rtol=1e-5,
                                   atol=1e-6)  # fmt: skip


def test_linearize_rejects_a_batch():
    with pytest.raises(ValueError, match="one configuration"):
        linearize(ARM, np.zeros((2, 3)) + 0.3, paper.XD, 1)


def test_singular_configuration_rejected():
    with pytest.raises(ValueError, match="singular"):
        field_jacobian(ARM, [0.3, 0.0, 0.0], paper.XD, 1)


def test_weights_diagonal_accepted_full_refused():
    pts = stationary_points(ARM, paper.XD, JOINT, ANGLE, law=ControlLaw(weight=[1.0, 2.0, 3.0]))
    for p in pts:
        v = velocity_field(ARM, p.q, paper.XD, JOINT, law=ControlLaw(weight=[1.0, 2.0, 3.0]))
        np.testing.assert_allclose(v, 0.0, atol=2e-14)  # round-off: measured 2.1e-15
    W = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.3], [0.0, 0.3, 1.5]])
    with pytest.raises(ValueError, match="diagonal"):
        stationary_points(ARM, paper.XD, JOINT, ANGLE, law=ControlLaw(weight=W))


@pytest.mark.parametrize(
    "xd, match", [(1.5, "shape"), ([5.0, 5.0], "out of reach"), ([np.nan, 1], "NaN")]
)
def test_target_is_validated(xd, match):
    with pytest.raises(ValueError, match=match):
        velocity_field(ARM, [0.1, 0.8, 0.3], xd, failed=1)
    with pytest.raises(ValueError, match=match):
        linearize(ARM, [0.1, 0.8, 0.3], xd, joint=1)


@pytest.mark.parametrize("gain", [1e-12, 1e6])
def test_classification_at_extreme_gains(gain):
    """The gain scales the eigenvalues, never their signs, nor the zero band of classify."""
    arm = PlanarArm()
    plain = stationary_points(arm, paper.XD, joint=2, angle=np.radians(45.0))
    scaled = stationary_points(arm, paper.XD, joint=2, angle=np.radians(45.0),
                               law=ControlLaw(gain=gain))  # fmt: skip
    assert [p.linearization.stability for p in scaled] == [p.linearization.stability for p in plain]
    assert "sink" in [p.linearization.stability for p in plain]
