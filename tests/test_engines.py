"""The engine contract (fttools.theory.engines), run against each engine by parameter.

The same test bodies for ``"numpy"``, ``"compiled"`` and ``"chain"`` on the planar 3R arm:
the outcomes and stop rules (item 5 of the contract), the certificate (item 6),
the recurrence test (item 7, or its stated lack; both engines find the same
cycles, and a 4R arm's), the time to converge and the
slowest eigenvalue (item 9), and agreement with ``scipy.integrate.solve_ivp``
(DOP853, a field written here with ``numpy.linalg.pinv``) on a handful of locks.
Then the registry: unknown names, refused features, what ``"auto"`` picks.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fttools import PlanarArm, paper
from fttools.model.field import SINGULAR_RCOND
from fttools.model.law import ControlLaw
from fttools.theory.engine_base import CYCLE_PERIOD_RTOL
from fttools.theory.engines import ENGINES, choose_engine
from fttools.theory.motion import simulate_motion
from fttools.theory.options import MotionOptions
from fttools.theory.outcomes import Outcome

ARM = PlanarArm()
XD = paper.XD
#: The stop codes an engine may return (UNREACHABLE is the dispatcher's).
ENGINE_OUTCOMES = {Outcome.CORRECT, Outcome.ERRONEOUS, Outcome.SINGULAR, Outcome.CYCLING,
                   Outcome.NOT_CONVERGED}  # fmt: skip


def _batch(size, seed):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (size, 3))
    locked = np.zeros((size, 3), dtype=bool)
    locked[np.arange(size), rng.integers(0, 3, size)] = True
    return q0, locked


#: Six locks of the paper's arm (seed 5): four correct convergences (one at rest at
#: x_d before it enters the ball) and two erroneous ones, all in under 60 s of motion.
LOCKS = [1, 3, 6, 7, 10, 11]


def _wrapped(d):
    return np.angle(np.exp(1j * d))


def _scipy_field(t, q, locked):
    """``q̇ = P J⁺ e`` at unit gain: eq. 7 written again, sharing no code with the engines."""
    v = np.linalg.pinv(ARM.jacob(q)) @ (XD - ARM.fkine(q))
    v[locked] = 0.0
    return v


@pytest.fixture(scope="module")
def runs():
    q0, locked = _batch(60, 3)
    return q0, locked, {name: simulate_motion(ARM, q0, XD, failed=locked, max_steps=5000,
                                               engine=name) for name in ENGINES}  # fmt: skip


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_outcomes_and_stop_rules(runs, engine):
    """Item 5: every row stops by one of the rules, and its end shows which."""
    q0, locked, results = runs
    res = results[engine]
    assert set(res.outcome.tolist()) <= ENGINE_OUTCOMES
    assert {Outcome.CORRECT, Outcome.ERRONEOUS} <= set(res.outcome.tolist())
    xtol = 1e-8 * ARM.reach
    correct = res.outcome == Outcome.CORRECT
    erroneous = res.outcome == Outcome.ERRONEOUS
    # CORRECT: within xtol of x_d (the polished rest point, or the integrated state).
    assert np.all(res.distance[correct] <= xtol)
    assert np.all(res.distance[erroneous] > xtol)
    # At rest: the gain-free field vanishes at the reported point (the rest test's residual).
    at_rest = correct | erroneous
    sv = np.linalg.svd(ARM.jacob(res.q_final), compute_uv=False)
    singular = res.outcome == Outcome.SINGULAR
    assert np.all(sv[singular, -1] / sv[singular, 0] < SINGULAR_RCOND)
    assert np.all(sv[at_rest, -1] / sv[at_rest, 0] >= SINGULAR_RCOND)
    # A locked joint keeps its angle; period only for a cycle; steps within the budget.
    np.testing.assert_array_equal(res.q_final[locked], q0[locked])
    assert np.all(np.isnan(res.period[res.outcome != Outcome.CYCLING]))
    assert np.all(res.steps[~res.stiff] <= 5000) and np.all(res.time >= 0)


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_time_to_converge_and_slowest_eigenvalue(runs, engine):
    """Item 9: both for the rows at x_d (and the eigenvalue at every rest point), NaN elsewhere."""
    _, _, results = runs
    res = results[engine]
    correct = res.outcome == Outcome.CORRECT
    at_rest = correct | (res.outcome == Outcome.ERRONEOUS)
    assert np.all(np.isfinite(res.time_to_converge[correct]))
    assert np.all(np.isnan(res.time_to_converge[~correct]))
    assert np.all(res.slowest_eigenvalue[at_rest] < 0)  # sinks: every rest point attracts
    assert np.all(np.isnan(res.slowest_eigenvalue[~at_rest]))


def test_the_engines_agree(runs):
    """The same method and stop test: the same outcomes and (rows at rest) the same ends."""
    _, _, results = runs
    a, b = results["numpy"], results["compiled"]
    np.testing.assert_array_equal(a.outcome, b.outcome)
    rest = a.at_rest
    np.testing.assert_allclose(a.q_final[rest], b.q_final[rest], rtol=0, atol=1e-6)
    np.testing.assert_allclose(
        a.time_to_converge[a.reached], b.time_to_converge[a.reached], rtol=1e-6
    )


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_agreement_with_solve_ivp(engine):
    """Six locks against scipy's DOP853 at rtol 1e-11 on a field written with ``pinv``.

    Tolerances: the engines integrate at rtol 1e-8, a global error below 1e-6 rad
    over these moves; a row stopped at rest reports the polished equilibrium, up to
    ``rest_tol/|λ|`` (1e-6 over the slowest eigenvalue) from the integrated state,
    so the end is compared within ``2 rest_tol/|λ| + 1e-6``. The time to converge is
    the event ``‖x_d − x‖ = arrival_tol`` of scipy's integration within 1 %: a motion
    that enters the ball while integrated is interpolated between steps (measured
    1.5e-4), one found at rest at ``x_d`` short of the ball adds its linearised
    remainder, which leaves out the faster modes (measured 4.4e-3).
    """
    q0, locked = _batch(12, 5)
    q0, locked = q0[LOCKS], locked[LOCKS]
    res = simulate_motion(ARM, q0, XD, failed=locked, engine=engine)
    assert sorted(set(res.outcome.tolist())) == [Outcome.CORRECT, Outcome.ERRONEOUS]
    arrival_tol = 1e-8 * ARM.reach
    for i in range(len(q0)):

        def entered(t, q, lk=locked[i]):
            return np.linalg.norm(XD - ARM.fkine(q)) - arrival_tol

        entered.terminal, entered.direction = True, -1
        reached = res.outcome[i] == Outcome.CORRECT
        end = 2 * res.time_to_converge[i] if reached else res.time[i]
        sol = solve_ivp(_scipy_field, (0.0, end), q0[i], method="DOP853", rtol=1e-11, atol=1e-13,
                        args=(locked[i],), events=entered, dense_output=True)  # fmt: skip
        at_stop = sol.sol(res.time[i])
        tol = 2 * 1e-6 / abs(res.slowest_eigenvalue[i]) + 1e-6
        assert np.abs(_wrapped(at_stop - res.q_final[i])).max() <= tol, i
        if reached:
            (t_event,) = sol.t_events[0]
            np.testing.assert_allclose(res.time_to_converge[i], t_event, rtol=1e-2)
        else:
            assert sol.t_events[0].size == 0  # never enters the ball: erroneous


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_certificate(engine):
    """Item 6: the same outcomes, certified rows a subset of the correct ones, reached
    sooner, ending where the whole motion tends to (within the certificate test's 1e-5)."""
    q0, locked = _batch(40, 11)
    plain = simulate_motion(ARM, q0, XD, failed=locked, engine=engine)
    fast = simulate_motion(ARM, q0, XD, failed=locked, engine=engine, certify=True)
    np.testing.assert_array_equal(fast.outcome, plain.outcome)
    correct = plain.outcome == Outcome.CORRECT
    if any("certificate" in lack for lack in ENGINES[engine].lacks):
        # A stated lack: nothing certified, the same motions to the bit (never a silent
        # other answer); the rows run on to xtol.
        assert not fast.certified.any()
        np.testing.assert_array_equal(fast.q_final, plain.q_final)
        np.testing.assert_array_equal(fast.steps, plain.steps)
        return
    assert fast.certified[correct].mean() > 0.7 and not fast.certified[~correct].any()
    assert not plain.certified.any()
    done = fast.certified
    assert np.all(fast.steps[done] <= plain.steps[done]) and np.all(
        fast.time[done] <= plain.time[done]
    )
    np.testing.assert_allclose(fast.q_final[correct], plain.q_final[correct], rtol=0, atol=1e-5)
    # The time to converge from the certificate (its linearised tail) within 1 %.
    np.testing.assert_allclose(
        fast.time_to_converge[correct], plain.time_to_converge[correct], rtol=1e-2
    )


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_recurrence_or_its_stated_lack(engine):
    """Item 7: the tapered arm turning about its base forever (x_d out of reach) is
    CYCLING where the engine runs the test; an engine that lacks it says so and
    leaves the motion NOT_CONVERGED (never a silent other answer)."""
    arm = PlanarArm([1.0, 0.7, 0.4])
    q0 = np.radians([30.0, 10.0, 40.0])
    res = simulate_motion(arm, q0, [0.735, 0.735], failed=2, engine=engine, max_steps=3000,
                          stiff_steps=0)  # fmt: skip
    if "recurrence test" in ENGINES[engine].lacks:
        assert res.outcome == Outcome.NOT_CONVERGED and np.isnan(res.period)
    else:
        assert res.outcome == Outcome.CYCLING and 0.0 < res.period < 100.0


#: The tapered arm whose x_d falls, for some locks, in the hole of the failed arm's
#: annulus: there it turns about its base forever.
TAPERED = PlanarArm([1.0, 0.7, 0.4])


def _tapered_batch(size, seed):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (size, 3))
    locked = np.zeros((size, 3), dtype=bool)
    locked[np.arange(size), rng.integers(0, 3, size)] = True
    return q0, locked


