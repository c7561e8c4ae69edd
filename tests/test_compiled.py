"""The compiled kernels (fttools.engine.healthy_kernel, failed_kernel) against numpy and scipy.

The kernel integrates an augmented state (``q`` and the cosines and sines of
the absolute link angles) where the numpy engine integrates ``q``: the two are
different discretisations of one ODE, so they agree to the integration error,
not to round-off. Both are held to a tight DOP853 solution.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fttools import PlanarArm, paper
from fttools.analysis.grid import workspace_grid
from fttools.engine import dop853, ode
from fttools.engine.healthy_kernel import planar_paths
from fttools.model.field import SINGULAR_RCOND, VelocityField
from fttools.model.law import ControlLaw
from fttools.theory.engine_base import CYCLE_PERIOD_RTOL
from fttools.theory.healthy import HEALTHY_ATOL, HEALTHY_RTOL
from fttools.theory.motion import simulate_motion
from fttools.theory.outcomes import Outcome
from fttools.theory.sampling import self_motion_samples_many

RTOL, ATOL = HEALTHY_RTOL, HEALTHY_ATOL
S = np.linspace(0.0, 1.0, 51)
#: The largest error against DOP853 at rtol 1e-13 measured on 500 start
#: configurations of the paper's sweep was 3.3e-10 rad (fttools.theory.healthy.HEALTHY_RTOL).
PATH_ERROR_BOUND = 1e-9


def test_tableau_is_scipys():
    """fttools.engine.dop853 is scipy's DOP853 tableau, digit for digit, and consistent."""
    from scipy.integrate._ivp import dop853_coefficients as scipy_dop853

    for name in ("A", "B", "C", "D", "E3", "E5"):
        np.testing.assert_array_equal(getattr(dop853, name), getattr(scipy_dop853, name), name)
    assert dop853.N_STAGES == scipy_dop853.N_STAGES
    assert dop853.N_STAGES_EXTENDED == scipy_dop853.N_STAGES_EXTENDED
    assert dop853.INTERPOLATOR_POWER == scipy_dop853.INTERPOLATOR_POWER
    # Row sums of A are the nodes; the weights of the 8th-order solution sum to 1.
    np.testing.assert_allclose(dop853.A.sum(axis=1), dop853.C, rtol=0, atol=1e-14)
    assert abs(dop853.B.sum() - 1.0) < 1e-14


def numpy_paths(arm, q0, d, law=None):
    field = VelocityField(arm, law)
    Y, stop = ode.integrate_at(
        lambda q, rows: field.solve(q, d[rows])[::2], q0, S, rtol=RTOL, atol=ATOL
    )
    return Y, stop


def kernel(arm, q0, xd, law=None):
    law = law or ControlLaw()
    field = VelocityField(arm, law)
    x0 = arm.fkine(q0)
    return planar_paths(
        arm.links, field.cholesky, q0, x0, xd - x0, S, rtol=RTOL, atol=ATOL, rcond=SINGULAR_RCOND
    )


@pytest.fixture(scope="module")
def sweep_starts():
    """Start configurations of the paper's sweep, a spread of its grid."""
    arm = PlanarArm()
    grid = workspace_grid(arm)
    x = grid.x[np.linspace(0, len(grid) - 1, 24).astype(int)]
    q0, _ = self_motion_samples_many(arm, x, 8)
    return q0


def test_error_against_tight_dop853(sweep_starts):
    arm = PlanarArm()
    rng = np.random.default_rng(7)
    q0 = sweep_starts[rng.choice(len(sweep_starts), 40, replace=False)]
    Y, _, stop = kernel(arm, q0, paper.XD)
    field = VelocityField(arm)
    worst = 0.0
    for i in np.flatnonzero(stop < 0):
        d = paper.XD - arm.fkine(q0[i])
        ref = solve_ivp(lambda _, q, d=d: field.solve(q, d)[0], (0.0, 1.0), q0[i],
                        method="DOP853", rtol=1e-13, atol=1e-15, t_eval=S)  # fmt: skip
        worst = max(worst, float(np.abs(Y[i] - ref.y.T).max()))
    assert 0.0 < worst <= PATH_ERROR_BOUND


