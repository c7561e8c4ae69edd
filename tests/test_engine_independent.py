"""The engine's workspace sweep checked by independent means, not against its own old output.

Two checks, neither of which reads a recorded result of the engine:

1. **The full default sweep against the reference.** The paper's Fig. 4 sweep
   (2032 samples, ``SweepSettings()``), per sample, against
   :func:`fttools.reference.reference_evaluate` — its own sampler, target,
   integrators and measure arithmetic (what it shares with the engine is listed in
   :mod:`fttools.reference`) — on a seeded random subset of the samples. The paper
   states no value of a measure (only the grid's 2032 samples and the bounds of
   ``B_xd``, checked in ``test_selfmotion`` and ``test_reference``), so this is
   the check of the numbers themselves.
2. **The F side by brute force.** On small grids of the unit arm (no reachable lock
   in a sink range: F is the guarantee of §IV-C alone) and of the tapered arm (the
   procedure simulates in joint 1's sink range), every lock at every point of every
   trajectory is simulated; the F measures recomputed by hand from the simulations
   must be the sweep's, but for the known false claims — locks the guarantee calls
   converging where the failed arm runs into a singularity, all of joint 3 locked
   at ``q₃ = 0`` or ``180°`` exactly, where links 2 and 3 are aligned — which are
   counted, characterised and bounded. Some of the simulations, and every false
   claim, are confirmed by the reference's LSODA integration.

Measured on this machine:

* full sweep, 40 random samples against the reference: counts identical; of the
  960 measure cells, 958 within 5.7e-14 pp and 2 (Ravg of one sample, any joint and
  joint 3) by 0.0417 pp, one point of 2448: a point 1.3e-7 rad from the end of joint
  3's reachable range, on a path that starts 4.7e-7 rad from the engine's (the two
  samplers' polylines, see ``test_reference``);
* the seeded subset used here (6 samples, 137 … 1747): counts identical, every cell
  within 4.3e-14 pp;
* brute force, 88 + 88 samples (grids of 12, 4 configurations, 7 points): no false
  unreachable; false claims 42 (unit arm) and 14 (tapered arm), every one of joint 3
  at ``q₃ ∈ {0, ±180°}`` ending singular; every other simulation agrees with the
  sweep's flags; the hand-made measures equal the sweep's within 1.4e-14 pp.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import UNEQUAL_LINKS, UNEQUAL_XD

from fttools import Outcome, PlanarArm, paper, simulate_motion
from fttools.analysis.grid import workspace_grid
from fttools.analysis.measures import MEASURES
from fttools.analysis.procedure import procedure_flags
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import sweep
from fttools.reference import reference_evaluate, reference_reaches, reference_target

#: Samples of the full sweep compared with the reference (about 3 s each), drawn by
#: :data:`SEED`.
SUBSET = 6
SEED = 26
#: Same flags, same weights summed in another order: measured ≤ 5.7e-14 pp (reference)
#: and ≤ 1.4e-14 pp (by hand); ~20×.
SUM_TOL_PP = 1e-12
#: Cells (sample, measure, case) of the subset allowed to differ by more: measured 2 of
#: 960 over 40 samples (one flipped point), 0 of the subset. A point flips only within
#: the samplers' ~1e-4 rad of a range end.
FLIPPED_CELLS = 4
#: How far such a cell may be off: two flipped points (measured one).
FLIPPED_POINTS = 2
#: The small grids of the brute force: (points per side, configurations, points).
SMALL = (12, 4, 7)
#: False claims of the brute force, measured 42 (unit arm) and 14 (tapered arm): all of
#: joint 3 at q₃ = 0 or 180° exactly. Bounds ~1.5× (a different rounding of a sample
#: onto q₃ = 0 may add a trajectory's points, never a claim of another kind).
FALSE_CLAIMS = {"paper": 64, "unequal": 21}
#: How close to q₃ = 0 or 180° a false claim lies, |sin q₃|: measured ≤ 5.0e-7 (most
#: ≤ 3e-14, a few on trajectories that leave q₃ = 0 slowly); 20×.
Q3_ALIGNED = 1e-5
#: Simulations confirmed by the reference's LSODA per case and kind (false claims, other
#: reachable locks that reach x_d, those that do not), drawn by :data:`SEED`.
CONFIRMED = 6


# --------------------------------------------------------------------------- 1. vs reference
@pytest.fixture(scope="module")
def full_sweep(paper_target):
    return sweep(PlanarArm(), paper.XD, target=paper_target)


@pytest.fixture(scope="module")
def subset(full_sweep):
    """The reference's measures on a seeded subset of the full sweep's samples."""
    pick = np.sort(np.random.default_rng(SEED).choice(len(full_sweep.grid), SUBSET, False))
    own = reference_target(paper.LINKS, paper.XD)
    out = reference_evaluate(
        PlanarArm(), paper.XD, full_sweep.grid.x[pick], full_sweep.settings, target=own
    )
    return pick, out


def test_the_full_sweep_is_the_papers_grid(full_sweep):
    assert len(full_sweep.grid) == paper.GRID_SAMPLES
    assert full_sweep.settings == SweepSettings()


def test_full_sweep_per_sample_against_the_reference(full_sweep, subset):
    pick, plain = subset
    for name in ("configurations", "valid", "brute_force"):
        np.testing.assert_array_equal(plain[name], full_sweep.counts[name][pick], err_msg=name)
    points = full_sweep.settings.n_points
    valid = plain["valid"][:, None].astype(float)
    # What one flipped point (weight 1/(points − 1) on one configuration) can move.
    one_point = {
        "100": 100.0 / valid,  # a configuration in or out
        "avg": 100.0 / (valid * (points - 1)),
        "sens": np.full(valid.shape, 100.0 / (points - 1)),
    }
    flipped = 0
    for name in MEASURES:
        fast = np.stack([full_sweep.measure(name, c)[pick] for c in full_sweep.cases], -1)
        np.testing.assert_array_equal(np.isnan(fast), np.isnan(plain[name]), err_msg=name)
        diff = np.abs(np.nan_to_num(fast) - np.nan_to_num(plain[name]))
        off = diff > SUM_TOL_PP
        flipped += int(off.sum())
        bound = np.broadcast_to(FLIPPED_POINTS * one_point[name[1:]], diff.shape)
        assert np.all(diff[off] <= bound[off]), (name, diff[off].tolist())
    assert flipped <= FLIPPED_CELLS, flipped


# --------------------------------------------------------------------------- 2. brute force
def trapezoid(points):
    w = np.r_[0.5, np.ones(points - 2), 0.5]
    return w / w.sum()


def by_hand(owner, n_samples, reach, converge, points):
    """The six measures (reachable base, task length) of per-point flags, per sample and case."""
    w = trapezoid(points)
    out = {name: np.full((n_samples, reach.shape[-1] + 1), np.nan) for name in MEASURES}
    for c in range(reach.shape[-1] + 1):
        r_flags = reach.all(-1) if c == 0 else reach[..., c - 1]
        f_flags = converge.all(-1) if c == 0 else converge[..., c - 1]
        r, f = r_flags @ w, f_flags @ w
        r_full, f_full = r_flags.all(-1), f_flags.all(-1)
        for k in range(n_samples):
            rows = owner == k
            if not rows.any():
                continue
            rk, fk = r[rows], f[rows]
            out["R100"][k, c] = 100 * r_full[rows].mean()
            out["Ravg"][k, c] = 100 * rk.mean()
            out["Rsens"][k, c] = 100 * (rk.max() - rk.min())
            full = r_full[rows]
            if full.any():
                out["F100"][k, c] = 100 * f_full[rows][full].mean()
            some = rk > 0
            if some.any():
                ratio = np.minimum(fk[some] / rk[some], 1.0)
                out["Favg"][k, c] = 100 * ratio.mean()
                out["Fsens"][k, c] = 100 * (ratio.max() - ratio.min())
    return out


@pytest.fixture(scope="module", params=["paper", "unequal"])
def brute_force(request, paper_target, unequal_target):
    links, xd, target = {
        "paper": (paper.LINKS, paper.XD, paper_target),
        "unequal": (UNEQUAL_LINKS, UNEQUAL_XD, unequal_target),
    }[request.param]
    arm = PlanarArm(links)
    size, configs, points = SMALL
    grid = workspace_grid(arm, size)
    settings = SweepSettings(configs=configs, n_points=points)
    result = sweep(arm, xd, grid=grid, settings=settings, target=target)
    flags = procedure_flags(arm, xd, grid.x, target, settings)
    success = np.zeros(flags.reach.shape, dtype=bool)
    for i in range(arm.n):  # every lock, at every point, of every joint
        res = simulate_motion(arm, flags.q.reshape(-1, arm.n), xd, failed=i + 1, unreachable="stop")
        success[..., i] = (res.outcome == Outcome.CORRECT).reshape(flags.q.shape[:2])
    return request.param, arm, xd, grid, result, flags, success


def test_the_sweeps_F_is_the_simulations_but_for_false_claims(brute_force):
    case, _, _, grid, result, flags, success = brute_force
    reach, converge = flags.reach, flags.converge
    # No lock the range test calls unreachable reaches x_d, none it simulated disagrees.
    assert not np.any(~reach & success)
    assert not np.any(flags.check & (converge != success))
    false_claim = converge & ~success
    assert false_claim.sum() <= FALSE_CLAIMS[case], int(false_claim.sum())
    assert np.all(false_claim[..., :2] == 0), "a false claim not of joint 3"
    q3 = flags.q[..., 2][false_claim[..., 2]]
    assert np.all(np.abs(np.sin(q3)) <= Q3_ALIGNED), "a false claim away from q3 = 0, 180°"
    # The measures by hand: from the sweep's flags they are the sweep's; from the
    # simulations they differ only in samples holding a false claim.
    n = len(grid)
    claimed = by_hand(flags.owner, n, reach, converge, flags.q.shape[1])
    simulated = by_hand(flags.owner, n, reach, reach & success, flags.q.shape[1])
    holding = np.bincount(flags.owner[false_claim.any(axis=(1, 2))], minlength=n) > 0
    for name in MEASURES:
        ours = np.stack([result.measure(name, c) for c in result.cases], -1)
        np.testing.assert_allclose(claimed[name], ours, rtol=0, atol=SUM_TOL_PP, err_msg=name)
        np.testing.assert_allclose(
            simulated[name][~holding], ours[~holding], rtol=0, atol=SUM_TOL_PP, err_msg=name
        )
    if case == "unequal":
        assert result.counts["brute_force"].sum() > 0 and (reach & ~success).any()


def test_the_simulations_by_an_independent_integrator(brute_force):
    _, arm, xd, _, _, flags, success = brute_force
    rng = np.random.default_rng(SEED)
    false_claim = flags.converge & ~success
    rows = []
    for mask in (false_claim, flags.reach & success, flags.reach & ~success & ~false_claim):
        found = np.argwhere(mask)
        rows.append(found[rng.choice(len(found), min(CONFIRMED, len(found)), False)])
    for t, p, j in np.concatenate(rows):
        assert reference_reaches(arm, flags.q[t, p], xd, j + 1) == success[t, p, j], (t, p, j)
