"""How long a failed arm takes: simulated times, their prediction, and measures within a budget."""

from __future__ import annotations

import numpy as np
import pytest

from fttools import ControlLaw, Outcome, PlanarArm, simulate_motion
from fttools.analysis.grid import workspace_grid
from fttools.analysis.procedure import budget_decisions, procedure_flags
from fttools.analysis.sequence import analyse_sequence
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import evaluate_samples, sweep
from fttools.analysis.target import analyse_target
from fttools.model.inverse import generalized_inverse
from fttools.theory.convergence import slowest_eigenvalues
from fttools.theory.healthy import healthy_motion
from fttools.theory.options import MotionOptions
from fttools.theory.reachable import target_reachable
from fttools.theory.sampling import self_motion_samples_many
from fttools.theory.timing import (
    PREDICTION_RANGE,
    post_failure_solutions,
    predicted_time_to_converge,
)

TAPERED = PlanarArm([1.0, 0.7, 0.4])
XD = np.array([0.735, 0.735])


def _locks(arm, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 3))
    locked = np.zeros((n, 3), dtype=bool)
    locked[np.arange(n), rng.integers(0, 3, n)] = True
    return q, locked


@pytest.mark.parametrize("joint", [1, 2, 3])
def test_post_failure_solutions_reach_xd_with_the_locked_angle(joint):
    q, _ = _locks(TAPERED, 200, joint)
    sols, ok = post_failure_solutions(TAPERED, q, XD, joint)
    assert ok.any(axis=-1).mean() > 0.1
    # Solutions exist exactly where the failed arm's annulus holds x_d (closed form, §III).
    np.testing.assert_array_equal(ok.any(axis=-1), target_reachable(TAPERED, q, XD, joint))
    np.testing.assert_allclose(
        TAPERED.fkine(sols[ok]), np.broadcast_to(XD, (ok.sum(), 2)), atol=1e-12
    )
    locked_angles = np.broadcast_to(q[:, None, joint - 1], ok.shape)[ok]
    np.testing.assert_allclose(sols[ok][:, joint - 1], locked_angles, atol=0)


def test_the_slowest_rate_at_xd_is_one_minus_the_locked_share():
    """At x_d the error moves by ė = −K (I − j_l g_lᵀ) e: eigenvalues 1 and 1 − g_lᵀ j_l."""
    q, locked = _locks(TAPERED, 100, 1)
    sols, ok = post_failure_solutions(TAPERED, q, XD, locked)
    s = sols[:, 0][ok[:, 0]]
    lk = locked[ok[:, 0]]
    lam = slowest_eigenvalues(TAPERED, s, XD, lk)
    J = TAPERED.jacob(s)
    G = generalized_inverse(J)
    lock = np.argmax(lk, axis=-1)
    rows = np.arange(len(s))
    share = np.einsum("ra,ra->r", G[rows, lock, :], J[rows, :, lock])
    good = np.isfinite(lam)
    np.testing.assert_allclose(lam[good], -np.minimum(1.0, 1.0 - share[good]), atol=1e-7)


@pytest.mark.parametrize(
    "law, seed",
    [
        (None, 11),
        (ControlLaw(max_speed=0.3), 12),
        (ControlLaw(weight=np.diag([1.0, 2.0, 3.0])), 13),
    ],
)
def test_predicted_times_bracket_the_simulated_ones(law, seed):
    """Within PREDICTION_RANGE on locks the calibration did not see."""
    q, locked = _locks(TAPERED, 1500, seed)
    res = simulate_motion(TAPERED, q, XD, failed=locked, law=law, unreachable="stop")
    correct = res.outcome == Outcome.CORRECT
    low, high = predicted_time_to_converge(TAPERED, q, XD, locked, law=law)
    t = res.time_to_converge[correct]
    assert np.all(np.isfinite(low[correct]))
    assert np.all(t >= PREDICTION_RANGE[0] * low[correct])
    assert np.all(t <= PREDICTION_RANGE[1] * high[correct])


