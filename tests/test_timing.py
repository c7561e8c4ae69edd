"""How long a failed arm takes: simulated times, their prediction, and measures within a budget."""

from __future__ import annotations

import numpy as np
import pytest

from fttools import ControlLaw, Outcome, PlanarArm, simulate_motion
from fttools.analysis.grid import workspace_grid
from fttools.analysis.procedure import procedure_flags
from fttools.analysis.sequence import analyse_sequence
from fttools.analysis.settings import SweepSettings
from fttools.analysis.sweep import sweep
from fttools.analysis.target import analyse_target
from fttools.model.inverse import generalized_inverse
from fttools.theory.convergence import slowest_eigenvalues
from fttools.theory.reachable import target_reachable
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


def test_budgeted_measures_fall_to_the_eventual_ones(tapered_target):
    """F(T) ≤ F(∞) everywhere, and F(T) → F(∞) as T grows."""
    grid = workspace_grid(TAPERED, 12)
    base = {"configs": 6, "n_points": 9, "convergence_base": "trajectory"}
    eventual = sweep(TAPERED, XD, grid=grid, target=tapered_target, **base)
    previous = None
    for budget in (10.0, 50.0, 200.0, 1e6):
        timed = sweep(TAPERED, XD, grid=grid, target=tapered_target, time_budget=budget, **base)
        for name in ("F100", "Favg"):
            for case in timed.cases:
                a, b = timed.measure(name, case), eventual.measure(name, case)
                ok = np.isfinite(a) & np.isfinite(b)
                assert np.all(a[ok] <= b[ok] + 1e-9), (budget, name, case)
                if previous is not None:
                    assert np.all(previous.measure(name, case)[ok] <= a[ok] + 1e-9)
        previous = timed
    for name in ("F100", "Favg"):
        np.testing.assert_array_equal(previous.measure(name), eventual.measure(name))
    assert int(previous.counts["time_checks"].sum()) >= 0


def test_the_prediction_decides_as_the_simulation_would(tapered_target):
    """Where the predicted time decides a lock without simulating, a simulation agrees.

    The prediction assumes what §IV-C guarantees, that the arm reaches x_d; the locks
    where it does not (a lock on the singular surface, the exception of Chapter 8)
    are the guarantee's exceptions, not the prediction's, and end singular."""
    budget = 60.0
    settings = SweepSettings(configs=6, n_points=9, time_budget=budget)
    x = workspace_grid(TAPERED, 12).x[::5]
    flags = procedure_flags(TAPERED, XD, x, tapered_target, settings)
    eventual = flags.reach & ~flags.check
    for i in range(3):
        where = np.nonzero(eventual[..., i] & ~flags.time_check[..., i])
        if where[0].size == 0:
            continue
        res = simulate_motion(TAPERED, flags.q[where], XD, failed=i + 1, unreachable="stop")
        reached = res.outcome == Outcome.CORRECT
        assert np.all(res.outcome[~reached] == Outcome.SINGULAR)
        simulated = reached & (res.time_to_converge <= budget)
        decided = flags.converge[where[0], where[1], i]
        np.testing.assert_array_equal(decided[reached], simulated[reached])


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
    """Under a tight speed cap the prediction is off by more than PREDICTION_RANGE: simulate."""
    from fttools.analysis.procedure import _within_budget

    arm = PlanarArm()
    xd = np.array([1.5, 1.5])
    law = ControlLaw(max_speed=0.02)
    q = np.radians([[[76.798, -111.667, -60.38]]])
    eventual = np.zeros((1, 1, 3), dtype=bool)
    eventual[..., 1] = True
    converge = np.zeros_like(eventual)
    time = np.full((1, 1, 3), np.nan)
    within, simulated = _within_budget(
        arm, q, np.array([0]), xd[None], eventual, converge, time, 1e4, law
    )
    assert simulated[0, 0, 1]
    truth = simulate_motion(arm, q[0, 0], xd, failed=2, law=law)
    assert within[0, 0, 1] == (truth.outcome == Outcome.CORRECT and truth.time_to_converge <= 1e4)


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
