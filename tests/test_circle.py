"""Angles on the circle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from fttools.util.circle import to_degrees, to_radians, wrap


@given(st.floats(-1e4, 1e4))
def test_wrap_lands_in_half_open_interval_and_keeps_the_angle(angle):
    w = float(wrap(angle))
    assert -np.pi < w <= np.pi
    # Same point on the circle: the difference is a multiple of 2π up to round-off, which
    # grows with |angle|: measured ≤ 4.6e-17·max(1, |angle|) in k over 10⁶ angles in ±1e4
    # (≤ 2.3e-13 absolute); 2e-15 is a 44× margin (a wrap off by 2e-10 rad fails anywhere).
    k = (angle - w) / (2 * np.pi)
    assert abs(k - round(k)) <= 2e-15 * max(1.0, abs(angle))


def test_wrap_edges():
    np.testing.assert_array_equal(wrap(np.array([np.pi, -np.pi])), [np.pi, np.pi])


def test_degrees_round_trip():
    np.testing.assert_allclose(
        to_radians(to_degrees([0.1, -2.0, 3.0])), [0.1, -2.0, 3.0], atol=1e-15
    )
    assert float(to_degrees(3 * np.pi, wrapped=False)) == 540.0


# ----------------------------------------------------------------------------- AngleSet
from fttools.util.circle import AngleSet  # noqa: E402

arc_strategy = st.tuples(st.floats(-np.pi, np.pi), st.floats(0.0, 2 * np.pi - 1e-3))


def build(arcs):
    return AngleSet.from_arcs([(a, a + length) for a, length in arcs])


def naive_contains(arcs, angle):
    return any(np.mod(angle - a, 2 * np.pi) <= length + 1e-12 for a, length in arcs)


@given(st.lists(arc_strategy, max_size=4), st.floats(-4.0, 4.0))
def test_union_membership_matches_definition(arcs, angle):
    s = build(arcs)
    d = min((abs(float(wrap(angle - e))) for a, ln in arcs for e in (a, a + ln)), default=1.0)
    assume(d > 1e-9)  # away from arc ends, where closedness and round-off meet
    assert bool(s.contains(angle)) == naive_contains(arcs, angle)


@given(st.lists(arc_strategy, max_size=3), st.lists(arc_strategy, max_size=3), st.floats(-4.0, 4.0))
def test_intersection_and_complement(arcs_a, arcs_b, angle):
    a, b = build(arcs_a), build(arcs_b)
    ends = [e for arcs in (arcs_a, arcs_b) for x, ln in arcs for e in (x, x + ln)]
    assume(all(abs(float(wrap(angle - e))) > 1e-9 for e in ends))
    assert bool((a & b).contains(angle)) == (bool(a.contains(angle)) and bool(b.contains(angle)))
    assert bool((~a).contains(angle)) == (not bool(a.contains(angle)))


@given(st.lists(arc_strategy, max_size=4))
def test_measure_is_bounded_and_complement_adds_up(arcs):
    s = build(arcs)
    assert 0.0 <= s.measure <= 2 * np.pi + 1e-12
    assert s.measure + (~s).measure == pytest.approx(2 * np.pi, abs=1e-9)


def test_wrapping_arc_reports_lo_greater_than_hi():
    s = AngleSet.arc(np.radians(170.0), np.radians(-170.0))
    ((lo, hi),) = s.to_degrees()
    assert lo == pytest.approx(170.0) and hi == pytest.approx(-170.0)
    assert s.contains(np.pi) and s.contains(-np.pi)


def test_full_and_empty():
    assert AngleSet.full().is_full and AngleSet.full().to_degrees() == [(-180.0, 180.0)]
    assert AngleSet.empty().is_empty and not AngleSet.empty().contains(0.0)
    assert (AngleSet.arc(0, 1) | ~AngleSet.arc(0, 1)).is_full


def test_bad_interval():
    with pytest.raises(ValueError, match="within"):
        AngleSet([(0.0, 4.0)])


def test_tolerance_reaches_across_the_seam():
    near_pi = AngleSet.arc(np.radians(170.0), np.radians(179.0))
    assert near_pi.contains(np.radians(-179.5), tol=np.radians(2.0))
    assert not near_pi.contains(np.radians(-179.5), tol=np.radians(1.0))
    assert AngleSet.arc(np.radians(-179.0), np.radians(-170.0)).contains(
        np.radians(179.5), tol=0.05
    )


def test_wrap_never_returns_minus_pi():
    assert float(wrap(np.nextafter(np.pi, 4.0))) > -np.pi
    assert np.all(wrap(np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi])) == np.pi)


# ----------------------------------------------------------------------------- edges
def test_double_precision_for_any_input():
    # float32 input is computed in float64: no single-precision round-off (≈ 1e-7) in the result.
    x32 = np.array([3.0, -2.5, 10.0], dtype=np.float32)
    x64 = x32.astype(np.float64)
    for f in (wrap, to_degrees, to_radians, lambda a: to_degrees(a, wrapped=False)):
        assert f(x32).dtype == np.float64
        np.testing.assert_array_equal(f(x32), f(x64))


def test_to_degrees_wraps_by_default():
    np.testing.assert_allclose(to_degrees([3 * np.pi / 2, -3.0]), [-90.0, -171.887338539247], 1e-14)
    np.testing.assert_allclose(to_degrees(3 * np.pi / 2, wrapped=False), 270.0, rtol=1e-15)


def test_closed_arcs_contain_their_ends_exactly():
    s = AngleSet.arc(0.25, 1.0)
    assert s.contains(np.array([[0.25, 1.0], [0.2, 1.1]])).tolist() == [[True, True], [False] * 2]
    assert AngleSet.arc(0.0, 1.0).contains(0.0) and AngleSet.arc(0.0, 1.0).contains(1.0)


def test_pieces_that_touch_or_nearly_touch_are_merged():
    assert AngleSet([(0.0, 1.0), (1.0, 2.0)]).intervals == ((0.0, 2.0),)
    assert AngleSet([(1.0 + 5e-13, 2.0), (0.0, 1.0)]).intervals == ((0.0, 2.0),)  # < TOLERANCE
    assert len(AngleSet([(0.0, 1.0), (1.0 + 1e-9, 2.0)]).intervals) == 2


def test_bounds_are_checked_with_a_round_off_slack():
    # Up to 1e-12 beyond ±π is round-off and is clamped; more is an error.
    s = AngleSet([(-np.pi - 1e-12, 0.0), (1.0, np.pi + 1e-12)])
    assert s.intervals == ((-np.pi, 0.0), (1.0, np.pi))
    for bad in ((-np.pi - 1e-6, 0.0), (0.0, np.pi + 1e-6), (1.0, 0.5)):
        with pytest.raises(ValueError, match="is not within"):
            AngleSet([bad])


def test_arcs_join_only_the_pieces_that_meet_at_the_seam():
    assert AngleSet.arc(0.0, np.pi).to_degrees() == [(0.0, 180.0)]
    assert AngleSet.arc(-np.pi, 0.0).arcs() == [(np.pi, 0.0)]  # -π is stored, +π reported
    assert AngleSet([(0.0, 0.5), (1.0, 1.5)]).arcs() == [(0.0, 0.5), (1.0, 1.5)]
    assert AngleSet([(0.0, 1.0), (2.0, np.pi)]).arcs() == [(0.0, 1.0), (2.0, np.pi)]
    three = AngleSet([(-np.pi, -2.0), (0.0, 1.0), (2.0, np.pi)])
    assert three.arcs() == [(0.0, 1.0), (2.0, -2.0)]
    assert (~AngleSet([(-np.pi, 0.0)])).to_degrees() == [(0.0, 180.0)]


def test_intersection_of_arcs_that_touch_is_their_common_point():
    point = AngleSet.arc(0.0, 1.0) & AngleSet.arc(1.0, 2.0)
    assert point.intervals == ((1.0, 1.0),) and point.contains(1.0) and point.measure == 0.0


def test_equality_is_by_value_within_1e_9():
    a = AngleSet.arc(0.1, 0.7)
    assert a == AngleSet([(0.1 + 5e-10, 0.7 - 5e-10)])
    assert a != AngleSet([(0.1 + 2e-9, 0.7)]) and a != AngleSet([(0.1, 0.7 + 2e-9)])
    assert a != AngleSet.arc(0.1, 0.7) | AngleSet.arc(2.0, 2.5)  # one piece more
    assert a != (0.1, 0.7) and AngleSet.empty() == AngleSet.empty()
    with pytest.raises(TypeError, match=r"^AngleSet is not hashable$"):
        hash(a)


def test_repr():
    assert repr(AngleSet.empty()) == "AngleSet.empty()"
    assert repr(AngleSet.full()) == "AngleSet.full()"
    two = AngleSet.from_arcs([(np.radians(10.0), np.radians(20.0)), (np.radians(170.0), -3.0)])
    assert repr(two) == "AngleSet([10°, 20°], [170°, -171.9°])"


def test_unique_on_torus():
    from fttools.util.circle import unique_on_torus

    q = np.array([[0.1, np.pi], [0.1, -np.pi], [0.2, 0.0], [0.2 + 2 * np.pi, 1e-10], [0.5, 0.5]])
    kept = unique_on_torus(q)
    np.testing.assert_array_equal(kept, q[[0, 2, 4]])  # the first of each group, in order
    # A coarser tolerance merges rows 0.3 apart, a zero one keeps the 1e-10 step apart.
    np.testing.assert_array_equal(unique_on_torus(q, tol=0.75), q[[0, 2]])
    assert unique_on_torus(q, tol=0.0).shape == (4, 2)
    assert unique_on_torus(q.reshape(5, 1, 2)).shape == (3, 2)
    assert unique_on_torus(np.zeros((0, 3))).shape == (0, 3)