def test_times_to_converge_from_both_engines_and_the_certificate():
    q, locked = _locks(TAPERED, 400, 21)
    res = simulate_motion(TAPERED, q, XD, failed=locked, unreachable="stop")
    correct = res.outcome == Outcome.CORRECT
    assert np.all(np.isfinite(res.time_to_converge[correct]))
    assert np.all(np.isnan(res.time_to_converge[~correct]))
    assert np.all(res.slowest_eigenvalue[correct] < 0)
    plain = simulate_motion(
        TAPERED, q[:60], XD, failed=locked[:60], unreachable="stop", record=True
    )
    both = correct[:60]
    np.testing.assert_allclose(
        plain.time_to_converge[both], res.time_to_converge[:60][both], rtol=1e-6
    )
    fast = simulate_motion(TAPERED, q, XD, failed=locked, unreachable="stop", certify=True)
    ratio = fast.time_to_converge[correct] / res.time_to_converge[correct]
    assert np.all((ratio > 0.95) & (ratio < 1.3))  # the linearised tail overestimates a little
    early = simulate_motion(TAPERED, q, XD, failed=locked, unreachable="stop", arrival_tol=1e-3)
    assert np.all(early.time_to_converge[correct] < res.time_to_converge[correct])
    capped = simulate_motion(
        TAPERED, q, XD, failed=locked, unreachable="stop", law=ControlLaw(max_speed=0.1)
    )
    both = correct & (capped.outcome == Outcome.CORRECT)
    assert np.all(capped.time_to_converge[both] >= res.time_to_converge[both] - 1e-6)


@pytest.fixture(scope="module")
def tapered_target():
    return analyse_target(TAPERED, XD)


#: The budgeted measures against their direct recomputation below: both are sums of at
#: most n_points weights (multiples of 1/16 here) times 100, so they agree to round-off;
#: measured 0.0 difference. 1e-9 percent leaves round-off room and misses no lock (one lock
#: moves a measure by at least 100/16/configurations ≈ 0.4 percent).
MEASURE_TOL = 1e-9
#: The initial positions, configurations per manifold and points of the direct check.
DIRECT_X = np.array([[-1.0, 0.6], [0.9, -0.9], [0.2, 1.5]])
DIRECT = {"configs": 4, "n_points": 9}


@pytest.fixture(scope="module")
def direct_times():
    """Per lock along the nominal trajectories: reachable (closed form) and the simulated time.

    Built from the public pieces, not from the procedure: the samples, the healthy
    motion, the annulus of §III per lock, and one plain simulation (no certificate,
    no prediction) per reachable lock; ``inf`` where it does not reach x_d.
    """
    return _direct_times()


def _direct_times(arrival_tol=None):
    """:func:`direct_times`, the time to ``arrival_tol`` (absolute; default the simulation's)."""
    q0, owner = self_motion_samples_many(TAPERED, DIRECT_X, DIRECT["configs"])
    nominal = healthy_motion(
        TAPERED, q0, np.broadcast_to(XD, (len(q0), 2)), n_points=DIRECT["n_points"]
    )
    assert not nominal.singular.any()
    q = nominal.q
    reach = np.stack([target_reachable(TAPERED, q, XD, i + 1) for i in range(3)], axis=-1)
    t = np.full(q.shape, np.inf)
    for i in range(3):
        where = np.nonzero(reach[..., i])
        res = simulate_motion(
            TAPERED, q[where], XD, failed=i + 1, unreachable="stop", arrival_tol=arrival_tol
        )
        reached = res.outcome == Outcome.CORRECT
        t[where[0], where[1], i] = np.where(reached, res.time_to_converge, np.inf)
    return owner, reach, t


