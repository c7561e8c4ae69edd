"""Self-motion manifolds and bounding boxes (paper §III, eqs. 8–9)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import Phase, assume, given, settings
from hypothesis import strategies as st

import fttools.model.ik3r as ik3r
import fttools.theory.sampling as sampling
from fttools import (
    PlanarArm,
    SingularConfigurationError,
    UnreachableTargetError,
    UnsupportedArmError,
    paper,
)
from fttools.analysis.grid import workspace_grid
from fttools.analysis.settings import SweepSettings
from fttools.model.ik3r import critical_radii, inverse_kinematics_3r
from fttools.theory.boxes import bounding_boxes, extremum_configurations
from fttools.theory.manifolds import CRITICAL_MARGIN, self_motion_manifolds
from fttools.theory.sampling import self_motion_samples, self_motion_samples_many
from fttools.theory.tracing import resample_polyline
from fttools.util.circle import wrap

#: Both ways of finding the manifolds: the tracer (the reference) and the closed form of
#: the 3R arm (the default there); every test of the fixtures below runs with each.
METHODS = ["trace", "closed_form"]


@pytest.fixture(scope="module", params=METHODS)
def method(request):
    return request.param


@pytest.fixture(scope="module")
def paper_motion(method):
    return self_motion_manifolds(PlanarArm(), paper.XD, method=method)


@pytest.fixture(scope="module")
def fig1_motion(method):
    return self_motion_manifolds(PlanarArm(), paper.FIG1_XD, method=method)


def test_number_of_components(paper_motion, fig1_motion):
    assert len(paper_motion) == paper.XD_MANIFOLDS
    assert len(fig1_motion) == paper.FIG1_MANIFOLDS


def test_paper_box_to_two_decimals(paper_motion):
    boxes = bounding_boxes(PlanarArm(), paper.XD, motion=paper_motion)
    assert len(boxes) == paper.XD_MANIFOLDS
    # The paper prints two decimals: agreement within half a unit of the last digit.
    np.testing.assert_allclose(
        boxes[0].bounds_deg(), paper.BOX_BOUNDS_DEG, rtol=0, atol=paper.BOX_BOUNDS_TOL_DEG
    )


def test_points_lie_on_the_manifold(paper_motion, fig1_motion):
    arm = PlanarArm()
    # project_to_target stops at |f(q) − x| ≤ 1e-13·reach = 3e-13, its documented accuracy
    # (measured 3.8e-15 on the samples, 3.0e-13 on the trace): 1e-12 allowed.
    for motion, x in [(paper_motion, paper.XD), (fig1_motion, paper.FIG1_XD)]:
        for m in motion:
            np.testing.assert_allclose(arm.fkine(m.q), np.broadcast_to(x, (len(m.q), 2)),
                                       atol=1e-12)  # fmt: skip
            np.testing.assert_allclose(arm.fkine(m.trace), np.broadcast_to(x, (len(m.trace), 2)),
                                       atol=1e-12)  # fmt: skip


def test_even_spacing_by_arc_length(paper_motion):
    m = paper_motion[0]
    closed = np.vstack([m.q, m.q[:1] + 2 * np.pi * m.winding])
    gaps = np.linalg.norm(np.diff(closed, axis=0), axis=-1)
    # Chords of equal arcs: equal to within the curvature correction over one gap
    # (measured 4.2e-5 relative); 24× allowed.
    np.testing.assert_allclose(gaps, m.length / len(m.q), rtol=1e-3)


def test_winding_joint_is_unconstrained(fig1_motion):
    for m in fig1_motion:
        assert m.unconstrained.tolist() == [True, False, False]
        assert abs(m.winding[0]) == 1
        assert m.joint_range(1).is_full


def test_tracer_agrees_with_independent_inverse_kinematics(paper_motion, fig1_motion):
    # For every q1 on a grid the analytic 2-link solutions lie on the traced curves,
    # and every traced point has q2, q3 equal to one of the analytic solutions at its q1.
    arm = PlanarArm()
    for motion, x in [(paper_motion, paper.XD), (fig1_motion, paper.FIG1_XD)]:
        trace = np.vstack([m.trace for m in motion])
        q_ik, ok = inverse_kinematics_3r(arm, x, np.linspace(-np.pi, np.pi, 73))
        for q in q_ik[ok]:
            # Geometric: trace vertices are one tracer step (0.01 rad) apart, so a point of
            # the curve is within ~0.005 of one (measured 0.0050); 0.02 allowed.
            assert np.min(np.linalg.norm(wrap(trace - q), axis=-1)) < 0.02
        points = np.vstack([m.q for m in motion])
        q_at, ok_at = inverse_kinematics_3r(arm, x, points[:, 0])
        err = np.min(np.where(ok_at, np.linalg.norm(wrap(q_at - points[None]), axis=-1), np.inf),
                     axis=0)  # fmt: skip
        # At a joint-1 extremum the two IK branches meet and q3 = acos(c) amplifies
        # round-off in c to ~sqrt(eps) ≈ 1e-8; elsewhere the agreement is ~1e-15.
        # Measured 3.3e-8: 30× allowed.
        assert np.max(err) < 1e-6


def test_extremum_configurations_zero_the_null_component():
    arm = PlanarArm()
    for x in (paper.XD, paper.FIG1_XD, np.array([2.5, 0.5])):
        for joint in (1, 2, 3):
            q = extremum_configurations(arm, x, joint)
            # Closed form, round-off only: measured 1.2e-15 and 3.0e-15; ~10× allowed.
            np.testing.assert_allclose(arm.fkine(q), np.broadcast_to(x, (len(q), 2)), atol=1e-14)
            np.testing.assert_allclose(arm.null_vector(q)[:, joint - 1], 0.0, atol=3e-14)


def assert_boxes_match_dense_inverse_kinematics(arm, x, boxes, n=100_001, smooth_tol=1e-8):
    """The extremum method (eqs. 8-9) against brute force sharing none of its code.

    Joint 1 swept over ``n`` angles, the wrist solved by closed-form 2-link inverse
    kinematics at each: no sample lies outside the box's ranges (it is not too small) and
    every end of a range is attained (it is not too large). A joint-1 end is a turning point
    of q1, which the grid approaches only to within one step; joints 2 and 3 reach their
    extrema smoothly in q1, so the grid misses them by ~|q''|(Δq1/2)²/2: measured ≤ 3.8e-9
    rad over the fixed and the random targets, ``smooth_tol`` 1e-8 allowed.
    """
    q1 = np.linspace(-np.pi, np.pi, n)
    q, ok = inverse_kinematics_3r(arm, x, q1)
    samples = wrap(q[ok])
    for joint in (1, 2, 3):
        reach = boxes.reachable_angles(joint)
        v = samples[:, joint - 1]
        assert reach.contains(v, tol=1e-12).all()  # round-off only: measured 1.3e-13 outside
        tol = 2 * np.pi / (n - 1) if joint == 1 else smooth_tol
        for lo, hi in reach.intervals:
            for end in (lo, hi):
                if abs(abs(end) - np.pi) > 1e-12:  # ±π is where a range is cut, not an end
                    assert np.min(np.abs(wrap(v - end))) <= tol, (joint, end)


@pytest.mark.parametrize("method", METHODS)
def test_boxes_match_dense_inverse_kinematics(method):
    arm = PlanarArm()
    for x in (paper.XD, paper.FIG1_XD, np.array([2.5, 0.5]), np.array([0.3, -0.2])):
        boxes = bounding_boxes(arm, x, method=method)
        assert_boxes_match_dense_inverse_kinematics(arm, x, boxes)


def test_tracer_extrema_match_extremum_method(paper_motion, fig1_motion):
    # The tracer refines its own turning points; measured agreement ≤ 5e-13 rad (round-off
    # of the refinement), allowed 1e-11.
    arm = PlanarArm()
    for motion, x in [(paper_motion, paper.XD), (fig1_motion, paper.FIG1_XD)]:
        boxes = bounding_boxes(arm, x, motion=motion)
        for box, manifold in zip(boxes, motion, strict=True):
            for joint in (1, 2, 3):
                ours = np.array(box.interval(joint).intervals)
                tracer = np.array(manifold.joint_range(joint).intervals)
                np.testing.assert_allclose(ours, tracer, rtol=0, atol=1e-11)


def test_box_extrema_are_on_their_manifold(fig1_motion):
    boxes = bounding_boxes(PlanarArm(), paper.FIG1_XD, motion=fig1_motion)
    for k, box in enumerate(boxes):
        for joint in (2, 3):
            assert len(box.extrema[joint - 1]) == 2
            assert (fig1_motion.which(box.extrema[joint - 1]) == k).all()


def test_box_membership(paper_motion):
    boxes = bounding_boxes(PlanarArm(), paper.XD, motion=paper_motion)
    assert boxes.contains(paper_motion[0].q).all()
    assert not boxes.contains(np.radians([150.0, 0.0, 0.0]))
    assert boxes.reachable_angles(1).contains(np.radians(100.0))
    assert not boxes.reachable_angles(1).contains(np.radians(120.0))


def test_reachability_guarantee_by_simulation_free_check():
    # Inside the joint-1 range, links 2-3 can reach x_d from the elbow; outside they cannot.
    arm = PlanarArm()
    reach = bounding_boxes(arm, paper.XD).reachable_angles(1)
    q1 = np.linspace(-np.pi, np.pi, 721)
    _, ok = inverse_kinematics_3r(arm, paper.XD, q1)
    np.testing.assert_array_equal(ok.any(axis=0), reach.contains(q1, tol=1e-12))


@st.composite
def arms_and_targets(draw, shortest: float):
    """A 3R arm (links from ``shortest`` to 1.5) and a target off its critical radii."""
    arm = PlanarArm(draw(st.lists(st.floats(shortest, 1.5), min_size=3, max_size=3)))
    fraction, angle = draw(st.floats(0.02, 0.98)), draw(st.floats(-np.pi, np.pi))
    r = arm.inner_radius + fraction * (arm.reach - arm.inner_radius)
    assume(np.min(np.abs(critical_radii(arm) - r)) > 1e-3)
    return arm, r * np.array([np.cos(angle), np.sin(angle)])


@settings(max_examples=15)
@given(arms_and_targets(shortest=0.3))
def test_random_arms_and_targets_give_closed_curves(arm_and_target):
    arm, x = arm_and_target
    motion = self_motion_manifolds(arm, x, n_points=120, n_random_seeds=8, method="trace")
    assert 1 <= len(motion) <= 2
    boxes = bounding_boxes(arm, x, motion=motion)
    for manifold, box in zip(motion, boxes, strict=True):
        # Measured 1.8e-15 (project_to_target stops at 1e-13·reach); 1e-12 allowed.
        np.testing.assert_allclose(arm.fkine(manifold.q), np.broadcast_to(x, (120, 2)), atol=1e-12)
        closing = manifold.q[0] + 2 * np.pi * manifold.winding - manifold.q[-1]
        # Geometric: the gap back to the start is one spacing (measured 1.00); 3 tells closed.
        assert np.linalg.norm(closing) < 3 * manifold.length / 120
        # Points beyond the box by ≤ 4.9e-13 (measured, round-off); 1e-11 allowed.
        assert box.contains(manifold.q, tol=1e-11).all()
        for joint in (1, 2, 3):
            np.testing.assert_allclose(
                np.array(box.interval(joint).intervals),
                np.array(manifold.joint_range(joint).intervals),
                rtol=0,
                atol=1e-11,  # measured ≤ 1.3e-12 over these random arms (round-off)
            )
    # The grid misses a smooth extremum by ~h²|q''|/8, and |q''| grows next to the pinches of
    # random arms (1.1e-8 measured on one draw, 1.2e-7 next to a critical radius): 1e-6.
    assert_boxes_match_dense_inverse_kinematics(arm, x, boxes, smooth_tol=1e-6)


def test_critical_radii():
    np.testing.assert_allclose(critical_radii(PlanarArm([2.0, 0.5, 0.7])), [0.8, 1.8, 2.2, 3.2])


@pytest.mark.parametrize("x", [[3.5, 0.0], [2.2, 2.2]])
def test_unreachable_target(x):
    with pytest.raises(UnreachableTargetError, match="out of reach"):
        self_motion_manifolds(PlanarArm(), x)


def test_unreachable_hole_of_unequal_arm():
    with pytest.raises(UnreachableTargetError, match="annulus"):
        bounding_boxes(PlanarArm([2.0, 0.5, 0.5]), [0.3, 0.3])


@pytest.mark.parametrize("x", [[1.0, 0.0], [0.0, -1.0 + 1e-9]])
def test_singular_target_is_reported(x):
    with pytest.raises(SingularConfigurationError, match="critical radius"):
        self_motion_manifolds(PlanarArm(), x)


def test_other_arms_are_refused_clearly():
    # The one message of the class (PlanarArm.require): one degree of redundancy, naming the arm.
    with pytest.raises(
        UnsupportedArmError, match=r"one degree of redundancy, n = m \+ 1.*this arm has 4 links"
    ):
        self_motion_manifolds(PlanarArm([1, 1, 1, 1]), [1.0, 1.0])


@pytest.mark.parametrize("x", [[np.nan, 0.0], [1.0, 1.0, 1.0], [[1.0, 1.0]]])
def test_bad_target(x):
    with pytest.raises(ValueError):
        self_motion_manifolds(PlanarArm(), x)


def test_bad_joint_number():
    with pytest.raises(ValueError, match="out of range"):
        extremum_configurations(PlanarArm(), paper.XD, joint=0)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("r, count", [(1 + 4e-4, 1), (1 + 1e-3, 1), (1 - 1e-3, 2), (1 - 4e-4, 2)])
def test_targets_near_a_critical_radius(r, count, method):
    # Close to |x| = 1 the manifolds pinch; the tracer must not jump across the neck.
    arm = PlanarArm()
    x = r * np.array([np.cos(0.7), np.sin(0.7)])
    motion = self_motion_manifolds(arm, x, method=method)
    assert len(motion) == count
    boxes = bounding_boxes(arm, x, motion=motion)
    for box, manifold in zip(boxes, motion, strict=True):
        for joint in (1, 2, 3):
            np.testing.assert_allclose(
                np.array(box.interval(joint).intervals),
                np.array(manifold.joint_range(joint).intervals),
                rtol=0,
                atol=1e-11,  # measured ≤ 5e-13 at these radii (round-off)
            )
    # Next to the pinch q3(q1) bends sharply (curvature ~ 1/||x| − 1|): the grid misses the
    # joint-3 extremum by up to 1.2e-7 rad (measured); 1e-6 allowed.
    assert_boxes_match_dense_inverse_kinematics(arm, x, boxes, smooth_tol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_workspace_centre_has_constant_joints(method):
    # At x = 0 the unit arm folds into an equilateral triangle: q2 = q3 = ±120°, q1 free.
    arm = PlanarArm()
    boxes = bounding_boxes(arm, [0.0, 0.0], method=method)
    assert len(boxes) == 2
    for box in boxes:
        bounds = np.array(box.bounds_deg())
        np.testing.assert_allclose(bounds[0], [-180, 180])
        np.testing.assert_allclose(np.abs(bounds[1:]), 120.0, atol=1e-10)  # measured 1.1e-11°
    assert boxes.contains(np.radians([30.0, 120.0, 120.0]))
    assert boxes.contains(np.radians([-75.0, -120.0, -120.0]))


@settings(max_examples=10, phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(arms_and_targets(shortest=0.4))
def test_fast_samples_lie_on_the_traced_manifolds(arm_and_target):
    from fttools.theory.sampling import self_motion_samples

    arm, x = arm_and_target
    samples = self_motion_samples(arm, x, 12)
    motion = self_motion_manifolds(arm, x, n_points=60, n_random_seeds=4, method="trace")
    assert len(samples) == len(motion)
    trace = np.vstack([m.trace for m in motion])
    for s in samples:
        # Measured 8.3e-14 (project_to_target: tol 1e-13·reach). Not tightened: a code edit
        # re-draws the examples, and re-drawn ones fail the gap ratio below (reported).
        np.testing.assert_allclose(arm.fkine(s), np.broadcast_to(x, (*s.shape[:-1], 2)), atol=1e-9)
        # Within half a tracer step (0.01 rad) of the traced polyline.
        d = np.min(np.linalg.norm(wrap(trace[None] - s[:, None]), axis=-1), axis=1)
        assert d.max() < 0.0051
        # Equal arcs; their chords differ only where the curve bends within one gap.
        gaps = np.linalg.norm(np.diff(s, axis=0), axis=-1)
        assert gaps.max() / gaps.min() < 1.5


def test_workspace_grid_has_the_papers_2032_samples():
    from fttools.analysis.grid import workspace_grid

    grid = workspace_grid(PlanarArm())
    assert len(grid) == paper.GRID_SAMPLES and grid.excluded == 0
    assert np.all(np.linalg.norm(grid.x, axis=-1) < 3.0)
    np.testing.assert_allclose(grid.spacing, 6 / (paper.GRID_SIZE - 1))
    with pytest.raises(ValueError, match="size"):
        workspace_grid(PlanarArm(), size=1)


# --------------------------------------------------------------------------- batched fast sampler
def _reference_samples_near(arm, x, n_points, resolution=sampling.SAMPLING_RESOLUTION):
    """The per-target sampler before it was batched (commit 2657b26), up to the projection.

    Kept verbatim as the reference: the batched code must give the same bits.
    """
    l1, l2, l3 = arm.links
    polylines = []
    extrema = ik3r.extrema_3r(arm, x, 0)
    if len(extrema) == 0:
        q1 = np.linspace(-np.pi, np.pi, resolution, endpoint=False)
        q, _ = inverse_kinematics_3r(arm, x, q1)
        for branch in range(2):
            poly = np.unwrap(q[branch], axis=0)
            turns = np.round((2 * poly[-1] - poly[-2] - poly[0]) / (2 * np.pi))
            polylines.append((poly, poly[0] + 2 * np.pi * turns))
    else:
        ends = np.sort(np.unique(np.round(wrap(extrema[:, 0]), 13)))
        for a, b in zip(ends, np.roll(ends, -1), strict=True):
            span = np.mod(b - a, 2 * np.pi) if len(ends) > 1 else 2 * np.pi
            mid = a + 0.5 * span
            r = np.linalg.norm(x - l1 * np.array([np.cos(mid), np.sin(mid)]))
            if not (abs(l2 - l3) <= r <= l2 + l3):
                continue
            t = np.linspace(0.0, 1.0, resolution)
            q1 = a + span * 0.5 * (1.0 - np.cos(np.pi * t))
            q, _ = inverse_kinematics_3r(arm, x, q1)
            up, down = np.unwrap(q[0], axis=0), np.unwrap(q[1], axis=0)
            down = down + 2 * np.pi * np.round((up[-1] - down[-1]) / (2 * np.pi))
            poly = np.vstack([up, down[::-1][1:-1]])
            turns = np.round((down[0] - up[0]) / (2 * np.pi))
            polylines.append((poly, up[0] + 2 * np.pi * turns))
    return [resample_polyline(p, n_points, closing=c)[0] for p, c in polylines]


def _accepted(arm, x):
    """The targets of ``x`` that the samplers accept (reachable, off the critical radii)."""
    r = np.linalg.norm(x, axis=-1)
    margin = CRITICAL_MARGIN * arm.reach
    ok = (r > arm.inner_radius + 1e-9 * arm.reach) & (r < arm.reach * (1 - 1e-9))
    ok &= np.min(np.abs(critical_radii(arm)[None, :] - r[:, None]), axis=1) > 1.001 * margin
    return x[ok]


@st.composite
def arms_and_target_batches(draw):
    """A 3R arm, a coarse grid of its workspace, and targets just off each critical radius."""
    from fttools.analysis.grid import MIN_GRID_SIZE, workspace_grid

    arm = PlanarArm(draw(st.lists(st.floats(0.3, 1.5), min_size=3, max_size=3)))
    x = [workspace_grid(arm, draw(st.integers(MIN_GRID_SIZE, 8))).x, np.zeros((1, 2))]
    for rc in critical_radii(arm):
        for side in (-1.0, 1.0):
            r = rc + side * draw(st.floats(1.01, 100.0)) * CRITICAL_MARGIN * arm.reach
            angle = draw(st.floats(-np.pi, np.pi))
            x.append(r * np.array([[np.cos(angle), np.sin(angle)]]))
    x = _accepted(arm, np.concatenate(x))
    assume(len(x) > 0)
    return arm, x


#: Arms with each structure of the joint-1 extrema: none or two per target (unit links),
#: four (a tapered arm, a long first link with a hole), l₂ = l₃ (q₃ = π folds links 2–3
#: to a point: no extremum there), a long last link.
BATCH_ARMS = [
    [1.0, 1.0, 1.0],
    [1.0, 0.7, 0.4],
    [0.5, 1.2, 0.9],
    [2.0, 0.5, 0.3],
    [1.0, 0.5, 0.5],
    [0.3, 0.4, 2.0],
]


def _batch_of(links):
    """A grid of the arm's workspace and targets at 1.001 to 10 margins off its critical radii."""
    from fttools.analysis.grid import workspace_grid

    arm = PlanarArm(links)
    angles = np.linspace(-np.pi, np.pi, 7)
    offsets = np.array([1.001, 1.01, 10.0]) * CRITICAL_MARGIN * arm.reach
    radii = (critical_radii(arm)[:, None] + np.concatenate([offsets, -offsets])).ravel()
    near = radii[:, None, None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    x = np.concatenate([workspace_grid(arm, 14).x, near.reshape(-1, 2), np.zeros((1, 2))])
    return arm, _accepted(arm, x)


class TestBatchedSampler:
    """``self_motion_samples_many`` computes all targets at once; per target it is unchanged."""

    N = 7  # samples per manifold: odd, so that samples fall between and on the nodes

    @pytest.mark.parametrize("links", BATCH_ARMS)
    def test_samples_are_the_per_target_references_bit_for_bit(self, links):
        arm, x = _batch_of(links)
        near, owner = sampling._samples_near_many(arm, x, self.N, sampling.SAMPLING_RESOLUTION)
        expected = [np.concatenate(_reference_samples_near(arm, xk, self.N)) for xk in x]
        np.testing.assert_array_equal(
            owner, np.repeat(np.arange(len(x)), [len(e) for e in expected])
        )
        np.testing.assert_array_equal(near, np.concatenate(expected))

    @settings(max_examples=20)
    @given(arms_and_target_batches())
    def test_batch_equals_the_per_target_sampler(self, arm_and_x):
        arm, x = arm_and_x
        q, owner = sampling.self_motion_samples_many(arm, x, self.N)
        per_target = [sampling.self_motion_samples(arm, xk, self.N) for xk in x]
        counts = [self.N * len(s) for s in per_target]
        np.testing.assert_array_equal(owner, np.repeat(np.arange(len(x)), counts))
        # One projection of the batch against one per manifold: each stops when all of its
        # samples are within 1e-13·reach, so they differ by round-off amplified by 1/σ_min
        # (measured ≤ 3.0e-12 on grids and next to critical radii); 1e-10 allowed.
        expected = np.concatenate([np.concatenate(s) for s in per_target])
        np.testing.assert_allclose(q, expected, rtol=0, atol=1e-10)
        # Before the projection, batching changes no bit (blocks and groups are per row).
        near, _ = sampling._samples_near_many(arm, x, self.N, sampling.SAMPLING_RESOLUTION)
        alone = [
            sampling._samples_near_many(arm, xk[None], self.N, sampling.SAMPLING_RESOLUTION)[0]
            for xk in x
        ]
        np.testing.assert_array_equal(near, np.concatenate(alone))
        # And it is the reference's arithmetic.
        reference = [np.concatenate(_reference_samples_near(arm, xk, self.N)) for xk in x]
        np.testing.assert_array_equal(near, np.concatenate(reference))

    def test_block_boundaries_change_nothing(self, monkeypatch):
        arm, x = _batch_of([1.0, 0.7, 0.4])
        near, owner = sampling._samples_near_many(arm, x, self.N, sampling.SAMPLING_RESOLUTION)
        monkeypatch.setattr(sampling, "_CURVES_PER_BLOCK", 6)
        near_small, owner_small = sampling._samples_near_many(
            arm, x, self.N, sampling.SAMPLING_RESOLUTION
        )
        np.testing.assert_array_equal(owner_small, owner)
        np.testing.assert_array_equal(near_small, near)

    def test_batched_inverse_kinematics_is_the_scalar_one(self, rng):
        arm = PlanarArm([0.9, 1.1, 0.6])
        x = rng.uniform(-1.5, 1.5, size=(5, 2))
        q1 = rng.uniform(-4.0, 4.0, size=(5, 301))
        branches = ik3r.ik_3r_branches(arm, x, q1, np.cos(q1), np.sin(q1))
        for k in range(len(x)):
            q, _ = inverse_kinematics_3r(arm, x[k], q1[k])
            for b, (q2, q3) in enumerate(branches):
                np.testing.assert_array_equal(q2[k], q[b, :, 1])
                np.testing.assert_array_equal(q3[k], q[b, :, 2])

    @pytest.mark.parametrize("links", BATCH_ARMS)
    def test_batched_extremum_angles_are_the_scalar_ones(self, links):
        arm, x = _batch_of(links)
        ends, count = ik3r.q1_extremum_angles_many(arm, x)
        for k, xk in enumerate(x):
            extrema = ik3r.extrema_3r(arm, xk, 0)
            expected = np.sort(np.unique(np.round(wrap(extrema[:, 0]), 13)))
            assert count[k] == len(expected)
            np.testing.assert_array_equal(ends[k, : count[k]], expected)
            assert np.all(np.isinf(ends[k, count[k] :]))

    def test_unwrap_is_numpys(self, rng):
        steps = rng.normal(scale=2.0, size=(6, 200))
        # Steps of exactly ±π and 2π: the ambiguous cases of np.unwrap.
        steps[0, ::7], steps[1, ::5], steps[2, ::9] = np.pi, -np.pi, 2 * np.pi
        steps[3] *= 1e-3  # a row without jumps
        p = np.cumsum(steps, axis=1)
        np.testing.assert_array_equal(sampling._unwrap_rows(p), np.unwrap(p, axis=1))

    @pytest.mark.parametrize("n_points", [1, 5, 48])
    def test_resampling_is_resample_polyline(self, rng, n_points):
        poly = np.cumsum(rng.normal(size=(4, 60, 3)), axis=1)
        poly[1, 10:13] = poly[1, 10]  # zero-length segments
        closing = poly[:, 0] + 2 * np.pi * rng.integers(-1, 2, size=(4, 3))
        points = [np.concatenate([poly[..., j], closing[:, j : j + 1]], axis=1) for j in range(3)]
        got = sampling._resample_closed_rows(points, n_points)
        for k in range(len(poly)):
            expected, _ = resample_polyline(poly[k], n_points, closing=closing[k])
            np.testing.assert_array_equal(got[k], expected)

    def test_a_single_extremum_angle_spans_the_whole_circle(self):
        # Only at a critical radius do two extrema merge into one; the arc logic still holds.
        arm = PlanarArm()
        x = np.array([[1.2, 0.3]])
        # Half a turn on, link 1 points at x: links 2 and 3 reach it from there.
        ends = np.array([[np.arctan2(0.3, 1.2) - np.pi, np.inf, np.inf, np.inf]])
        target, slot, start, span = ik3r.feasible_arcs(arm, x, ends, np.array([1]))
        assert target.tolist() == [0] and slot.tolist() == [0]
        assert start.tolist() == [ends[0, 0]] and span.tolist() == [2 * np.pi]

    def test_infeasible_arcs_are_skipped(self):
        # Two extremum angles bound two arcs of q1; links 2 and 3 reach x over one only.
        arm = PlanarArm()
        x = np.array([paper.XD])
        ends, count = ik3r.q1_extremum_angles_many(arm, x)
        assert count.tolist() == [2]
        target, _, _, _ = ik3r.feasible_arcs(arm, x, ends, count)
        assert len(target) == 1

    def test_no_targets(self):
        q, owner = sampling.self_motion_samples_many(PlanarArm(), np.zeros((0, 2)), 4)
        assert q.shape == (0, 3) and owner.shape == (0,)

    @pytest.mark.parametrize(
        "bad, error",
        [
            ([3.5, 0.0], UnreachableTargetError),
            ([0.0, 3.0 * (1 - 1e-13)], UnreachableTargetError),
            ([1.0, 0.0], SingularConfigurationError),
            ([0.0, -1.0 - 0.5 * CRITICAL_MARGIN * 3.0], SingularConfigurationError),
        ],
    )
    def test_the_first_bad_target_raises_as_alone(self, bad, error):
        arm = PlanarArm()
        with pytest.raises(error) as alone:
            sampling.self_motion_samples(arm, bad, 4)
        # Behind a good target, and ahead of a bad one of the other kind.
        other = [1.0, 1e-9] if error is UnreachableTargetError else [4.0, 0.0]
        with pytest.raises(error) as batch:
            sampling.self_motion_samples_many(arm, [paper.XD, bad, other], 4)
        assert str(batch.value) == str(alone.value)

    def test_a_target_just_beyond_the_margin_is_accepted(self):
        arm = PlanarArm()
        x = np.array([[0.0, 1.0 + 1.01 * CRITICAL_MARGIN * arm.reach]])
        q, owner = sampling.self_motion_samples_many(arm, x, 4)
        assert len(q) == 4 and owner.tolist() == [0] * 4

    @pytest.mark.parametrize(
        "links, task",
        [([1.0, 1.0, 1.0, 1.0], "position"), ([1.0, 1.0], "position"), ([1.0, 1.0, 1.0], "pose")],
    )
    def test_arms_outside_the_class_are_refused(self, links, task):
        with pytest.raises(
            ValueError,
            match=r"self_motion_samples_many: implemented for arms with one degree of redundancy",
        ):
            sampling.self_motion_samples_many(PlanarArm(links, task=task), [[1.0, 1.0]], 4)

    @pytest.mark.parametrize(
        "x, n, match",
        [
            ([[1.0, 1.0, 1.0]], 4, "shape"),
            ([[np.nan, 1.0]], 4, "x"),
            ([[1.0, 1.0]], 0, "n_per_manifold"),
        ],
    )
    def test_bad_input(self, x, n, match):
        with pytest.raises(ValueError, match=match):
            sampling.self_motion_samples_many(PlanarArm(), x, n)


def test_boxes_refuse_the_manifolds_of_another_target():
    arm = PlanarArm()
    other = self_motion_manifolds(arm, paper.FIG1_XD)
    with pytest.raises(ValueError, match=r"motion holds the manifolds of x = \[-0.65, 0.35\]"):
        bounding_boxes(arm, paper.XD, motion=other)
    longer = self_motion_manifolds(PlanarArm([1.0, 1.0, 1.2]), paper.XD)
    with pytest.raises(ValueError, match="for links"):
        bounding_boxes(arm, paper.XD, motion=longer)
    with pytest.raises(TypeError, match="motion must be the SelfMotion"):
        bounding_boxes(arm, paper.XD, motion="manifolds")
    own = self_motion_manifolds(arm, paper.XD)
    assert (
        bounding_boxes(arm, paper.XD, motion=own).to_dict()
        == bounding_boxes(arm, paper.XD).to_dict()
    )


class TestSamplePhase:
    """``phase`` moves every sample along its curve; 0 is the default, bit for bit."""

    def test_zero_is_the_default_bit_for_bit(self):
        arm = PlanarArm()
        x = workspace_grid(arm, 12).x
        a, owner_a = self_motion_samples_many(arm, x, 6)
        b, owner_b = self_motion_samples_many(arm, x, 6, phase=0.0)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(owner_a, owner_b)

    def test_a_half_phase_keeps_every_sample_off_the_aligned_links(self):
        # At phase 0 a manifold over an arc of q1 starts on its joint-1 extremum,
        # q3 = 0 or pi exactly (the sampler artefact of Chapter 8's false claims).
        arm = PlanarArm()
        x = workspace_grid(arm, 20).x
        q0, _ = self_motion_samples_many(arm, x, 8)
        q5, owner = self_motion_samples_many(arm, x, 8, phase=0.5)
        on = np.abs(np.sin(q0[:, 2])) < 1e-9
        assert on.sum() > 0
        assert np.all(np.abs(np.sin(q5[:, 2])) > 1e-6)
        np.testing.assert_allclose(arm.fkine(q5), x[owner], atol=1e-12)

    @pytest.mark.parametrize("phase", [-0.1, 1.0, np.nan, "half"])
    def test_a_bad_phase_is_refused(self, phase):
        with pytest.raises(ValueError, match=r"phase must be a number in \[0, 1\)"):
            self_motion_samples(PlanarArm(), paper.XD, 4, phase=phase)
        with pytest.raises(ValueError, match=r"sample_phase must be"):
            SweepSettings(sample_phase=phase)