@pytest.mark.parametrize(
    ("law", "rtol"),
    [
        (ControlLaw(), 1e-8),
        (ControlLaw(weight=[1.0, 4.0, 9.0]), 1e-8),
        (ControlLaw(gain=2.0, max_speed=0.5), 5 * CYCLE_PERIOD_RTOL),
    ],
    ids=["plain", "weighted", "capped"],
)
def test_both_engines_find_the_same_cycles(law, rtol):
    """Item 7 in both engines: the same rows CYCLING, with the same period.

    The numpy engine runs the compiled kernel's algorithm, batched. Where the field is
    smooth the engines take the same steps and the periods agree to round-off carried
    over ~700 steps (measured on these 120 locks and at x_d = (0.735, 0.735), 44
    cycles: at most 1.7e-10; bound 1e-8). Under
    a speed cap the field has a kink where the cap engages: the engines' round-off
    takes it on different steps, the paths part along the cycle and each engine stops
    at its own pair of returns, whose periods agree to CYCLE_PERIOD_RTOL; the periods
    then agree to a few of it (22 cycles: at most 1.4e-6; bound 5 CYCLE_PERIOD_RTOL).
    """
    q0, locked = _tapered_batch(120, 2)
    xd = [0.4, 0.2]
    a = simulate_motion(TAPERED, q0, xd, failed=locked, law=law, engine="numpy")
    b = simulate_motion(TAPERED, q0, xd, failed=locked, law=law, engine="compiled")
    np.testing.assert_array_equal(a.outcome, b.outcome)
    cycling = a.outcome == Outcome.CYCLING
    assert cycling.sum() >= 3 and not a.stiff.any()
    assert np.all(np.isnan(a.period[~cycling])) and np.all(a.period[cycling] > 0)
    np.testing.assert_allclose(a.period[cycling], b.period[cycling], rtol=rtol)
    # A cycling row ends where it was integrated, the locked joint at its angle.
    np.testing.assert_array_equal(a.q_final[locked], q0[locked])
    if law.max_speed is None:
        # The two fields agree to round-off, not bit for bit (the numpy field and the
        # kernel's differ by up to 4e-12 on 60 % of these configurations, both laws, on
        # an AMD EPYC); how often an error estimate lands within that of the step
        # tolerance depends on the CPU's code paths. Such a step is accepted by one
        # engine and taken again, shorter, by the other: one step more, the same path.
        # Measured: where the test was written every row equal; on the AMD EPYC one
        # weighted row of 120 one step apart (1259 against 1258). Bound: 2 rows, 2 steps.
        apart = np.abs(a.steps - b.steps)
        assert np.count_nonzero(apart) <= 2 and apart.max() <= 2, apart[apart > 0]


