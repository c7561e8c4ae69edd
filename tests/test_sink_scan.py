"""Sink ranges by a scan of the lock angle (fttools.theory.sink_scan), their closed form (§IV-C)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import UNEQUAL_LINKS, UNEQUAL_XD
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fttools import ControlLaw, PlanarArm, paper
from fttools.analysis.target import analyse_target
from fttools.errors import JointNumberError, UnreachableTargetError
from fttools.model.field import SINGULAR_RCOND
from fttools.model.ik3r import critical_radii
from fttools.model.inverse import gram_inverse
from fttools.theory.sink_scan import DEFAULT_TOL, scan_sink_range, sink_exists
from fttools.theory.sinks import analyse_sinks
from fttools.theory.stationary import _erroneous_3r, erroneous_configurations, rest_configurations
from fttools.util.circle import AngleSet, unique_on_torus, wrap

ARM = PlanarArm()

#: ``analyse_target(arm, xd).to_dict()["sink_range_deg"]`` of the paper's case and of the
#: unequal-link case, recorded before the scan replaced the traced manifolds there
#: (``analyse_sinks(...).sink_range``, fttools at commit 2657b26).
TRACED_PAPER_DEG = {
    1: [[114.29518908748062, -24.295189087480722]],
    2: [[-179.99999974289724, -111.79706946422334], [111.79706946422338, 179.99999942832795]],
    3: [[-179.99999892033134, -111.79706946935603], [111.79706946935599, 179.9999993868938]],
}
TRACED_UNEQUAL_DEG = {
    1: [[-2.6636265843197755, 92.66362658431973], [110.24694075461645, -20.2469407546168]],
    2: [
        [-179.9977461713751, -140.5536364023091],
        [-65.43535258893633, -26.23776986120433],
        [26.23776986120434, 65.43535258893633],
        [140.5536364023091, 179.99774617137507],
    ],
    3: [],
}

#: How far the scan's range ends may lie from the traced ones (radians). The two
#: methods place the ends by different rules of the same definition: where a stationary
#: curve meets one of the target's own solutions (the box ends), the scan leaves out
#: configurations within 1e-9·reach of x_d (the rule of rest_configurations) and the
#: traced classification stops where the vanishing eigenvalue passes
#: −DEGENERACY_TOL·max|λ| (1e-9 relative); both are ~1e-9 from the meeting point times
#: the curve's geometry. Next to a degenerate angle (the equal-link arms at ±180°) the
#: traces stop short by up to 1.9e-8 rad, where the scan closes the range over the point.
#: Measured over 40+ random arms and targets, all joints: largest difference 7.4e-9 rad
#: (regular ends), 1.9e-8 rad (next to a degenerate angle); ~5× allowed.
TRACED_TOL = 1e-7


def _dilate(s: AngleSet, by: float) -> AngleSet:
    if s.is_full or s.is_empty:
        return s
    out = AngleSet.empty()
    for a, b in s.arcs():
        out = out | (
            AngleSet.full() if b - a + 2 * by >= 2 * np.pi else AngleSet.arc(a - by, b + by)
        )
    return out


def _closed_gaps(s: AngleSet, gap: float) -> AngleSet:
    """``s`` with gaps narrower than ``2·gap`` closed (a morphological closing on the circle)."""
    return ~_dilate(~_dilate(s, gap), gap)


def assert_same_range(got: AngleSet, want: AngleSet, tol: float):
    """Equal pieces with ends within ``tol``, after closing gaps narrower than ``2·tol``.

    A gap that narrow is a degenerate angle, a point, which one method may skip and the
    other step round.
    """
    a, b = _closed_gaps(got, tol), _closed_gaps(want, tol)
    assert len(a.intervals) == len(b.intervals), (got, want)
    for (lo, hi), (lo2, hi2) in zip(a.intervals, b.intervals, strict=True):
        assert lo == pytest.approx(lo2, abs=tol) and hi == pytest.approx(hi2, abs=tol), (got, want)


def _from_degrees(arcs) -> AngleSet:
    return AngleSet.from_arcs(np.radians(arcs)) if arcs else AngleSet.empty()


# --------------------------------------------------------------------------- strategies
@st.composite
def arms_and_targets(draw, margin: float = 0.05):
    """A 3R arm with links in [0.3, 1.5] and a target away from the singular radii.

    The target lies at least ``margin × reach`` from the base, from the workspace
    boundaries and from every critical radius (where the stationary curves pinch and
    the tracer needs ever finer steps).
    """
    links = draw(arrays(np.float64, 3, elements=st.floats(0.3, 1.5)))
    arm = PlanarArm(links)
    r = draw(st.floats(0.0, 1.0)) * arm.reach
    assume(r >= margin * arm.reach)
    assume(np.min(np.abs(critical_radii(arm) - r)) >= margin * arm.reach)
    assume(r >= arm.inner_radius + margin * arm.reach)
    phi = draw(st.floats(-np.pi, np.pi))
    return arm, r * np.array([np.cos(phi), np.sin(phi)])


# --------------------------------------------------------------------------- closed form
@given(arms_and_targets(margin=0.0), st.sampled_from([1, 2, 3]),
       arrays(np.float64, 16, elements=st.floats(-np.pi, np.pi)))  # fmt: skip
def test_batched_closed_form_equals_the_scalar_one(arm_xd, joint, angles):
    arm, xd = arm_xd
    assume(np.linalg.norm(xd) > arm.inner_radius + 1e-9 * arm.reach)
    assume(np.linalg.norm(xd) < (1 - 1e-9) * arm.reach)
    found = erroneous_configurations(arm, xd, joint, angles)
    assert found.q.shape == (16, 4, 3) and found.exists.shape == (16, 4)
    for k, theta in enumerate(angles):
        try:
            scalar = np.array([wrap(q) for q in _erroneous_3r(arm, xd, joint - 1, theta)])
            scalar = scalar.reshape(-1, 3)
        except ValueError:
            assert found.degenerate[k]
            continue
        assert not found.degenerate[k]
        batched = found.q[k][found.exists[k]]
        assert np.all(np.isnan(found.q[k][~found.exists[k]]))
        # The same closed forms on arrays: measured ≤ 2.6e-14 over 300 arms × 150 angles
        # (the vectorised sin/cos round differently); 1e-12 allowed.
        assert len(unique_on_torus(batched, 1e-12)) == len(unique_on_torus(scalar, 1e-12))
        for q in batched:
            assert np.min(np.linalg.norm(wrap(scalar - q), axis=-1)) < 1e-12
        # The locked joint is at its angle in every slot.
        np.testing.assert_allclose(wrap(batched[:, joint - 1] - theta), 0.0, atol=1e-12)


@pytest.mark.parametrize("joint", [1, 2, 3])
def test_batched_closed_form_after_filtering_equals_rest_configurations(joint):
    arm, xd = PlanarArm(UNEQUAL_LINKS), UNEQUAL_XD
    angles = np.linspace(-np.pi, np.pi, 97, endpoint=False) + 0.013
    found = erroneous_configurations(arm, xd, joint, angles)
    for k, theta in enumerate(angles):
        want = np.array(
            [p.q for p in rest_configurations(arm, xd, joint, theta) if not p.at_target]
        )
        q = found.q[k][found.exists[k]]
        # The filters of rest_configurations: not at x_d, not singular.
        q = q[np.linalg.norm(arm.fkine(q) - xd, axis=-1) > 1e-9 * arm.reach]
        q = q[gram_inverse(arm.jacob(q), None)[1] >= SINGULAR_RCOND]
        got = unique_on_torus(q)
        assert len(got) == len(want)
        for row in got:  # measured ≤ 1e-15; 1e-12 allowed
            assert np.min(np.linalg.norm(wrap(want - row), axis=-1)) < 1e-12


def test_slots_are_continuous_in_the_angle():
    # Steps of 1e-4 rad: away from folds a slot moves by |dq/dθ|·1e-4 (|dq/dθ| ≲ 30 here,
    # measured max step 2.4e-3); at a fold the root moves like sqrt(Δθ). A slot that
    # swapped roots would jump by ~1 rad.
    angles = np.arange(-np.pi, np.pi, 1e-4) + 3e-5
    for joint in (1, 2, 3):
        found = erroneous_configurations(PlanarArm(UNEQUAL_LINKS), UNEQUAL_XD, joint, angles)
        both = found.exists[1:] & found.exists[:-1]
        jump = np.linalg.norm(wrap(found.q[1:] - found.q[:-1]), axis=-1)[both]
        assert np.max(jump) < 0.05


@pytest.mark.parametrize(
    "links, joint, angle",
    [([1.0, 1.0, 1.0], 2, np.pi), ([1.0, 0.7, 0.7], 3, np.pi), ([0.8, 0.6, 0.6], 1, None)],
)
def test_degenerate_angles_are_flagged_where_the_scalar_form_raises(links, joint, angle):
    arm, xd = PlanarArm(links), np.array([0.9, 0.5])
    if angle is None:
        # Links 2 and 3 equal: (14) is void on the folded branch where (x_d − c)·c = 0,
        # c = l₁[cos θ, sin θ], i.e. |x_d| cos(θ − ∠x_d) = l₁.
        angle = np.arctan2(xd[1], xd[0]) + np.arccos(arm.links[0] / np.linalg.norm(xd))
    with pytest.raises(ValueError, match="degenerate"):
        _erroneous_3r(arm, xd, joint - 1, angle)
    found = erroneous_configurations(arm, xd, joint, np.array([angle, angle + 0.1]))
    assert found.degenerate.tolist() == [True, False]
    assert not found.exists[0].any()
    assert found.exists[1].sum() == len(_erroneous_3r(arm, xd, joint - 1, angle + 0.1))


# --------------------------------------------------------------------------- the scan
@settings(max_examples=3)
@given(arms_and_targets())
def test_scan_equals_the_traced_manifolds_on_random_arms(arm_xd):
    arm, xd = arm_xd
    for joint in (1, 2, 3):
        traced = analyse_sinks(arm, xd, joint).sink_range
        assert_same_range(scan_sink_range(arm, xd, joint), traced, TRACED_TOL)


@pytest.mark.parametrize(
    "links, xd, recorded",
    [(paper.LINKS, paper.XD, TRACED_PAPER_DEG), (UNEQUAL_LINKS, UNEQUAL_XD, TRACED_UNEQUAL_DEG)],
    ids=["paper", "unequal"],
)
def test_target_analysis_keeps_the_recorded_sink_ranges(links, xd, recorded):
    target = analyse_target(PlanarArm(links), xd)
    for joint, arcs in recorded.items():
        assert_same_range(target.sink_ranges[joint - 1], _from_degrees(arcs), TRACED_TOL)
    # The paper's joint-1 range is the complement of the box, by the at-target rule:
    # measured 3.1e-9 rad outside it at both ends, 1e-8 allowed.
    if links is paper.LINKS:
        box = target.reachable[0]
        assert (box & target.sink_ranges[0]).is_empty
        ((lo, hi),) = box.intervals
        ((start, end),) = target.sink_ranges[0].arcs()
        assert start == pytest.approx(hi, abs=1e-8) and end == pytest.approx(lo, abs=1e-8)


@pytest.mark.parametrize("links, xd", [(paper.LINKS, paper.XD), (UNEQUAL_LINKS, UNEQUAL_XD)])
@pytest.mark.parametrize("tol", [DEFAULT_TOL, 1e-6])
def test_ends_are_located_to_the_tolerance(links, xd, tol):
    arm = PlanarArm(links)
    for joint in (1, 2):
        sinks = scan_sink_range(arm, xd, joint, tol=tol)
        assert not sinks.is_empty
        for start, end in sinks.arcs():
            # Each end is on the sink side, within tol of the change of S.
            inside = sink_exists(arm, xd, joint, [start, end])
            outside = sink_exists(arm, xd, joint, [start - tol, end + tol])
            assert inside.all() and not outside.any()


def test_a_singular_gap_narrower_than_the_finest_step_is_found():
    # l₁ ≈ l₂: near θ₂ = π joint 3 comes within 0.023 of the base and the erroneous rest
    # configurations pass through a singular one: no classified sink for ±1.8e-6 rad.
    arm, xd, joint = PlanarArm([1.477, 1.454, 1.17]), np.array([0.373, -2.188]), 2
    assert sink_exists(arm, xd, joint, [np.pi - 1e-5, np.pi + 1e-5]).all()
    assert not sink_exists(arm, xd, joint, [np.pi]).any()
    sinks = scan_sink_range(arm, xd, joint)
    assert not sinks.contains(np.pi) and sinks.contains([np.pi - 1e-5, np.pi + 1e-5]).all()


def test_a_range_over_the_whole_circle_is_full():
    arm, xd = PlanarArm([1.41, 1.39, 0.33]), np.array([0.963, -1.839])
    sinks = scan_sink_range(arm, xd, 1)
    assert sinks.is_full and sinks.intervals == ((-np.pi, np.pi),)
    assert_same_range(sinks, analyse_sinks(arm, xd, 1).sink_range, TRACED_TOL)


def test_degenerate_angles_are_skipped():
    # The unit arm's joints 2 and 3 have a degenerate angle at 180°, inside the range.
    for joint in (2, 3):
        assert scan_sink_range(ARM, paper.XD, joint).contains(np.pi)


@pytest.mark.parametrize("samples", [24, 90, 2880])
def test_the_result_does_not_depend_on_the_scan_step(samples):
    # The refinement finds the structure even from a 15° scan.
    for joint in (1, 2):
        coarse = scan_sink_range(PlanarArm(UNEQUAL_LINKS), UNEQUAL_XD, joint, samples=samples)
        assert_same_range(
            coarse, scan_sink_range(PlanarArm(UNEQUAL_LINKS), UNEQUAL_XD, joint), 2 * DEFAULT_TOL
        )


@pytest.mark.parametrize("zero_band", [0.0, 0.2, 0.5])
def test_the_zero_band_only_decides_where_to_look_closer(zero_band):
    arm, xd = PlanarArm(UNEQUAL_LINKS), UNEQUAL_XD
    for joint in (1, 2):
        assert scan_sink_range(arm, xd, joint, zero_band=zero_band) == scan_sink_range(
            arm, xd, joint
        )


def test_gain_and_cap_do_not_change_the_range_but_a_diagonal_weight_does():
    arm, xd = PlanarArm(UNEQUAL_LINKS), UNEQUAL_XD
    base = scan_sink_range(arm, xd, 1)
    assert scan_sink_range(arm, xd, 1, law=ControlLaw(gain=7.0, max_speed=0.05)) == base
    law = ControlLaw(weight=np.diag([4.0, 1.0, 0.25]))
    weighted = scan_sink_range(arm, xd, 1, law=law)
    assert weighted != base
    assert_same_range(weighted, analyse_sinks(arm, xd, 1, law=law).sink_range, TRACED_TOL)


def test_analyse_target_accepts_an_executor(paper_target):
    with ThreadPoolExecutor(2) as pool:
        target = analyse_target(ARM, paper.XD, executor=pool)
    for a, b in zip(target.sink_ranges, paper_target.sink_ranges, strict=True):
        assert a == b


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"joint": 4}, JointNumberError, "out of range"),
        ({"joint": 0}, JointNumberError, "out of range"),
        ({"xd": [2.5, 2.5]}, UnreachableTargetError, "out of reach"),
        ({"arm": PlanarArm([1, 1, 1, 1])}, ValueError, "planar 3R"),
        ({"arm": PlanarArm([1, 1, 1], task="pose"), "xd": [1.0, 1.0, 0.0]}, ValueError, "3R"),
        ({"zero_band": 1.5}, ValueError, "zero_band"),
        ({"samples": 2.5}, ValueError, "samples"),
        ({"samples": 2}, ValueError, "samples"),
        ({"tol": -1e-9}, ValueError, "tol"),
        ({"law": ControlLaw(weight=[[2, 0.5, 0], [0.5, 1, 0.3], [0, 0.3, 1.5]])}, ValueError,
         "diagonal"),
    ],
)  # fmt: skip
def test_bad_input(kwargs, error, match):
    args = {"arm": ARM, "xd": paper.XD, "joint": 1} | kwargs
    with pytest.raises(error, match=match):
        scan_sink_range(args.pop("arm"), args.pop("xd"), args.pop("joint"), **args)


@pytest.mark.parametrize(
    "args, error, match",
    [
        ((ARM, paper.XD, 5, [0.1]), JointNumberError, "out of range"),
        ((ARM, [0.0, 3.5], 1, [0.1]), UnreachableTargetError, "out of reach"),
        ((ARM, paper.XD, 1, [np.nan]), ValueError, "NaN"),
        ((PlanarArm([1, 1]), [1.0, 0.5], 1, [0.1]), ValueError, "planar 3R"),
    ],
)
def test_bad_input_of_the_closed_form(args, error, match):
    with pytest.raises(error, match=match):
        erroneous_configurations(*args)
    with pytest.raises(error, match=match):
        sink_exists(*args)


def test_a_target_at_the_base_is_refused_as_by_the_traced_manifolds():
    # Neither method is validated there (the traces wander without closing): the sweep's
    # analysis of x_d refuses it with the traced manifolds' message.
    from fttools.analysis.target import analyse_target

    for call in (
        lambda: scan_sink_range(PlanarArm(), [0.0, 0.0], 1),
        lambda: analyse_target(PlanarArm(), [1e-6, 0.0]),
    ):
        with pytest.raises(ValueError, match="base of the arm"):
            call()
