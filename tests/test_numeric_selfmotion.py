"""Numeric §III for every arm with one degree of redundancy (issue 28), against closed forms.

* The null vector's derivative (Jacobi's formula with cofactors) against central differences.
* The planar 3R arm: ``method="numeric"`` (the tracer from the covering seeds, the
  arm's kinematics only) reproduces the closed-form boxes within 1e-9 rad, on
  random arms and targets, near-singular ones included.
* The planar 4R pose arm: its self-motion manifolds are the 3R manifolds of the
  wrist ``w = (x, y) − l₄ [cos φ, sin φ]`` with ``q₄ = φ − q₁ − q₂ − q₃``. Joints
  1–3 of its boxes are the wrist's closed-form 3R boxes; joint 4's union is
  ``φ − ψ`` over the absolute angles ``ψ`` of link 3 that leave ``w − l₃[cos ψ,
  sin ψ]`` in reach of links 1–2, solved here in closed form (1e-9 rad).
* The covering is complete where checked: a finer one finds no new component, and
  every solution of the extremum equations found by Newton from random starts
  lies on a traced component.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fttools import PlanarArm
from fttools.errors import SingularConfigurationError
from fttools.model.minors import cofactors, signed_minors, signed_minors_derivative
from fttools.theory.boxes import bounding_boxes
from fttools.theory.manifolds import self_motion_manifolds
from fttools.theory.tracing import covering_seeds
from fttools.util.circle import AngleSet, wrap

#: Bounds of numeric and closed-form boxes agree to this (radians): the issue's 1e-9.
#: Both solve eqs. (8)–(9) to round-off (Newton on the square system, closed-form roots).
BOX_TOL = 1e-9
#: Central differences with h = 1e-6 on functions of unit scale: truncation ~h² = 1e-12,
#: round-off ~eps/h = 2e-10; 1e-7 leaves two orders of margin.
FD_TOL = 1e-7

POSE = PlanarArm([1.0, 0.8, 0.6, 0.4], task="pose")


def _arms_and_targets(count, rng):
    """Random 3R arms (links 0.3–1.5) and reachable targets at least 2e-3 off a critical radius."""
    cases = []
    while len(cases) < count:
        arm = PlanarArm(rng.uniform(0.3, 1.5, size=3))
        r = rng.uniform(arm.inner_radius, arm.reach)
        radii = arm.critical_radii()
        if np.min(np.abs(radii - r)) < 2e-3 * arm.reach or r > arm.reach * (1 - 1e-3):
            continue
        a = rng.uniform(-np.pi, np.pi)
        cases.append((arm, r * np.array([np.cos(a), np.sin(a)])))
    return cases


def _near_singular_targets():
    """Targets 1e-3 (relative) inside and outside a critical radius of the unit arm."""
    arm = PlanarArm()
    return [(arm, np.array([r, 0.4 * r]) / np.hypot(1, 0.4)) for r in (1 - 1e-3, 1 + 1e-3, 2.99)]


def _arcs(angle_set: AngleSet) -> np.ndarray:
    """The arcs of an angle set as ``(k, 2)`` (a full circle as one arc (−π, π))."""
    if angle_set.is_full:
        return np.array([[-np.pi, np.pi]])
    return np.array(angle_set.arcs(), dtype=np.float64).reshape(-1, 2)


def _assert_same_arcs(a: AngleSet, b: AngleSet, what: str):
    arcs_a, arcs_b = _arcs(a), _arcs(b)
    assert arcs_a.shape == arcs_b.shape, f"{what}: {a} against {b}"
    assert np.max(np.abs(wrap(arcs_a - arcs_b)), initial=0.0) < BOX_TOL, f"{what}: {a} vs {b}"


# --------------------------------------------------------------------------- the minors
@settings(max_examples=40, deadline=None)
@given(
    q=st.lists(st.floats(-np.pi, np.pi), min_size=4, max_size=4),
    links=st.lists(st.floats(0.2, 2.0), min_size=4, max_size=4),
    pose=st.booleans(),
)
def test_the_null_vector_derivative_matches_central_differences(q, links, pose):
    arm = PlanarArm(links if pose else links[:3], task="pose" if pose else "position")
    q = np.array(q[: arm.n])
    h = 1e-6
    D = arm.null_vector_derivative(q)
    for j in range(arm.n):
        e = np.zeros(arm.n)
        e[j] = h
        fd = (arm.null_vector(q + e, normalize=False) - arm.null_vector(q - e, normalize=False)) / (
            2 * h
        )
        assert np.allclose(D[:, j], fd, rtol=0, atol=FD_TOL)


def test_the_minors_span_the_null_space_and_their_cofactors_survive_singularity(rng):
    J = rng.normal(size=(5, 3, 4))
    v = signed_minors(J)
    assert np.allclose(np.einsum("...ij,...j->...i", J, v), 0.0, atol=1e-12)
    assert np.allclose(np.sum(v * v, axis=-1), np.linalg.det(J @ np.swapaxes(J, -1, -2)))
    M = rng.normal(size=(4, 3, 3))
    assert np.allclose(
        np.swapaxes(cofactors(M), -1, -2), np.linalg.det(M)[:, None, None] * np.linalg.inv(M)
    )
    singular = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]])
    assert np.all(np.isfinite(cofactors(singular)))
    with pytest.raises(ValueError, match="one degree of redundancy"):
        signed_minors(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="H must have shape"):
        signed_minors_derivative(np.zeros((2, 3)), np.zeros((2, 3, 2)))


# ------------------------------------------------------------------ 3R: numeric = closed form
def _check_3r(arm, x):
    closed = bounding_boxes(arm, x)
    numeric = bounding_boxes(arm, x, method="numeric")
    assert len(numeric) == len(closed)
    for box in numeric:
        # The closed form's manifold that this one is: the one nearest to its points.
        k = int(np.bincount(closed.motion.which(box.manifold.q[::30])).argmax())
        for i in range(arm.n):
            _assert_same_arcs(box.intervals[i], closed[k].intervals[i], f"joint {i + 1}")
    # The extrema themselves, not only the arcs: every closed-form extremum has a numeric twin.
    for i in range(arm.n):
        ours = np.vstack([b.extrema[i] for b in numeric])
        theirs = np.vstack([b.extrema[i] for b in closed])
        assert len(ours) == len(theirs)
        for e in theirs:
            assert np.min(np.linalg.norm(wrap(ours - e), axis=-1)) < BOX_TOL


@pytest.mark.parametrize("case", range(8))
def test_numeric_boxes_of_random_3r_arms_match_the_closed_form(case):
    arm, x = _arms_and_targets(8, np.random.default_rng(28))[case]
    _check_3r(arm, x)


@pytest.mark.parametrize("case", range(3))
def test_numeric_boxes_near_singular_targets_match_the_closed_form(case):
    arm, x = _near_singular_targets()[case]
    _check_3r(arm, x)


# --------------------------------------------------------------------------- 4R pose: the wrist
def _link3_angles(arm: PlanarArm, w: np.ndarray) -> AngleSet:
    """Absolute angles ψ of link 3 with ``w − l₃[cos ψ, sin ψ]`` in reach of links 1–2.

    ``d(ψ)² = r² + l₃² − 2 r l₃ cos(ψ − ∠w)`` must lie in ``[(l₁ − l₂)², (l₁ + l₂)²]``:
    ``d ≤ l₁ + l₂`` where ``cos(ψ − ∠w) ≥ c₊`` and ``d ≥ |l₁ − l₂|`` where ``cos(ψ − ∠w) ≤ c₋``.
    """
    l1, l2, l3 = arm.links[:3]
    r, base = float(np.linalg.norm(w)), float(np.arctan2(w[1], w[0]))
    reach = AngleSet.full()
    for bound, outer in (((l1 + l2) ** 2, True), ((l1 - l2) ** 2, False)):
        c = (r * r + l3 * l3 - bound) / (2 * r * l3)
        if c <= -1:  # cos ≥ c everywhere
            near = AngleSet.full()
        elif c >= 1:
            near = AngleSet.empty()
        else:
            a = float(np.arccos(c))
            near = AngleSet.arc(base - a, base + a)  # where cos(ψ − ∠w) ≥ c
        reach = reach & (near if outer else ~near)
    return reach


def _extremum_solutions(arm, x, joint, starts):
    """Solutions of eqs. (8)–(9) by scipy's hybrid method, its own finite-difference Jacobian."""
    from scipy.optimize import root

    def equations(q):
        return np.concatenate(
            [arm.task_error(x, q), arm.null_vector(q, normalize=False)[joint - 1 : joint]]
        )

    out = []
    for q0 in starts:
        sol = root(equations, q0, method="hybr", tol=1e-14)
        if sol.success and np.max(np.abs(equations(sol.x))) < 1e-11:
            out.append(sol.x)
    return np.array(out).reshape(-1, arm.n)