#: Outcome codes (digits) of the first 80 locks of ``_tapered_batch(200, 2)``,
#: x_d = (0.735, 0.735), max_steps=5000, stiff_steps=0, recorded before the numpy
#: engine ran the recurrence test: it left every cycle NOT_CONVERGED (2) where the
#: compiled engine found it CYCLING (4).
BEFORE_RECURRENCE = {
    "numpy": "11120001010100020010002200110110101001010021100110001000001101000112010002101111",
    "compiled": "11140001010100040010004400110110101001010041100110001000001101000114010004101111",
}


def test_only_the_cycles_changed():
    """Outcomes other than cycles are as before the numpy engine had the test, for both
    engines; the numpy engine's unfinished motions are now exactly the compiled cycles."""
    q0, locked = _tapered_batch(200, 2)
    q0, locked = q0[:80], locked[:80]
    now = {
        name: simulate_motion(TAPERED, q0, [0.735, 0.735], failed=locked, max_steps=5000,
                              stiff_steps=0, engine=name).outcome
        for name in ENGINES
    }  # fmt: skip
    before = {name: np.array([int(c) for c in codes]) for name, codes in BEFORE_RECURRENCE.items()}
    np.testing.assert_array_equal(now["compiled"], before["compiled"])
    np.testing.assert_array_equal(now["numpy"], before["compiled"])
    changed = now["numpy"] != before["numpy"]
    assert changed.sum() >= 5
    assert np.all(before["numpy"][changed] == Outcome.NOT_CONVERGED)
    assert np.all(now["numpy"][changed] == Outcome.CYCLING)