def test_agrees_with_the_numpy_engine(sweep_starts):
    arm = PlanarArm()
    Y, _, stop = kernel(arm, sweep_starts, paper.XD)
    d = paper.XD - arm.fkine(sweep_starts)
    Y_np, stop_np = numpy_paths(arm, sweep_starts, d)
    np.testing.assert_array_equal(stop, stop_np)
    ok = stop < 0
    # Two discretisations of one ODE at the same tolerances: they differ by their
    # errors, the numpy engine's the larger (up to 2.3e-8 rad on one of these paths at
    # rtol 1e-9, against the kernel's 4.2e-10); measured 3.4e-9 apart here.
    np.testing.assert_allclose(Y[ok], Y_np[ok], rtol=0, atol=2e-8)


def test_outputs_on_the_line_and_positions(sweep_starts):
    arm = PlanarArm()
    Y, X, stop = kernel(arm, sweep_starts, paper.XD)
    x0 = arm.fkine(sweep_starts)
    line = x0[:, None, :] + S[None, :, None] * (paper.XD - x0)[:, None, :]
    ok = stop < 0
    # One Gauss–Newton step from ~1e-10 off the line leaves round-off only.
    np.testing.assert_allclose(X[ok], line[ok], rtol=0, atol=1e-13)
    np.testing.assert_allclose(X, arm.fkine(Y), rtol=0, atol=1e-14)


@given(
    links=st.lists(st.floats(0.3, 1.5), min_size=3, max_size=3),
    seed=st.integers(0, 2**32 - 1),
    weighted=st.sampled_from(["none", "diagonal", "full"]),
)
def test_random_arms_and_weights_agree_with_numpy(links, seed, weighted):
    arm = PlanarArm(links)
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (6, 3))
    xd = arm.fkine(rng.uniform(-np.pi, np.pi, 3))
    A = rng.normal(size=(3, 3))
    weight = {
        "none": None,
        "diagonal": np.diag(rng.uniform(0.5, 2.0, 3)),
        "full": A @ A.T + 0.5 * np.eye(3),
    }[weighted]
    law = ControlLaw(weight=weight)
    Y, _, stop = kernel(arm, q0, xd, law)
    Y_np, stop_np = numpy_paths(arm, q0, xd - arm.fkine(q0), law)
    # Random starts and targets meet singular configurations often: both engines stop
    # those paths at the same sample (60 of 60 draws measured), and elsewhere agree
    # to their integration errors (the bound as above).
    np.testing.assert_array_equal(stop, stop_np)
    both = stop < 0
    np.testing.assert_allclose(Y[both], Y_np[both], rtol=0, atol=2e-8)


def test_singular_start_and_repeats():
    arm = PlanarArm()
    q0 = np.array([[0.3, 0.0, 0.0], [0.3, 0.5, 0.5]])
    Y, X, stop = kernel(arm, q0, np.array([1.0, 1.0]))
    assert stop.tolist() == [0, -1]
    np.testing.assert_array_equal(Y[0], np.repeat(q0[:1], S.size, axis=0))
    np.testing.assert_array_equal(X[0], np.repeat(arm.fkine(q0[:1]), S.size, axis=0))


def test_rows_are_independent(sweep_starts):
    arm = PlanarArm()
    Y, X, stop = kernel(arm, sweep_starts[:12], paper.XD)
    for i in (0, 5, 11):
        Yi, Xi, si = kernel(arm, sweep_starts[i : i + 1], paper.XD)
        np.testing.assert_array_equal(Yi[0], Y[i])
        np.testing.assert_array_equal(Xi[0], X[i])
        assert si[0] == stop[i]


def test_refuses_other_arms():
    arm = PlanarArm([1.0, 1.0])
    with pytest.raises(ValueError, match="three joints"):
        planar_paths(arm.links, None, np.zeros((1, 2)), np.zeros((1, 2)), np.ones((1, 2)), S,
                     rtol=RTOL, atol=ATOL, rcond=SINGULAR_RCOND)  # fmt: skip