@pytest.mark.parametrize(
    "x", [[1.2, 0.9, 0.5], [0.3, -1.1, 2.0], [1.9, 0.2, -0.3], [-0.4, 0.6, 3.0]]
)
def test_4r_pose_boxes_are_the_wrist_3r_boxes(x):
    x = np.array(x)
    w = POSE.positioning_point(x)
    wrist = PlanarArm(POSE.links[:3])
    boxes = bounding_boxes(POSE, x)
    closed = bounding_boxes(wrist, w)
    assert len(boxes) == len(closed)
    for box in boxes:
        assert np.allclose(POSE.task_error(x, box.manifold.q), 0.0, atol=1e-12)
        k = int(np.bincount(closed.motion.which(box.manifold.q[::30, :3])).argmax())
        for i in range(3):
            _assert_same_arcs(box.intervals[i], closed[k].intervals[i], f"joint {i + 1}")
    union = AngleSet.empty()
    for box in boxes:
        union = union | box.intervals[3]
    psi = _link3_angles(POSE, w)
    # q₄ = φ − ψ: the set of ψ reflected and shifted by φ.
    arcs = [(x[2] - b, x[2] - a) for a, b in _arcs(psi)]
    expected_q4 = AngleSet.full() if psi.is_full else AngleSet.from_arcs(arcs)
    _assert_same_arcs(union, expected_q4, "joint 4")