def test_a_four_joint_arm_cycles():
    """The numpy engine's recurrence test on the 4R arm (the compiled engine refuses it).

    Joints 2 and 3 locked near straight make a two-link arm of links 1 and ≈3, whose
    annulus leaves out x_d = (0.3, 0.3): the arm turns forever. From the final
    configuration scipy's DOP853 on the field written with ``pinv`` is back one
    period later (measured 1.4e-8 rad; bound 1e-6).
    """
    arm = PlanarArm([1.0, 1.0, 1.0, 1.0])
    xd = np.array([0.3, 0.3])
    q0 = np.array([-0.8397671, 0.31293498, -0.29207693, 0.96253176])
    locked = np.array([False, True, True, False])
    res = simulate_motion(arm, q0, xd, failed=locked)
    assert res.outcome == Outcome.CYCLING and not res.stiff and 0.0 < res.period < 100.0
    assert res.steps < 1000  # found long before the step budget

    def pinv_field(t, q):
        v = np.linalg.pinv(arm.jacob(q)) @ (xd - arm.fkine(q))
        v[locked] = 0.0
        return v

    sol = solve_ivp(pinv_field, (0.0, float(res.period)), res.q_final, method="DOP853",
                    rtol=1e-11, atol=1e-13)  # fmt: skip
    assert np.abs(_wrapped(sol.y[:, -1] - res.q_final)).max() < 1e-6


#: Locks of joint 2 of the paper's arm just off q2 = 0 that crawl past a nearly singular
#: configuration (from tests/test_compiled.py): 2000 explicit steps leave them moving.
CRAWLING = np.array([
    [-3.601340680543, -0.002134512735, 2.258321173864],
    [-2.600332833854, -0.006512415334, 0.762459189077],
    [3.144952889258, -6.285839179888, -2.762711713815],
])  # fmt: skip


@pytest.mark.parametrize("engine", sorted(ENGINES))
def test_the_implicit_continuation_certifies(engine):
    """Item 8 with item 6: rows continued implicitly are certified there, in both engines
    (the same certificate tries), reaching the same outcome in fewer steps."""
    plain = simulate_motion(ARM, CRAWLING, XD, failed=2, max_steps=2000, engine=engine)
    fast = simulate_motion(ARM, CRAWLING, XD, failed=2, max_steps=2000, engine=engine,
                           certify=True)  # fmt: skip
    assert plain.stiff.all() and fast.stiff.all()
    np.testing.assert_array_equal(fast.outcome, plain.outcome)
    assert (fast.outcome == Outcome.CORRECT).all() and fast.certified.all()
    assert not plain.certified.any() and np.all(fast.steps < plain.steps)
    np.testing.assert_allclose(fast.q_final, plain.q_final, rtol=0, atol=1e-5)