# --------------------------------------------------------------------------- failed-arm motions
@pytest.mark.parametrize(
    "links, xd, law",
    [
        ([1.0, 1.0, 1.0], paper.XD, ControlLaw()),
        ([1.0, 0.7, 0.4], [0.735, 0.735], ControlLaw()),
        ([1.2, 0.9, 0.6], [1.2, 1.1], ControlLaw(gain=2.0, max_speed=0.5, weight=[1, 2, 2])),
    ],
)
def test_failed_motions_agree_with_the_numpy_engine(links, xd, law):
    """The compiled failed-arm motions decide every row as the numpy engine does.

    ``record=True`` keeps :func:`simulate_motion` on the numpy engine: the same
    method and stop test, batched, so the two agree step for step up to round-off
    (rows still moving at the step budget diverge chaotically and are compared
    by outcome only). Both run the recurrence test: the same rows cycle, with the
    same period, here on the same steps (measured 2.7e-14; the bound is that of a
    speed-capped law, whose paths part, in tests/test_engines.py).
    """
    arm = PlanarArm(links)
    rng = np.random.default_rng(11)
    q0 = rng.uniform(-np.pi, np.pi, (150, 3))
    locked = np.zeros((150, 3), dtype=bool)
    locked[np.arange(150), rng.integers(0, 3, 150)] = True
    fast = simulate_motion(arm, q0, xd, failed=locked, law=law, max_steps=3000)
    plain = simulate_motion(arm, q0, xd, failed=locked, law=law, max_steps=3000, record=True)
    # record=True has no implicit continuation: rows continued implicitly are rows the
    # numpy engine leaves moving at the step budget (checked below).
    moving = (fast.outcome == Outcome.NOT_CONVERGED) | fast.stiff
    np.testing.assert_array_equal(
        np.where(moving, Outcome.NOT_CONVERGED, fast.outcome), plain.outcome
    )
    cycling = fast.outcome == Outcome.CYCLING
    np.testing.assert_allclose(
        plain.period[cycling], fast.period[cycling], rtol=5 * CYCLE_PERIOD_RTOL
    )
    moving |= cycling  # the same cycle, at another phase where the paths differed
    assert len(set(fast.outcome.tolist())) >= 2  # more than one kind of ending
    np.testing.assert_allclose(fast.q_final[~moving], plain.q_final[~moving], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(fast.q_final[locked], q0[locked])  # locked joints stay
    assert np.mean(fast.steps[~moving] == plain.steps[~moving]) > 0.95


def test_cycles_are_periodic():
    """A CYCLING motion returns to its final configuration after its period.

    The issue's example: joint 2 of the tapered arm locked at 10°, where x_d is out of
    reach; the arm turns about its base forever. Checked by scipy's DOP853 on the
    field written with ``pinv``, which shares no code with the engines: from the final
    configuration, one period later the arm is back (on the torus) to the
    integration's accuracy (measured 2.5e-8 rad).
    """
    arm = PlanarArm([1.0, 0.7, 0.4])
    xd = np.array([0.735, 0.735])
    res = simulate_motion(arm, np.radians([30.0, 10.0, 40.0]), xd, failed=2)
    assert res.outcome == Outcome.CYCLING and not res.target_reachable
    period = float(res.period)
    assert 0.0 < period < 100.0

    def pinv_field(t, q):
        v = np.linalg.pinv(arm.jacob(q)) @ (xd - arm.fkine(q))
        v[1] = 0.0
        return v

    sol = solve_ivp(pinv_field, (0.0, period), res.q_final, method="DOP853", rtol=1e-11,
                    atol=1e-13)  # fmt: skip
    gap = np.abs(np.angle(np.exp(1j * (sol.y[:, -1] - res.q_final))))
    assert gap.max() < 1e-6


def test_unreachable_rows_decided_unsimulated():
    arm = PlanarArm([1.0, 0.7, 0.4])
    q0 = np.radians([[30.0, 10.0, 40.0], [30.0, 90.0, 40.0]])
    res = simulate_motion(arm, q0, [0.735, 0.735], failed=2, unreachable="stop")
    assert res.outcome.tolist() == [Outcome.UNREACHABLE, Outcome.CORRECT]
    assert res.steps[0] == 0 and res.time[0] == 0.0
    np.testing.assert_array_equal(res.q_final[0], q0[0])
    assert res.target_reachable.tolist() == [False, True]
    with pytest.raises(ValueError, match="unreachable must be"):
        simulate_motion(arm, q0, [0.735, 0.735], failed=2, unreachable="skip")


#: Locks of joint 2 of the unit arm just off q2 = 0 (rows of the paper-resolution truth
#: that the explicit 20 000-step budget left moving: they crawl past a nearly singular
#: configuration, where the failed arm's field is stiff).
CRAWLING = np.array([
    [-3.601340680543, -0.002134512735, 2.258321173864],
    [-3.193581315218, 0.004282790287, 2.265514565305],
    [-2.600332833854, -0.006512415334, 0.762459189077],
    [4.288280138026, -6.295542731204, -2.073500819472],
    [-2.552542262297, -0.00395170685, 1.569269992336],
    [3.144952889258, -6.285839179888, -2.762711713815],
])  # fmt: skip


def test_stiff_rows_are_decided_and_lsoda_agrees():
    """Rows the explicit budget leaves moving are integrated again by the implicit method,
    and the reference's independent LSODA integration reaches the same verdict."""
    from fttools.reference import reference_reaches

    arm = PlanarArm()
    explicit = simulate_motion(arm, CRAWLING, paper.XD, failed=2, max_steps=20_000)
    assert explicit.stiff.all()
    assert not (explicit.outcome == Outcome.NOT_CONVERGED).any()
    for q, outcome in zip(CRAWLING, explicit.outcome, strict=True):
        assert reference_reaches(arm, q, paper.XD, 2) == (outcome == Outcome.CORRECT)
    # The numpy engine (record=True) has no continuation: these rows stay undecided there.
    plain = simulate_motion(arm, CRAWLING[:1], paper.XD, failed=2, record=True, max_steps=2_000)
    assert plain.outcome[0] == Outcome.NOT_CONVERGED and not plain.stiff[0]


#: The one lock of the paper-resolution truth the zeroed singular band left undecided:
#: drawn to the singular threshold, it crawled along it (σ_min/σ_max = 1.0000000009e-4).
ON_THRESHOLD = np.array([-1.5775736539280334, -0.00029992599277568895, -2.4296776674595146])


def test_a_motion_drawn_to_the_singular_threshold_stops_there():
    """In a field zeroed just where the motion stops, every step into the band is
    rejected and the motion crawls along the threshold; integrated in the field
    without the band (FIELD_RCOND_RATIO) it crosses and stops singular, as the
    reference's LSODA with event location says (it does not reach x_d)."""
    from fttools.reference import reference_reaches

    arm = PlanarArm()
    res = simulate_motion(arm, ON_THRESHOLD, paper.XD, failed=2)
    assert res.outcome == Outcome.SINGULAR
    sv = np.linalg.svd(arm.jacob(res.q_final), compute_uv=False)
    assert sv[-1] / sv[0] < SINGULAR_RCOND
    assert not reference_reaches(arm, ON_THRESHOLD, paper.XD, 2)
    banded = simulate_motion(
        arm, ON_THRESHOLD, paper.XD, failed=2, field_rcond=SINGULAR_RCOND, stiff_steps=2_000
    )
    assert banded.outcome == Outcome.NOT_CONVERGED


def test_field_rcond_must_not_exceed_the_stop_rule():
    with pytest.raises(ValueError, match="field_rcond"):
        simulate_motion(PlanarArm(), ON_THRESHOLD, paper.XD, failed=2, field_rcond=1e-3)


def test_noise_about_a_rest_point_is_not_a_cycle():
    """At a loose tolerance the integration noise loops about a rest point by ~1e-6 rad
    with a steady period; the recurrence test asks for loops of CYCLE_MIN_SIZE."""
    arm = PlanarArm()
    q0 = np.array([[-1.72657414637, -1.255592262525, 2.34710551956],
                   [2.350395274456, 1.019225260536, -2.314626093511]])  # fmt: skip
    loose = simulate_motion(arm, q0, paper.XD, failed=1, rtol=3e-7, atol=3e-9)
    tight = simulate_motion(arm, q0, paper.XD, failed=1)
    assert (tight.outcome == Outcome.ERRONEOUS).all()
    np.testing.assert_array_equal(loose.outcome, tight.outcome)
    np.testing.assert_allclose(loose.q_final, tight.q_final, rtol=0, atol=1e-5)