def test_a_pose_and_its_orientation_turned_once_have_the_same_boxes():
    x = np.array([1.2, 0.9, 0.5])
    a = bounding_boxes(POSE, x)
    b = bounding_boxes(POSE, x + np.array([0, 0, 2 * np.pi]))
    assert len(a) == len(b)
    for box in b:
        k = int(np.bincount(a.motion.which(box.manifold.q[::30])).argmax())
        for i in range(POSE.n):
            _assert_same_arcs(box.intervals[i], a[k].intervals[i], f"joint {i + 1}")


# --------------------------------------------------------------------------- completeness
@pytest.mark.parametrize("x", [[1.2, 0.9, 0.5], [0.3, -1.1, 2.0]])
def test_a_finer_covering_finds_no_new_component(x):
    x = np.array(x)
    motion = self_motion_manifolds(POSE, x)
    finer = covering_seeds(POSE, x, slices=48, grid=9)
    assert len(finer) > len(covering_seeds(POSE, x))
    # Every seed of the finer covering lies on a traced component.
    for seed in finer:
        k = motion.which(seed)
        distance = np.min(np.linalg.norm(wrap(motion[k].trace - seed), axis=-1))
        assert distance < 0.02, seed


@pytest.mark.parametrize("joint", [1, 2, 3, 4])
def test_every_extremum_found_from_random_starts_lies_on_a_traced_component(joint, rng):
    x = np.array([1.2, 0.9, 0.5])
    motion = self_motion_manifolds(POSE, x)
    boxes = bounding_boxes(POSE, x, motion=motion)
    found = np.vstack([b.extrema[joint - 1] for b in boxes])
    solved = _extremum_solutions(POSE, x, joint, rng.uniform(-np.pi, np.pi, size=(150, POSE.n)))
    # Joints 3 and 4 sweep the circle on this target's manifolds: no extremum at all.
    assert (len(solved) > 0) == (len(found) > 0) == (joint <= 2)
    for e in solved:
        assert np.min(np.linalg.norm(wrap(found - e), axis=-1)) < 1e-8, e


def test_a_singular_pose_is_refused_with_the_wrist():
    # The wrist on the outer critical radius of links 1–3 (2.4): all of them collinear.
    phi = 0.3
    x = np.array([2.4 + 0.4 * np.cos(phi), 0.4 * np.sin(phi), phi])
    x[:2] = 2.4 * np.array([1.0, 0.0]) * (1 - 1e-6) + 0.4 * np.array([np.cos(phi), np.sin(phi)])
    with pytest.raises(SingularConfigurationError, match="the wrist's distance from the base"):
        self_motion_manifolds(POSE, x)


#: The compiled tracer against the numpy loop: the same continuation, so the same curves
#: point for point; a projection's last step is below round-off of the angles in most
#: points (bit-identical there), and elsewhere the two differ by a few ulps that the
#: next projections keep from growing (1e-10 leaves three orders of margin).
TRACE_TWIN_TOL = 1e-10


@pytest.mark.parametrize("case", ["3R", "3R near a critical radius", "pose"])
def test_the_compiled_tracer_is_the_numpy_tracer(case, rng):
    from fttools.theory.tracing import trace_self_motion

    if case == "pose":
        arm, x = POSE, np.array([1.2, 0.9, 0.5])
    else:
        arm, x = _arms_and_targets(1, rng)[0] if case == "3R" else _near_singular_targets()[0]
    traced = {
        engine: trace_self_motion(arm, x, step=0.01, n_random_seeds=8, rng=None,
                                  max_length=200.0, covering=True, engine=engine)
        for engine in ("numpy", "compiled")
    }  # fmt: skip
    assert len(traced["numpy"]) == len(traced["compiled"]) > 0
    for a, b in zip(traced["numpy"], traced["compiled"], strict=True):
        assert a.poly.shape == b.poly.shape
        assert np.max(np.abs(a.poly - b.poly)) < TRACE_TWIN_TOL
        np.testing.assert_array_equal(a.winding, b.winding)
        for ta, tb in zip(a.turning_points, b.turning_points, strict=True):
            assert ta.shape == tb.shape
            if ta.size:
                assert np.max(np.abs(ta - tb)) < TRACE_TWIN_TOL
    with pytest.raises(ValueError, match="engine"):
        trace_self_motion(arm, x, step=0.01, n_random_seeds=8, rng=None, max_length=200.0,
                          engine="fast")  # fmt: skip


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_a_curve_that_does_not_close_is_an_error_in_both_tracers(engine):
    from fttools.theory.tracing import trace_self_motion

    with pytest.raises(RuntimeError, match=r"did not close within length 0\.05 \(tracer step"):
        trace_self_motion(POSE, np.array([1.2, 0.9, 0.5]), step=0.01, n_random_seeds=0,
                          rng=None, max_length=0.05, covering=True, engine=engine)  # fmt: skip