def _by_hand(owner, reach, achieved, base):
    """F100 and Favg per sample and case (any joint, 1, 2, 3), written out from §V."""
    P = reach.shape[1]
    w = np.r_[0.5, np.ones(P - 2), 0.5] / (P - 1)  # trapezoid, evenly spaced points

    def cases(f):  # the arbitrary joint (every joint must hold), then joints 1, 2, 3
        return np.concatenate([f.all(axis=-1, keepdims=True), f], axis=-1)

    r, c = cases(reach), cases(achieved)
    rf, cf = np.einsum("p,mpc->mc", w, r), np.einsum("p,mpc->mc", w, c)
    rfull, cfull = r.all(axis=1), c.all(axis=1)
    f100, favg = [], []
    for s in range(owner.max() + 1):
        mine = owner == s
        if base == "trajectory":
            f100.append(cfull[mine].mean(axis=0))
            favg.append(cf[mine].mean(axis=0))
        else:  # relative to the reachable portion, over the configurations that have one
            full, some = rfull[mine], rf[mine] > 0
            ratio = np.where(some, cf[mine] / np.where(some, rf[mine], 1.0), 0.0)
            with np.errstate(invalid="ignore"):  # none reachable all along: NaN, undefined
                f100.append((cfull[mine] & full).sum(axis=0) / full.sum(axis=0))
                favg.append((ratio * some).sum(axis=0) / some.sum(axis=0))
    return {"F100": 100 * np.array(f100), "Favg": 100 * np.array(favg)}


@pytest.mark.parametrize("base", ["trajectory", "reachable"])
@pytest.mark.parametrize("budget", [10.0, 20.0, 50.0, 200.0])
def test_budgeted_measures_are_those_of_a_direct_simulation(
    tapered_target, direct_times, budget, base
):
    """F(T) counts a lock where a plain simulation reaches x_d within T, and nowhere else."""
    owner, reach, t = direct_times
    settings = SweepSettings(**DIRECT, convergence_base=base, time_budget=budget)
    timed = evaluate_samples(TAPERED, XD, DIRECT_X, tapered_target, settings)
    hand = _by_hand(owner, reach, reach & (t <= budget), base)
    eventual = _by_hand(owner, reach, reach & np.isfinite(t), base)
    for name in ("F100", "Favg"):
        np.testing.assert_allclose(timed[name], hand[name], rtol=0, atol=MEASURE_TOL)
    # The budget binds here: without the comparison to T the measure would be F(∞).
    assert np.any(hand["Favg"] < eventual["Favg"] - 1.0)


@pytest.mark.parametrize("budget", [10.0, 200.0])
def test_every_guaranteed_lock_is_simulated_under_a_budget(tapered_target, budget):
    """No lock is decided by the predicted time: every one outside the sink ranges is simulated."""
    settings = SweepSettings(**DIRECT, time_budget=budget)
    timed = evaluate_samples(TAPERED, XD, DIRECT_X, tapered_target, settings)
    flags = procedure_flags(TAPERED, XD, DIRECT_X, tapered_target, SweepSettings(**DIRECT))
    np.testing.assert_array_equal(
        timed["time_checks"], flags.per_sample(flags.reach & ~flags.check)
    )
    np.testing.assert_array_equal(timed["brute_force"], flags.per_sample(flags.check))


def test_a_budget_longer_than_every_motion_gives_the_eventual_measures(tapered_target):
    grid = workspace_grid(TAPERED, 12)
    base = {"configs": 6, "n_points": 9, "convergence_base": "trajectory"}
    eventual = sweep(TAPERED, XD, grid=grid, target=tapered_target, **base)
    timed = sweep(TAPERED, XD, grid=grid, target=tapered_target, time_budget=1e6, **base)
    for name in ("F100", "Favg"):
        np.testing.assert_array_equal(timed.measure(name), eventual.measure(name))


