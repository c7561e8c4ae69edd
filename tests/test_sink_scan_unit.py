"""Fast unit tests of the sink scan (`fttools.theory.sink_scan`), for ``make mutation``.

Expectations independent of the scan: the sink ranges recorded from the traced
manifolds (``analyse_sinks``, before the scan replaced them; in ``tests/test_sink_scan.py``,
whose slow comparisons on random arms these leave out), the paper's box of joint 1
(§V), and ``S(θ)`` of :func:`sink_exists` on both sides of every end.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import UNEQUAL_LINKS, UNEQUAL_XD
from test_sink_scan import TRACED_PAPER_DEG, TRACED_TOL, TRACED_UNEQUAL_DEG, assert_same_range

from fttools import ControlLaw, PlanarArm, paper
from fttools.theory.sink_scan import scan_sink_range, sink_exists
from fttools.util.circle import AngleSet

ARM = PlanarArm()
UNEQUAL = PlanarArm(UNEQUAL_LINKS)


def _recorded(arcs) -> AngleSet:
    return AngleSet.from_arcs(np.radians(arcs)) if arcs else AngleSet.empty()


@pytest.mark.parametrize(
    "arm, xd, recorded",
    [(ARM, paper.XD, TRACED_PAPER_DEG), (UNEQUAL, UNEQUAL_XD, TRACED_UNEQUAL_DEG)],
    ids=["paper", "unequal"],
)
@pytest.mark.parametrize("joint", [1, 2, 3])
def test_the_traced_ranges_from_a_coarse_scan(arm, xd, recorded, joint):
    # 24 samples (15° apart): the refinement has to find every end; the ends as
    # recorded from the traced manifolds (TRACED_TOL explains the 1e-7 rad).
    sinks = scan_sink_range(arm, xd, joint, samples=24)
    assert_same_range(sinks, _recorded(recorded[joint]), TRACED_TOL)
    assert sinks.is_empty == (not recorded[joint])


def test_the_paper_range_of_joint_one_is_the_complement_of_its_box():
    # §V: B_xd of joint 1 is [-24.30°, 114.30°] (paper.BOX_DEG); the sink range is the
    # rest of the circle, one arc from 114.30° round to -24.30°.
    ((start, end),) = scan_sink_range(ARM, paper.XD, 1).arcs()
    assert np.degrees(start) == pytest.approx(114.30, abs=0.005)  # the paper's 2 decimals
    assert np.degrees(end) == pytest.approx(-24.30, abs=0.005)


@pytest.mark.parametrize("tol", [1e-9, 1e-6])
@pytest.mark.parametrize("joint", [1, 2])
def test_each_end_is_on_the_sink_side_within_tol(tol, joint):
    sinks = scan_sink_range(UNEQUAL, UNEQUAL_XD, joint, tol=tol)
    starts, ends = np.array(sinks.arcs()).T
    assert sink_exists(UNEQUAL, UNEQUAL_XD, joint, np.concatenate([starts, ends])).all()
    outside = np.concatenate([starts - tol, ends + tol])
    assert not sink_exists(UNEQUAL, UNEQUAL_XD, joint, outside).any()
    if tol > 1e-9:  # a coarser tol leaves the ends farther from the change, within tol
        fine = np.array(scan_sink_range(UNEQUAL, UNEQUAL_XD, joint).arcs())
        np.testing.assert_allclose(np.array(sinks.arcs()), fine, rtol=0, atol=tol)


def test_sink_exists_by_hand_and_at_degenerate_angles():
    # Joint 1 at 60° is inside the paper's box (no sink), at 180° outside it.
    assert sink_exists(ARM, paper.XD, 1, np.radians([60.0, 180.0])).tolist() == [False, True]
    # Joint 2 of the equal-link arm at 180° is degenerate (a whole curve stationary):
    # False there, though sinks surround it.
    got = sink_exists(ARM, paper.XD, 2, [np.pi - 1e-3, np.pi, -np.pi + 1e-3])
    assert got.tolist() == [True, False, True]
    assert scan_sink_range(ARM, paper.XD, 2).contains(np.pi)


def test_stretches_the_scan_step_resolves_are_found_and_a_coarse_step_may_miss():
    """Joint 3 of this arm has two stretches 14° wide, symmetric about π (found by a
    search over random arms). Four samples put both inside one scan interval, whose ends
    agree in every sign (the slot is a saddle at both): nothing marks it. The default
    scan finds them, its ends where a dense S(θ) changes (every 1.6e-4 rad)."""
    arm, xd = PlanarArm([1.290585, 0.497409, 0.750176]), [0.320901, 0.830828]
    dense = np.linspace(-np.pi, np.pi, 40_001)
    inside = dense[sink_exists(arm, xd, 3, dense)]
    found = scan_sink_range(arm, xd, 3)
    assert len(found.arcs()) == 2 and found.contains(inside).all()
    step = dense[1] - dense[0]
    for lo, hi in found.arcs():
        assert np.abs(inside - lo).min() < step and np.abs(inside - hi).min() < step
        assert 0.24 < hi - lo < 0.25
    assert scan_sink_range(arm, xd, 3, samples=4).arcs() == []  # the documented limit
    # Twelve samples (30° apart, at ±135° and ±165°) and six (±150°, ±90°, ±30°) put none
    # inside either stretch (150.6° to 164.7° and its mirror): the refinement around the
    # events between them finds both, with the same ends; with six, only the zero band
    # marks the interval. (Eight would not do: ±157.5° lie inside.)
    for samples in (6, 12):
        grid = -np.pi + (np.arange(samples) + 0.5) * (2 * np.pi / samples)
        assert not found.contains(grid).any()
        coarse = scan_sink_range(arm, xd, 3, samples=samples)
        np.testing.assert_allclose(np.array(coarse.arcs()), np.array(found.arcs()), atol=4e-9)


def test_sink_exists_keeps_the_shape_of_the_angles():
    grid = np.radians([[60.0, 180.0], [175.0, -60.0]])
    flat = sink_exists(ARM, paper.XD, 1, grid.reshape(-1))
    got = sink_exists(ARM, paper.XD, 1, grid)
    assert got.shape == (2, 2) and got.reshape(-1).tolist() == flat.tolist()
    one = sink_exists(ARM, paper.XD, 1, np.pi)
    assert one.shape == () and bool(one)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: sink_exists(ARM, paper.XD, 1, [0.1, np.nan]), "angles contains NaN"),
        (lambda: sink_exists(ARM, paper.XD, 1, ["a"]), "angles must be numeric"),
        (lambda: scan_sink_range(ARM, paper.XD, 1, samples=2),
         "samples must be an integer >= 3, got 2"),
        (lambda: scan_sink_range(ARM, paper.XD, 1, zero_band=1.5),
         "zero_band must be a number in [0, 1), got 1.5"),
        (lambda: scan_sink_range(ARM, paper.XD, 1, tol=-1.0),
         "tol must be a positive number, got -1.0"),
        (lambda: scan_sink_range(PlanarArm([1.0, 1.0, 1.0, 1.0]), paper.XD, 1),
         "the sink scan: implemented for the planar 3R positioner"),
        (lambda: scan_sink_range(ARM, paper.XD, 1,
                                 law=ControlLaw(weight=[[2, 0.5, 0], [0.5, 2, 0], [0, 0, 1]])),
         "rest configurations are computed from eqs. (14)-(16), valid for W = I or a diagonal W"),
    ],
)  # fmt: skip
def test_bad_input_names_the_parameter(call, message):
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        call()


def test_a_singular_gap_narrower_than_the_finest_step_is_found():
    # As in test_sink_scan: l₁ ≈ l₂, near θ₂ = π the erroneous rest configurations pass
    # through a singular one; no classified sink for ±1.8e-6 rad.
    arm, xd, joint = PlanarArm([1.477, 1.454, 1.17]), np.array([0.373, -2.188]), 2
    assert not sink_exists(arm, xd, joint, [np.pi]).any()
    sinks = scan_sink_range(arm, xd, joint)
    assert not sinks.contains(np.pi) and sinks.contains([np.pi - 1e-5, np.pi + 1e-5]).all()
    # The gap's ends are bisected too: about ±1.8e-6 rad wide, not a finest step (1.2e-5).
    ((a, b),) = [(a, b) for (a, b) in (~sinks).arcs() if abs(abs(a) - np.pi) < 1e-4]
    assert 1e-6 < np.mod(b - a, 2 * np.pi) < 1e-5


def test_a_range_over_the_whole_circle_is_full():
    sinks = scan_sink_range(PlanarArm([1.41, 1.39, 0.33]), np.array([0.963, -1.839]), 1)
    assert sinks.is_full and sinks.intervals == ((-np.pi, np.pi),)


def test_gain_and_cap_do_not_matter_a_diagonal_weight_does():
    base = scan_sink_range(UNEQUAL, UNEQUAL_XD, 1, samples=90)
    assert scan_sink_range(UNEQUAL, UNEQUAL_XD, 1, samples=90,
                           law=ControlLaw(gain=7.0, max_speed=0.05)) == base  # fmt: skip
    law = ControlLaw(weight=[4.0, 1.0, 0.25])
    weighted = scan_sink_range(UNEQUAL, UNEQUAL_XD, 1, samples=90, law=law)
    assert weighted != base
    # Its ends are still changes of S under that law.
    starts, ends = np.array(weighted.arcs()).T
    assert sink_exists(UNEQUAL, UNEQUAL_XD, 1, np.concatenate([starts, ends]), law=law).all()
    outside = np.concatenate([starts - 1e-9, ends + 1e-9])
    assert not sink_exists(UNEQUAL, UNEQUAL_XD, 1, outside, law=law).any()


@pytest.mark.parametrize("zero_band", [0.0, 0.5])
def test_the_zero_band_only_decides_where_to_look_closer(zero_band):
    got = scan_sink_range(UNEQUAL, UNEQUAL_XD, 2, zero_band=zero_band)
    assert got == scan_sink_range(UNEQUAL, UNEQUAL_XD, 2)


def test_only_one_target():
    with pytest.raises(ValueError, match=r"x_d must have shape \(2,\)"):
        scan_sink_range(ARM, [[1.5, 1.5], [1.0, 1.0]], 1)


# --------------------------------------------------------------------------------------
# The scan's pieces by hand (white-box: each decides only where the scan looks closer or
# how a degenerate angle is probed, which the ranges above rarely show).


def _states(K, **given):
    """States of K angles with one slot each that agree everywhere unless ``given``."""
    from fttools.theory.sink_scan import _States

    base = dict(sink=np.zeros(K, bool), degenerate=np.zeros(K, bool),
                exists=np.ones((K, 1), bool), valid=np.ones((K, 1), bool),
                det_sign=np.ones((K, 1)), trace_sign=-np.ones((K, 1)),
                in_band=np.zeros((K, 1), bool), side=np.ones((K, 1)))  # fmt: skip
    for name, value in given.items():
        base[name] = np.asarray(value, dtype=base[name].dtype).reshape(base[name].shape)
    return _States(**base)


def test_each_event_alone_marks_its_interval():
    from fttools.theory.sink_scan import _events

    # Row r of the pair differs from the reference row in one field only.
    a = _states(1)
    cases = {
        "sink": dict(sink=[True]),
        "degenerate": dict(degenerate=[True]),
        "exists": dict(exists=[False], valid=[False], det_sign=[0.0], trace_sign=[0.0]),
        "valid": dict(valid=[False], det_sign=[0.0], trace_sign=[0.0]),
        "det flips": dict(det_sign=[-1.0]),
        "trace flips where det > 0": dict(trace_sign=[1.0]),
    }
    for name, change in cases.items():
        b = _states(1, **change)
        assert _events(a, b, band=False).tolist() == [True], name
        assert _events(b, a, band=False).tolist() == [True], name
    # A trace flip where det < 0 (a saddle either way) is no event; nor is a flip of
    # the signs of a slot that is not valid at one end.
    saddle = _states(1, det_sign=[-1.0])
    assert not _events(saddle, _states(1, det_sign=[-1.0], trace_sign=[1.0]), band=False)[0]
    half = _states(1, det_sign=[1.0])
    invalid = _states(1, valid=[False], det_sign=[-1.0], exists=[True])
    assert _events(half, invalid, band=False)[0]  # validity differs: an event
    gone = _states(1, valid=[False], exists=[True], det_sign=[-1.0])
    assert not _events(gone, _states(1, valid=[False], exists=[True], det_sign=[1.0]),
                       band=False)[0]  # fmt: skip
    # The zero band flags only with band=True, at either end, row by row.
    same = _states(2)
    banded = _states(2, in_band=[True, False])
    assert _events(same, same, band=True).tolist() == [False, False]
    assert _events(banded, same, band=True).tolist() == [True, False]
    assert _events(same, banded, band=True).tolist() == [True, False]
    assert _events(same, banded, band=False).tolist() == [False, False]
    # With the band, an interval with another event stays flagged.
    flipped = _states(2, det_sign=[1.0, -1.0])
    assert _events(same, flipped, band=True).tolist() == [False, True]


def test_the_sub_intervals_chain_their_ends():
    from fttools.theory.sink_scan import _chain

    # Two intervals cut into three parts: ends (0, 1, 2, 3) and (4, 5, 6, 7).
    left = _states(2, det_sign=[0.0, 4.0])
    inner = _states(4, det_sign=[1.0, 2.0, 5.0, 6.0])
    right = _states(2, det_sign=[3.0, 7.0])
    lo, hi = _chain(left, inner, right)
    assert lo.det_sign[:, 0].tolist() == [0, 1, 2, 4, 5, 6]
    assert hi.det_sign[:, 0].tolist() == [1, 2, 3, 5, 6, 7]
    assert lo.sink.shape == (6,) and lo.exists.shape == (6, 1)


def test_a_degenerate_angle_is_probed_towards_the_other_end():
    """Joint 2 of the paper's arm at π: degenerate, with sinks on both sides (above)."""
    from fttools.model.checked import check_target
    from fttools.theory.sink_scan import _Slices

    slices = _Slices(ARM, check_target(ARM, paper.XD), 2, ControlLaw(), 0.0)
    theta = np.array([np.pi, 0.5])
    assert slices.states(theta).degenerate.tolist() == [True, False]
    assert slices.states(theta).sink.tolist() == [False, False]
    got = slices.sink_at(theta, np.array([np.pi - 0.3, 0.4]))
    assert got.tolist() == [True, False]