# --------------------------------------------------------------------------- the registry
def test_an_unknown_engine_names_the_choices():
    with pytest.raises(
        ValueError, match="engine must be one of 'auto', 'numpy', 'compiled', 'chain'"
    ):
        simulate_motion(ARM, [0.1, 1.2, 0.4], XD, failed=3, engine="scipy")


@pytest.mark.parametrize(
    ("arm", "options", "feature"),
    [
        (ARM, {"record": True}, "record=True"),
        (PlanarArm([1.0, 1.0, 1.0, 1.0]), {}, "an arm of 4 joints"),
        (PlanarArm([1.0, 1.0, 1.0, 1.0], task="pose"), {}, "3-dimensional task"),
    ],
)
def test_a_refused_feature_names_the_engine_and_the_feature(arm, options, feature):
    q = np.full(arm.n, 0.4)
    with pytest.raises(ValueError, match=f"engine 'compiled' does not do .*{feature}"):
        simulate_motion(arm, q, arm.fkine(q) * 0.9, failed=1, engine="compiled", **options)


def test_auto_picks_the_compiled_kernels_unless_recording():
    """The 3R kernel for the planar 3R arm in a position task, the chain kernel for the other
    planar arms (up to 7 joints), numpy when recording or for a longer chain."""
    four = PlanarArm([1.0, 1.0, 1.0, 1.0])
    pose = PlanarArm([1.0, 1.0, 1.0, 1.0], task="pose")
    eight = PlanarArm(np.ones(8))
    assert choose_engine("auto", ARM, MotionOptions()).name == "compiled"
    assert choose_engine("auto", ARM, MotionOptions(record=True)).name == "numpy"
    assert choose_engine("auto", four, MotionOptions()).name == "chain"
    assert choose_engine("auto", pose, MotionOptions()).name == "chain"
    assert choose_engine("auto", pose, MotionOptions(record=True)).name == "numpy"
    assert choose_engine("auto", eight, MotionOptions()).name == "numpy"
    # And the results are those of the engine picked, to the bit.
    q0, locked = _batch(8, 2)
    law = ControlLaw(gain=2.0, max_speed=0.5)
    auto = simulate_motion(ARM, q0, XD, failed=locked, law=law)
    compiled = simulate_motion(ARM, q0, XD, failed=locked, law=law, engine="compiled")
    for name in ("outcome", "q_final", "time", "steps", "time_to_converge"):
        np.testing.assert_array_equal(getattr(auto, name), getattr(compiled, name))
    recorded = simulate_motion(ARM, q0[:3], XD, failed=locked[:3], record=True)
    numpy = simulate_motion(ARM, q0[:3], XD, failed=locked[:3], record=True, engine="numpy")
    np.testing.assert_array_equal(recorded.q_final, numpy.q_final)
    np.testing.assert_array_equal(recorded.path(1)[1], numpy.path(1)[1])


# --------------------------------------------------------------------------- the options
def test_options_and_flat_keywords():
    q = [0.1, 1.2, 0.4]
    a = simulate_motion(ARM, q, XD, failed=3, options=MotionOptions(rtol=1e-9, certify=True))
    b = simulate_motion(ARM, q, XD, failed=3, rtol=1e-9, certify=True)
    c = simulate_motion(ARM, q, XD, failed=3, options=MotionOptions(rtol=1e-9), certify=True)
    for other in (b, c):
        np.testing.assert_array_equal(a.q_final, other.q_final)
        assert a.time == other.time
    with pytest.raises(ValueError, match="rtol is given twice"):
        simulate_motion(ARM, q, XD, failed=3, options=MotionOptions(rtol=1e-9), rtol=1e-10)
    with pytest.raises(TypeError, match="unexpected keyword argument 'rtoll'"):
        simulate_motion(ARM, q, XD, failed=3, rtoll=1e-9)
    with pytest.raises(TypeError, match="options must be a MotionOptions"):
        simulate_motion(ARM, q, XD, failed=3, options={"rtol": 1e-9})
    with pytest.raises(ValueError, match="max_steps"):
        MotionOptions(max_steps=0)
    with pytest.raises(TypeError, match="record"):
        MotionOptions(record="yes")