@pytest.mark.parametrize("budget", [10.0, 60.0])
def test_budget_decisions_are_those_of_a_full_simulation(budget):
    """Decided from a cheap simulation (stopped at rest, extrapolated), as the motion
    followed all the way into the ball decides."""
    q, locked = _locks(TAPERED, 600, 21)
    joint = np.argmax(locked, axis=-1) + 1
    followed = 0
    for j in (1, 2, 3):
        rows = joint == j
        within, unsure = budget_decisions(TAPERED, q[rows], XD, j, budget)
        full = simulate_motion(TAPERED, q[rows], XD, failed=j, unreachable="stop")
        assert not full.time_extrapolated.any()
        truth = (full.outcome == Outcome.CORRECT) & (full.time_to_converge <= budget)
        np.testing.assert_array_equal(within, truth)
        followed += int(unsure.sum())
    # The cheap decision left few to follow on.
    assert followed < 0.1 * len(q)


def test_the_default_arrival_tolerance_is_the_simulations_own(tapered_target):
    """No result changes: the default is the 1e-8 × reach the times were always taken to."""
    from fttools.analysis.driver import grid_parameters

    assert SweepSettings().arrival_tol == 1e-8
    assert SweepSettings().to_dict()["arrival_tol"] == 1e-8
    assert MotionOptions().resolve(TAPERED.reach).arrival_tol == 1e-8 * TAPERED.reach
    given = SweepSettings(**DIRECT, time_budget=20.0, arrival_tol=1e-8)
    assert given == SweepSettings(**DIRECT, time_budget=20.0)
    # A file written before the setting existed reads back with the default.
    old = SweepSettings(**DIRECT, time_budget=20.0).to_dict()
    del old["arrival_tol"]
    assert SweepSettings.from_dict(old) == given
    # Another tolerance is another result: another cache key, never a stale one.
    loose = SweepSettings(**DIRECT, time_budget=20.0, arrival_tol=1e-3)
    assert loose != given and SweepSettings.from_dict(loose.to_dict()) == loose
    grid = workspace_grid(TAPERED, 6)
    keys = [grid_parameters(TAPERED, grid, s, {}) for s in (given, loose)]
    assert keys[0] != keys[1]


#: A looser arrival tolerance than the default, of the reach: its times are not
#: predicted (PREDICTION_RANGE holds at the default) but bounded by the default's.
LOOSE_TOL = 1e-3
#: A tighter one: bounded from below by the default's times.
TIGHT_TOL = 1e-10


@pytest.mark.parametrize("relative", [LOOSE_TOL, TIGHT_TOL])
@pytest.mark.parametrize("budget", [5.0, 10.0, 20.0, 50.0])
def test_budgeted_measures_to_another_arrival_tolerance(tapered_target, relative, budget):
    """F(T) with ``arrival_tol`` counts the locks a plain simulation brings that close in T."""
    owner, reach, t = _direct_times(relative * TAPERED.reach)
    settings = SweepSettings(**DIRECT, time_budget=budget, arrival_tol=relative)
    timed = evaluate_samples(TAPERED, XD, DIRECT_X, tapered_target, settings)
    hand = _by_hand(owner, reach, reach & (t <= budget), "reachable")
    for name in ("F100", "Favg"):
        np.testing.assert_allclose(timed[name], hand[name], rtol=0, atol=MEASURE_TOL)


def test_a_looser_arrival_tolerance_counts_a_short_budget(tapered_target):
    """A budget under ~20/K_e s counts no lock at the default tolerance, some at a looser one."""
    settings = SweepSettings(**DIRECT, time_budget=10.0)
    default = evaluate_samples(TAPERED, XD, DIRECT_X, tapered_target, settings)
    assert np.all(np.nan_to_num(default["F100"]) == 0.0)
    loose = SweepSettings(**DIRECT, time_budget=10.0, arrival_tol=LOOSE_TOL)
    looser = evaluate_samples(TAPERED, XD, DIRECT_X, tapered_target, loose)
    assert np.nanmax(looser["F100"]) > 0.0
    assert np.all(np.nan_to_num(looser["Favg"]) >= np.nan_to_num(default["Favg"]))


