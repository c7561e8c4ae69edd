"""The reference against the engine where they share an assumption (fttools.reference).

:mod:`fttools.reference` lists what it shares with the engine — the grid, the
sampler's convention, the discretisation and definitions of the measures, the
control law's definition, the singular threshold, the range and arrival
tolerances — and what it computes on its own. Two things here:

1. **The law.** :mod:`tests.test_reference` runs both with the default law only.
   Here with a weight, a gain and a speed cap at once, and the reference with and
   without gain and cap (they only rescale time, §II).
2. **The shared assumptions, varied** where the answer must not depend on them,
   and where it must, the size or direction of the dependence.

Measured on this machine (the grids used below):

* ``W = diag(1, 2, 3)``, ``K_e = 2.5``, ``v_max = 0.3``, reference all on its own:
  counts identical, every measure within 1.4e-14 pp (both arms); reachable ranges
  within 8.6e-13 rad, sink ranges within 2.1e-7 rad of the engine's;
* the reference with and without gain and cap: identical (the same flags; the
  brute-force outcomes do not depend on the time scale);
* sampler phase 1 against 0 (the same configurations in another order): ≤ 1.4e-14 pp;
  the union of phases 0 and ½ with ``C`` configurations is the sampler with ``2C``:
  R100 and Ravg its mean within 1.4e-14 pp; a shift by half a spacing moved Ravg by
  ≤ 1.2 × 100/C (``C = 12``) and ≤ 0.7 × 100/C (``C = 24``), R100 by ≤ 2 × 100/C,
  Rsens by ≤ 7.2 × 100/C — a sensitivity is a difference of extremes over the
  samples: it depends on where they lie, legitimately;
* the singular threshold × 10 and ÷ 10 in the evaluation: every count and measure
  unchanged (no trajectory of these grids comes within 1e-3 of a singularity); in
  the sink scan it moves the ends where a sink runs into a singularity, linearly
  (× 10: 1.14e-3 rad, ÷ 10: 1.1e-4 rad) — an end the engine shares;
* the engine's zero band 0.002, 0.02, 0.2: its sink ranges identical, within
  1.4e-7 rad of the reference's;
* the reference's arrival and rest tolerances × 10 and ÷ 10: every brute-force
  outcome unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import UNEQUAL_LINKS, UNEQUAL_XD

import fttools.reference as ref
from fttools import ControlLaw, Outcome, PlanarArm, paper
from fttools.analysis.grid import workspace_grid
from fttools.analysis.measures import MEASURES
from fttools.analysis.procedure import procedure_flags
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import evaluate_samples
from fttools.analysis.target import analyse_target
from fttools.reference import reference_evaluate, reference_samples, reference_target

COUNTS = ("configurations", "valid", "brute_force", "brute_force_failed")
#: Measured ≤ 1.4e-14 pp with the weighted, capped law (as with the default law): 100×.
TASK_TOL_PP = 1e-12
#: Measured ≤ 8.6e-13 rad with W: 100×.
REACH_TOL_RAD = 1e-10
#: Measured ≤ 2.1e-7 rad with W (≤ 1.5e-7 without): ~5×, the bound of test_reference.
SINK_TOL_RAD = 1e-6
#: The law of the comparisons: every part of it away from its default.
LAW = ControlLaw(gain=2.5, max_speed=0.3, weight=np.diag([1.0, 2.0, 3.0]))
#: Cells (any joint, joints 1–3) of the measures that average over configurations.
AVERAGES = ("R100", "Ravg")


def symmetric_difference(a, b) -> float:
    return ((a & ~b) | (b & ~a)).measure


def assert_agree(a, b, tol_pp, names=MEASURES):
    for name in COUNTS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    for name in names:
        np.testing.assert_array_equal(np.isnan(a[name]), np.isnan(b[name]), err_msg=name)
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=tol_pp, err_msg=name)


@pytest.fixture(scope="module")
def unequal_weighted():
    """The tapered arm (brute force in joint 1's sink range) with :data:`LAW`, both ways."""
    arm = PlanarArm(UNEQUAL_LINKS)
    return (
        arm,
        analyse_target(arm, UNEQUAL_XD, law=LAW),
        reference_target(UNEQUAL_LINKS, UNEQUAL_XD, LAW),
    )


# --------------------------------------------------------------------------- 1. the law
class TestWithWeightGainAndCap:
    def test_targets(self, unequal_weighted):
        _, engine, own = unequal_weighted
        for i in range(3):
            reach = symmetric_difference(own.reachable_sets()[i], engine.reachable[i])
            assert reach <= REACH_TOL_RAD, (i + 1, reach)
            sink = symmetric_difference(own.sink_sets()[i], engine.sink_ranges[i])
            assert sink <= SINK_TOL_RAD, (i + 1, sink)

    def test_tapered_arm_with_brute_force(self, unequal_weighted):
        arm, engine, own = unequal_weighted
        x = workspace_grid(arm).x[[700, 1450]]
        settings = SweepSettings(configs=3, n_points=7, law=LAW)
        fast = evaluate_samples(arm, UNEQUAL_XD, x, engine, settings)
        plain = reference_evaluate(arm, UNEQUAL_XD, x, settings, target=own)
        assert plain["brute_force"].sum() > 0 and plain["brute_force_failed"].sum() > 0
        assert_agree(fast, plain, TASK_TOL_PP)
        # The weight matters here (the paths change): the comparison is not the default's.
        default = evaluate_samples(
            arm,
            UNEQUAL_XD,
            x,
            analyse_target(arm, UNEQUAL_XD),
            SweepSettings(configs=3, n_points=7),
        )
        assert np.nanmax(np.abs(default["Ravg"] - fast["Ravg"])) > 1.0  # measured 5.6 pp

    def test_paper_case(self):
        arm = PlanarArm(paper.LINKS)
        grid = workspace_grid(arm)
        x = grid.x[np.linspace(0, len(grid) - 1, 8).astype(int)]
        settings = SweepSettings(configs=3, n_points=7, law=LAW)
        fast = evaluate_samples(arm, paper.XD, x, analyse_target(arm, paper.XD, law=LAW), settings)
        plain = reference_evaluate(arm, paper.XD, x, settings)
        assert_agree(fast, plain, TASK_TOL_PP)

    def test_gain_and_cap_change_no_outcome_of_the_reference(self, unequal_weighted):
        # §II: K_e and v_max rescale time only. The brute force integrates in time with
        # them (σ = min(K_e, v_max/‖e‖) varies along a motion): outcomes must not move,
        # from a slow law (the time scale 1e3–1e4 s) to LAW's (compared with the engine).
        arm, _, own = unequal_weighted
        x = workspace_grid(arm).x[[700]]
        out = [
            reference_evaluate(
                arm, UNEQUAL_XD, x, SweepSettings(configs=3, n_points=7, law=law), target=own
            )
            for law in (ControlLaw(weight=LAW.weight), ControlLaw(1e-3, 1e-4, LAW.weight))
        ]
        assert out[0]["brute_force_failed"].sum() > 0
        assert_agree(out[0], out[1], 0.0)


# --------------------------------------------------------------------------- 2. shared, varied
@pytest.fixture(scope="module")
def phases(own_paper_target):
    """Reference measures by (configurations per manifold, sampler phase)."""
    arm = PlanarArm(paper.LINKS)
    grid = workspace_grid(arm)
    x = grid.x[np.linspace(0, len(grid) - 1, 5).astype(int)[1:4]]

    def run(configs, phase):
        starts = [np.vstack(reference_samples(paper.LINKS, xi, configs, phase=phase)) for xi in x]
        settings = SweepSettings(configs=configs, n_points=6)
        return reference_evaluate(
            arm, paper.XD, x, settings, target=own_paper_target, configurations=starts
        )

    return {(c, p): run(c, p) for c, p in ((6, 0.0), (6, 0.5), (6, 1.0), (12, 0.0))}


class TestTheSamplersStart:
    """The sampler's start on a manifold is a convention: the measures average over it."""

    def test_a_whole_spacing_is_the_same_sampler(self, phases):
        # Phase 1: the same configurations, the first moved to the end. Measured ≤ 1.4e-14 pp.
        assert_agree(phases[6, 0.0], phases[6, 1.0], TASK_TOL_PP)

    def test_two_half_shifted_samplers_are_the_finer_one(self, phases):
        # Phases 0 and ½ with C configurations interleave into phase 0 with 2C: the finer
        # sampler's averages are their means (one manifold of equal size per sample).
        a, b, fine = phases[6, 0.0], phases[6, 0.5], phases[12, 0.0]
        for name in AVERAGES:
            np.testing.assert_allclose(
                0.5 * (a[name] + b[name]), fine[name], rtol=0, atol=TASK_TOL_PP, err_msg=name
            )
        # A sensitivity is the spread of the extremes: the union spreads at least as far.
        assert np.all(fine["Rsens"] >= np.maximum(a["Rsens"], b["Rsens"]) - TASK_TOL_PP)

    def test_a_half_shift_moves_the_averages_by_a_discretisation_error(self, phases):
        # A shift moves a mean of C fractions r ∈ [0, 1] by at most TV(r)/C (TV the total
        # variation of r around the manifold). Measured ≤ 1.2 × 100/C at C = 12, ≤ 0.7 at
        # C = 24 for Ravg, ≤ 2 configurations for R100: bounds of 4 × 100/C (r rises and
        # falls at most twice per turn here) and 3 configurations.
        a, b = phases[6, 0.0], phases[6, 0.5]
        step = 100.0 / 6
        assert np.nanmax(np.abs(a["Ravg"] - b["Ravg"])) <= 4 * step
        assert np.nanmax(np.abs(a["R100"] - b["R100"])) <= 3 * step + TASK_TOL_PP
        # ... and does move them: the bound is not vacuous.
        assert np.nanmax(np.abs(a["Ravg"] - b["Ravg"])) > 0.0


class TestSharedTolerances:
    def test_singular_threshold_in_the_evaluation(self, own_paper_target, monkeypatch):
        # On a grid away from singularities no trajectory comes within 1e-3 of one:
        # × 10 or ÷ 10 leaves out the same trajectories. Measured: nothing changes.
        arm = PlanarArm(paper.LINKS)
        grid = workspace_grid(arm)
        x = grid.x[np.linspace(0, len(grid) - 1, 6).astype(int)]
        settings = SweepSettings(configs=4, n_points=6)
        base = reference_evaluate(arm, paper.XD, x, settings, target=own_paper_target)
        for factor in (10.0, 0.1):
            monkeypatch.setattr(ref, "SINGULAR_RATIO", 1e-4 * factor)
            varied = reference_evaluate(arm, paper.XD, x, settings, target=own_paper_target)
            assert_agree(base, varied, 0.0)

    def test_singular_threshold_in_the_sink_scan(self, own_unequal_target, monkeypatch):
        # Legitimately dependent: on the tapered arm the sink ranges of joints 1 and 2 end
        # where the erroneous sink runs into a singularity, i.e. where its σ_min/σ_max falls
        # to the threshold, which grows about linearly with the lock angle there. Measured:
        # × 10 shrinks each of those ranges by 1.14e-3 and 7.1e-4 rad, ÷ 10 grows them by
        # 1.1e-4 and 7.1e-5 rad (linear in the threshold); joint 3 has none. The engine
        # shares the threshold, so it shares the ends (test_reference: within 1.5e-7 rad).
        monkeypatch.setattr(ref, "SINGULAR_RATIO", 1e-3)
        varied = reference_target(UNEQUAL_LINKS, UNEQUAL_XD)
        for i, (lo, hi) in enumerate([(3e-4, 3e-3), (2e-4, 2e-3), (0.0, 0.0)]):
            base, fewer = own_unequal_target.sink_sets()[i], varied.sink_sets()[i]
            assert (fewer & ~base).measure <= SINK_TOL_RAD, i + 1  # a subset: only shrinks
            assert lo <= (base & ~fewer).measure <= hi, (i + 1, (base & ~fewer).measure)

    def test_the_engines_zero_band(self, unequal_target, own_unequal_target):
        # The band is the engine's shortcut for classifying a segment from one point; the
        # reference has none. 0.002 … 0.2: identical ranges, within 1.4e-7 rad of the
        # reference's (measured), so within SINK_TOL_RAD.
        arm = PlanarArm(UNEQUAL_LINKS)
        own = own_unequal_target
        for band in (0.002, 0.2):
            varied = analyse_target(arm, UNEQUAL_XD, zero_band=band)
            for i in range(3):
                assert varied.sink_ranges[i] == unequal_target.sink_ranges[i]
                diff = symmetric_difference(own.sink_sets()[i], varied.sink_ranges[i])
                assert diff <= SINK_TOL_RAD, (band, i + 1, diff)

    def test_arrival_and_rest_tolerances(self, unequal_target, monkeypatch):
        # Locks the procedure simulates on this grid — every one that fails, as many that
        # succeed — by the reference, with each of its three stop tolerances × 10 and
        # ÷ 10: the same outcomes, the engine's (measured).
        arm = PlanarArm(UNEQUAL_LINKS)
        x = workspace_grid(arm).x[[700]]
        settings = SweepSettings(configs=3, n_points=7)
        flags = procedure_flags(arm, UNEQUAL_XD, x, unequal_target, settings)
        where = np.nonzero(flags.check)
        reached = flags.outcome[where] == Outcome.CORRECT
        pick = np.r_[np.flatnonzero(~reached), np.flatnonzero(reached)[: (~reached).sum()]]
        locks = [(flags.q[where[0][k], where[1][k]], where[2][k] + 1) for k in pick]

        def outcomes():
            return [ref.reference_reaches(arm, q, UNEQUAL_XD, j) for q, j in locks]

        base = outcomes()
        assert base == reached[pick].tolist() and 0 < sum(base) < len(base)
        for name in ("ARRIVAL_TOL", "REST_SPEED", "REST_AT_TARGET_TOL"):
            for factor in (10.0, 0.1):
                with monkeypatch.context() as m:
                    m.setattr(ref, name, getattr(ref, name) * factor)
                    assert outcomes() == base, (name, factor)