@pytest.mark.parametrize("value", [0.0, 1.0, -1e-3, 2.0, float("nan"), float("inf"), "1e-3", True])
def test_arrival_tol_input(value):
    with pytest.raises(ValueError, match=r"arrival_tol must be a number in \(0, 1\)"):
        SweepSettings(arrival_tol=value)


def test_time_budget_input():
    with pytest.raises(ValueError, match="time_budget"):
        SweepSettings(time_budget=0.0)
    with pytest.raises(ValueError, match="time_budget"):
        SweepSettings(time_budget=float("nan"))
    with pytest.raises(ValueError, match="time budget"):
        analyse_sequence(TAPERED, [[0.9, 0.7], XD], configs=2, n_points=5, time_budget=10.0)
    assert SweepSettings.from_dict(SweepSettings(time_budget=5.0).to_dict()).time_budget == 5.0


def test_more_healthy_joints_than_task_coordinates():
    """The self-motion's eigenvalues 0 are left out: the approach's rate is what remains."""
    arm = PlanarArm()
    q0 = np.radians([10.0, 80.0, 30.0])
    healthy = simulate_motion(arm, q0, [1.2, 1.4])
    assert healthy.outcome == Outcome.CORRECT and healthy.slowest_eigenvalue < -0.5
    assert 0 < healthy.time_to_converge < 1e3
    four = PlanarArm([1.0, 0.8, 0.6, 0.4])
    q = np.radians([10.0, 40.0, 30.0, 20.0])
    res = simulate_motion(four, q, four.fkine(q) + np.array([0.3, -0.2]), failed=2)
    assert res.outcome == Outcome.CORRECT and res.slowest_eigenvalue < 0
    assert 0 < res.time_to_converge < 1e3


def test_a_certificate_in_the_implicit_continuation_is_reported_correct():
    """The numpy engine certifies in the continuation too; its internal code must not leak."""
    arm = PlanarArm([1.0, 0.8, 0.6, 0.4])
    q = np.array([-0.27749, 0.34719, 0.95135, 1.82507])
    xd = np.array([1.86130, 0.46223])
    res = simulate_motion(arm, q, xd, failed=[1, 3], certify=True, max_steps=3)
    assert int(res.outcome) in {int(o) for o in Outcome}
    res.to_dict()  # every outcome has a name


def test_a_capped_move_is_decided_by_simulation():
    """Under a tight speed cap the prediction is off by more than PREDICTION_RANGE."""
    arm = PlanarArm()
    xd = np.array([1.5, 1.5])
    law = ControlLaw(max_speed=0.02)
    q = np.radians([[76.798, -111.667, -60.38]])
    within, _ = budget_decisions(arm, q, xd, 2, 1e4, law=law)
    truth = simulate_motion(arm, q[0], xd, failed=2, law=law)
    assert within[0] == (truth.outcome == Outcome.CORRECT and truth.time_to_converge <= 1e4)


#: Issue 26's counterexample to "predicted within T/1.8 ⇒ arrives within T": on the unit
#: arm (l2 = l3) the folded line q3 = 180° makes the free columns' Jacobian rank-deficient
#: while J stays regular, and the failed arm creeps along it.
FOLD = {"q": np.radians([97.621106, 56.698152, -123.024744]), "xd": [-0.51138, 0.940911]}


def test_the_prediction_can_be_far_too_short():
    arm = PlanarArm()
    low, high = predicted_time_to_converge(arm, FOLD["q"], FOLD["xd"], 1)
    motion = simulate_motion(arm, FOLD["q"], FOLD["xd"], failed=1)
    assert motion.outcome == Outcome.CORRECT and not motion.time_extrapolated
    # Predicted 39.6–75.2 s; simulated 6 578 s: 87 times the slower prediction.
    assert 39 < low < high < 76 and 6500 < motion.time_to_converge < 6650
    assert motion.time_to_converge > 80 * high
    for budget in (150.0, 300.0, 7000.0):  # 150, 300 ≥ 1.8 × 75.2: "sure" by prediction once
        within, _ = budget_decisions(arm, FOLD["q"][None], FOLD["xd"], 1, budget)
        assert within[0] == (budget > motion.time_to_converge)


#: A lock of the tapered arm whose slow mode is barely excited (Chapter 9's random lock
#: 220): it arrives in 168 990 s (LSODA: 168 990), 0.35 times the faster prediction, and
#: 29 % sooner than its time extrapolated past the rest stop.
FAST_SLOW_LOCK = {"q": np.radians([9.26446784, 65.43627615, 11.87873659]), "joint": 2}


def test_the_prediction_can_be_far_too_long():
    low, _ = predicted_time_to_converge(TAPERED, FAST_SLOW_LOCK["q"], XD, FAST_SLOW_LOCK["joint"])
    motion = simulate_motion(TAPERED, FAST_SLOW_LOCK["q"], XD, failed=FAST_SLOW_LOCK["joint"])
    assert motion.outcome == Outcome.CORRECT and not motion.time_extrapolated
    assert motion.time_to_converge < PREDICTION_RANGE[0] * low  # below the calibrated factor
    assert motion.time_to_converge == pytest.approx(168990.0, rel=1e-3)
    guess = simulate_motion(
        TAPERED, FAST_SLOW_LOCK["q"], XD, failed=FAST_SLOW_LOCK["joint"], follow=False
    )
    assert guess.time_extrapolated and guess.time_to_converge > 1.25 * motion.time_to_converge
    # Decided by its simulation, on both sides of its arrival.
    for budget, expected in ((1.8e5, True), (1.6e5, False)):
        within, unsure = budget_decisions(
            TAPERED, FAST_SLOW_LOCK["q"][None], XD, FAST_SLOW_LOCK["joint"], budget
        )
        assert within[0] == expected and unsure[0]


def test_budget_decisions_input():
    arm = PlanarArm()
    q = FOLD["q"][None]
    with pytest.raises(ValueError, match="joint"):
        budget_decisions(arm, q, FOLD["xd"], 4, 10.0)
    with pytest.raises(ValueError, match="joint"):
        budget_decisions(arm, q, FOLD["xd"], [1, 2], 10.0)
    with pytest.raises(ValueError, match="budget"):
        budget_decisions(arm, q, FOLD["xd"], 1, 0.0)
    with pytest.raises(ValueError, match=r"q must have shape \(N, 3\)"):
        budget_decisions(arm, FOLD["q"], FOLD["xd"], 1, 10.0)


def test_timing_input():
    with pytest.raises(ValueError, match="3R"):
        post_failure_solutions(PlanarArm([1.0, 1.0, 1.0, 1.0]), np.zeros(4), [1.0, 1.0], 2)
    with pytest.raises(ValueError, match="tol"):
        predicted_time_to_converge(TAPERED, [0.1, 0.2, 0.3], XD, 3, tol=0.0)


def test_a_file_saved_before_time_checks_loads(tmp_path, tapered_target):
    import json

    from fttools.util import store

    grid = workspace_grid(TAPERED, 6)
    result = sweep(TAPERED, XD, grid=grid, target=tapered_target, configs=2, n_points=5)
    path = result.save(tmp_path / "old.npz")
    key, meta, arrays = store.read_arrays(path)
    arrays.pop("time_checks")
    store.save_arrays(path, key, arrays, json.loads(json.dumps(meta)))
    old = type(result).load(path)
    np.testing.assert_array_equal(old.counts["time_checks"], 0)
    assert old.counts["time_checks"].shape == result.counts["brute_force"].shape
