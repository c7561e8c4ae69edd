"""Fast unit tests of the numpy engine and its pieces against the compiled twin (issue 26).

The numpy engine (:mod:`fttools.theory.numpy_engine`, with the batched recurrence test of
:mod:`fttools.theory.recurrence` and the shared pieces of :mod:`fttools.theory.engine_base`)
and the compiled kernel (:mod:`fttools.engine.failed_kernel`, not mutated: each mutant
would recompile) are written apart, one batched in numpy, one row by row in numba, with
the same method and stop test: on a few rows they must decide alike, step for step.
The long statistical comparisons are in ``tests/test_compiled.py`` and
``tests/test_engines.py``; these are a few dozen rows, for ``make mutation``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fttools import ControlLaw, Outcome, PlanarArm, paper, simulate_motion
from fttools.theory.engine_base import CYCLE_PERIOD_RTOL, CYCLE_START_STEPS
from fttools.theory.recurrence import RecurrenceTest, section_crossing
from fttools.theory.stability import stationary_points
from fttools.theory.timing import post_failure_solutions

# Load the compiled kernel (numba's disk cache) when the module is imported: mutmut's
# fork server imports the test modules once and forks a process per mutant, which then
# shares the loaded kernel instead of loading it again (seconds per mutant).
simulate_motion(PlanarArm(), [0.1, 1.2, 0.4], [1.0, 1.0], failed=3, engine="compiled",
                certify=True, max_steps=1, stiff_steps=0)  # fmt: skip

TAPERED = PlanarArm([1.0, 0.7, 0.4])
TAPERED_XD = np.array([0.735, 0.735])
PAPER_ARM = PlanarArm(paper.LINKS)
#: A lock of joint 2 of the unit arm just off q2 = 0 that crawls past a nearly singular
#: configuration (tests/test_compiled.py: LSODA's reference agrees on the verdict).
STIFF_Q0 = np.array([-2.600332833854, -0.006512415334, 0.762459189077])


def _locks(size, seed):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-np.pi, np.pi, (size, 3))
    locked = np.zeros((size, 3), dtype=bool)
    locked[np.arange(size), rng.integers(0, 3, size)] = True
    return q0, locked


def _both(arm, q0, xd, locked, **kw):
    return (
        simulate_motion(arm, q0, xd, failed=locked, engine="numpy", **kw),
        simulate_motion(arm, q0, xd, failed=locked, engine="compiled", **kw),
    )


@pytest.mark.parametrize(
    "links, xd, law, certify",
    [
        ([1.0, 0.7, 0.4], [0.735, 0.735], None, False),
        # Here most certificates fail at their first try and succeed at a later one.
        ([1.0, 0.7, 0.4], [0.735, 0.735], None, True),
        ([1.2, 0.9, 0.6], [1.2, 1.1], ControlLaw(gain=2.0, max_speed=0.5, weight=[1, 2, 2]), True),
    ],
    ids=["tapered", "tapered-certify", "weighted-capped-certify"],
)
def test_the_numpy_engine_decides_as_its_compiled_twin(links, xd, law, certify):
    arm = PlanarArm(links)
    q0, locked = _locks(10, seed=5)
    numpy_run, compiled = _both(arm, q0, xd, locked, law=law, certify=certify, max_steps=800,
                                stiff_steps=0)  # fmt: skip
    assert len(set(compiled.outcome.tolist())) >= 2  # more than one kind of ending
    np.testing.assert_array_equal(numpy_run.outcome, compiled.outcome)
    np.testing.assert_array_equal(numpy_run.certified, compiled.certified)
    if certify:
        assert compiled.certified.any()
    moving = compiled.outcome == Outcome.NOT_CONVERGED
    # The same method on the same rows: the paths part by round-off only (a step's
    # accept decision may flip on it: times compared where the step counts agree;
    # measured up to 6e-6 relative, 1e-4 allowed).
    np.testing.assert_allclose(numpy_run.q_final[~moving], compiled.q_final[~moving], atol=1e-6)
    # The certificate decides at the same step (measured: every row's steps agree).
    np.testing.assert_array_equal(numpy_run.steps[compiled.certified],
                                  compiled.steps[compiled.certified])  # fmt: skip
    same = (numpy_run.steps == compiled.steps) & ~moving
    assert same.mean() > 0.7
    np.testing.assert_allclose(numpy_run.time[same], compiled.time[same], rtol=1e-4)
    done = same & (compiled.outcome == Outcome.CORRECT)
    np.testing.assert_allclose(
        numpy_run.time_to_converge[done], compiled.time_to_converge[done], rtol=1e-4
    )
    np.testing.assert_array_equal(numpy_run.q_final[locked], q0[locked])  # locks stay


def test_a_cycle_is_found_with_the_twins_period():
    # The tapered arm with joint 2 locked at 10°: x_d out of reach, the arm turns about
    # its base forever (tests/test_compiled.py checks the period with scipy's DOP853).
    q0 = np.radians([[30.0, 10.0, 40.0], [30.0, 90.0, 40.0]])
    numpy_run, compiled = _both(TAPERED, q0, TAPERED_XD, [False, True, False], stiff_steps=0)
    assert numpy_run.outcome.tolist() == [Outcome.CYCLING, Outcome.CORRECT]
    assert compiled.outcome.tolist() == [Outcome.CYCLING, Outcome.CORRECT]
    # Two consecutive returns agree to CYCLE_PERIOD_RTOL in either engine.
    assert numpy_run.period[0] == pytest.approx(compiled.period[0], rel=5 * CYCLE_PERIOD_RTOL)
    assert np.isnan(numpy_run.period[1])
    assert numpy_run.steps[0] > CYCLE_START_STEPS  # the test starts only then
    np.testing.assert_allclose(numpy_run.q_final, compiled.q_final, atol=1e-6)


def test_recorded_paths_run_from_the_start_to_the_stop():
    q0, locked = _locks(4, seed=2)
    run = simulate_motion(TAPERED, q0, TAPERED_XD, failed=locked, record=True, max_steps=800)
    for i in range(4):
        t, q = run.path(i)
        assert len(t) == run.steps[i] + 1 and np.all(np.diff(t) > 0)
        np.testing.assert_array_equal(q[0], q0[i])
        assert t[-1] == run.time[i]
        if run.outcome[i] in (Outcome.SINGULAR, Outcome.NOT_CONVERGED):  # not polished
            np.testing.assert_array_equal(q[-1], run.q_final[i])


def test_a_stiff_row_is_continued_and_the_budget_is_said():
    q0 = STIFF_Q0
    sols, _ = post_failure_solutions(PlanarArm(), q0, paper.XD, failed=2)
    times, steps = [], []
    for certify in (False, True):
        run = simulate_motion(PlanarArm(), q0, paper.XD, failed=2, engine="numpy",
                              max_steps=300, certify=certify)  # fmt: skip
        # Integrated again from the start (LSODA): its steps come on top of the 300.
        assert run.stiff and run.outcome == Outcome.CORRECT and run.steps > 300
        assert run.certified == certify
        # At x_d (xtol = 1e-8 × reach), on the nearer closed-form post-failure solution
        # (the stop is within xtol of it: 1e-6 rad is ample and tells the two apart).
        assert np.linalg.norm(PlanarArm().fkine(run.q_final) - paper.XD) <= 1e-8 * 3.0
        gap = np.abs(np.angle(np.exp(1j * (sols - run.q_final)))).max(axis=-1).min()
        assert gap < 1e-6
        times.append(float(run.time))
        steps.append(int(run.steps))
    # The certificate stops the continuation early (measured 11.6 s against 21.1 s).
    assert times[1] < 0.8 * times[0]
    # The continuation starts again from q0 whatever the explicit budget: ten explicit
    # steps more are ten steps more in all.
    longer = simulate_motion(PlanarArm(), q0, paper.XD, failed=2, engine="numpy", max_steps=310)
    assert longer.stiff and longer.steps == steps[0] + 10
    # Without the continuation the explicit budget's end is said.
    plain = simulate_motion(PlanarArm(), q0, paper.XD, failed=2, max_steps=300, stiff_steps=0)
    assert plain.outcome == Outcome.NOT_CONVERGED and not plain.stiff and plain.steps == 300


def test_section_crossing_of_a_circle_by_hand():
    # The unit circle (cos t, sin t) stepped from t = -0.1 to 0.2 crosses the plane x₂ = 0
    # (through (1, 0), normal (0, 1)) at t = 0: a third of the step. The cubic Hermite
    # interpolant of sin is off by O(h⁴) = 1e-4 of the step.
    t0, t1 = -0.1, 0.2
    y0, y1 = np.array([[np.cos(t0), np.sin(t0)]]), np.array([[np.cos(t1), np.sin(t1)]])
    f0, f1 = np.array([[-np.sin(t0), np.cos(t0)]]), np.array([[-np.sin(t1), np.cos(t1)]])
    a, crossing = section_crossing(
        y0, y1, f0, f1, np.array([t1 - t0]), np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])
    )
    assert a[0] == pytest.approx(1 / 3, abs=1e-4)
    np.testing.assert_allclose(crossing[0], [1.0, 0.0], atol=1e-4)
    # Wrapped about the reference: the same step 2π further on crosses at the same point.
    a2, crossing2 = section_crossing(
        y0 + 2 * np.pi, y1 + 2 * np.pi, f0, f1, np.array([t1 - t0]),
        np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]),
    )  # fmt: skip
    assert a2[0] == pytest.approx(a[0], abs=1e-12)
    np.testing.assert_allclose(crossing2[0], crossing[0], atol=1e-12)


def _turn(test, rows, radius, omega, h, steps, start=0):
    """Step rows of points turning about the origin (radius, angular speed per row)."""
    found = np.zeros(len(rows), dtype=bool)
    at = np.full(len(rows), -1)
    for k in range(start, start + steps):
        t = np.full(len(rows), k * h)
        q = radius[:, None] * np.stack([np.cos(omega * t), np.sin(omega * t)], axis=-1)
        f = (radius * omega)[:, None] * np.stack([-np.sin(omega * t), np.cos(omega * t)], -1)
        now = test.step(t, q, f, rows, np.ones(len(rows), dtype=bool))
        at[now & ~found] = k
        found |= now
    return found, at


def test_the_recurrence_test_finds_the_periods_of_turning_points():
    # Three points turning at 1, 2 and 0.5 rad/s: periods 2π, π, 4π. The test starts
    # after CYCLE_START_STEPS steps and needs two returns after that.
    test = RecurrenceTest(3, 2)
    rows = np.arange(3)
    omega = np.array([1.0, 2.0, 0.5])
    found, at = _turn(test, rows, np.ones(3), omega, 0.02, CYCLE_START_STEPS + 1400)
    assert found.all()
    # The Hermite interpolant's crossing time: O(h⁴) per return, 1e-9 relative here.
    np.testing.assert_allclose(test.period, 2 * np.pi / omega, rtol=1e-9)
    # Not before two whole periods after the start of the test.
    start = CYCLE_START_STEPS * 0.02
    assert np.all(at * 0.02 >= start + 2 * (2 * np.pi / omega) * (1 - 1e-6))
    # A reset row starts again: it watches only after CYCLE_START_STEPS more steps and
    # needs two more periods (2 × 2π / 0.02 ≈ 628 steps) from there: not found within
    # CYCLE_START_STEPS + 600 steps, found by CYCLE_START_STEPS + 700.
    test.reset([0])
    assert np.isnan(test.period[0]) and test.period[1] == pytest.approx(np.pi, rel=1e-9)
    found, _ = _turn(test, rows[:1], np.ones(1), omega[:1], 0.02, CYCLE_START_STEPS + 600)
    assert not found.any()
    found, _ = _turn(test, rows[:1], np.ones(1), omega[:1], 0.02, 100, CYCLE_START_STEPS + 600)
    assert found.all() and test.period[0] == pytest.approx(2 * np.pi, rel=1e-9)


def test_loops_smaller_than_the_least_size_and_rows_stopped_are_no_cycles():
    test = RecurrenceTest(2, 2)
    rows = np.arange(2)
    # Row 0 loops with radius 1e-4 (an excursion below CYCLE_MIN_SIZE = 1e-3); row 1
    # turns widely but is reported stopped by another rule (going False).
    h, found = 0.05, np.zeros(2, dtype=bool)
    for k in range(CYCLE_START_STEPS + 800):
        t = np.full(2, k * h)
        r = np.array([1e-4, 1.0])
        q = r[:, None] * np.stack([np.cos(t), np.sin(t)], axis=-1)
        f = r[:, None] * np.stack([-np.sin(t), np.cos(t)], axis=-1)
        found |= test.step(t, q, f, rows, np.array([True, False]))
    assert not found.any() and np.isnan(test.period).all()


def test_a_drifting_loop_is_no_cycle():
    # A spiral: the radius grows 1 % per turn, each return misses the last by far more
    # than CYCLE_TOL.
    test = RecurrenceTest(1, 2)
    rows, h, found = np.array([0]), 0.05, False
    for k in range(CYCLE_START_STEPS + 1000):
        t = k * h
        r = np.exp(0.01 * t / (2 * np.pi))
        q = r * np.array([[np.cos(t), np.sin(t)]])
        f = r * np.array([[-np.sin(t) + 0.01 / (2 * np.pi) * np.cos(t),
                           np.cos(t) + 0.01 / (2 * np.pi) * np.sin(t)]])  # fmt: skip
        found |= bool(test.step(np.array([t]), q, f, rows, np.array([True]))[0])
    assert not found


def test_a_loop_that_moves_after_a_return_is_found_two_returns_later():
    """A cycle needs two returns in a row with the same period, each back within CYCLE_TOL.

    The point turns at radius 1 once after the test starts watching, then half a turn
    later at radius 1 + 1e-3: its second crossing has the period of the first but misses
    it by 1e-3, far more than CYCLE_TOL. The cycle is found at the fourth crossing (two
    returns on the new circle), not at the second.
    """
    test = RecurrenceTest(1, 2)
    rows, h, at = np.array([0]), 0.02, None
    start = CYCLE_START_STEPS * h
    period = 2 * np.pi
    for k in range(CYCLE_START_STEPS + int(4.5 * period / h)):
        t = k * h
        r = 1.0 if t < start + 1.5 * period else 1.0 + 1e-3
        q = r * np.array([[np.cos(t), np.sin(t)]])
        f = r * np.array([[-np.sin(t), np.cos(t)]])
        if test.step(np.array([t]), q, f, rows, np.array([True]))[0] and at is None:
            at = t
    assert at is not None and at >= start + 4 * period - h
    assert test.period[0] == pytest.approx(period, rel=1e-9)


def test_a_reset_row_starts_from_nothing():
    """After ``reset`` a row is as new: what a new test holds, the other rows untouched."""
    test = RecurrenceTest(2, 2)
    rows = np.arange(2)
    _turn(test, rows, np.ones(2), np.array([1.0, 2.0]), 0.02, CYCLE_START_STEPS + 1400)
    before = {name: getattr(test, name).copy() for name in ("seen", "steps", "watching")}
    test.reset([0])
    fresh = RecurrenceTest(1, 2)
    for name in ("seen", "steps", "watching", "last_period"):
        np.testing.assert_array_equal(getattr(test, name)[:1], getattr(fresh, name), name)
    assert np.isnan(test.period[0])
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(test, name)[1:], value[1:], name)
    # A circle of another centre and radius, turned again at ω = 2π (period 1): found
    # with its own period, not at its first return (a stale last period of 1 would).
    found, at = np.zeros(1, dtype=bool), 0
    h, centre = 0.01, np.array([[0.5, -0.3]])
    for k in range(CYCLE_START_STEPS + 400):
        t = np.array([k * h])
        q = centre + 0.6 * np.stack([np.cos(2 * np.pi * t), np.sin(2 * np.pi * t)], axis=-1)
        f = 0.6 * 2 * np.pi * np.stack([-np.sin(2 * np.pi * t), np.cos(2 * np.pi * t)], axis=-1)
        now = test.step(t, q, f, rows[:1], np.ones(1, dtype=bool))
        if now.any() and not found.any():
            at = k
        found |= now
    assert found.all() and test.period[0] == pytest.approx(1.0, rel=1e-9)
    assert at * h >= CYCLE_START_STEPS * h + 2 * 1.0 * (1 - 1e-6)


def test_section_crossing_of_straight_and_tangential_steps():
    """A straight step symmetric about the plane crosses it half way; a step that ends
    tangentially on the plane crosses at its end, silently, in float64."""
    normal = np.array([[1.0, 0.0], [1.0, 0.0]])
    ref = np.zeros((2, 2))
    # Row 0: straight, from x = -0.1 to x = +0.1. Row 1: x(s) = -(1 - s)², ending on the
    # plane with zero slope (a double root at α = 1).
    y0 = np.array([[-0.1, 0.0], [-1.0, 0.0]])
    y1 = np.array([[0.1, 0.0], [0.0, 0.0]])
    f0 = np.array([[0.2, 0.0], [2.0, 0.0]])
    f1 = np.array([[0.2, 0.0], [0.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a, crossing = section_crossing(y0, y1, f0, f1, np.ones(2), ref, normal)
    assert a.dtype == np.float64
    assert a[0] == pytest.approx(0.5, abs=1e-15)
    np.testing.assert_allclose(crossing[0], [0.0, 0.0], atol=1e-15)
    assert a[1] == pytest.approx(1.0, abs=1e-3)


def test_each_row_starts_newton_from_its_own_linear_guess():
    """Long curved steps: four Newton steps from each row's own linear guess converge.

    Row 0: 3 rad of the unit circle (from t = -1 to 2) across x₂ = 0; row 1: a straight
    step of length 10 that crosses x₁ = 0 at a twentieth of its length. The crossing
    found lies on the plane to round-off (measured 3.6e-15 for row 0); 1e-13 leaves
    room. A guess from another row's step, or a wrong linear guess, leaves row 0 off the
    plane by 2.5e-8 or more after four steps.
    """
    t0, t1 = -1.0, 2.0
    y0 = np.array([[np.cos(t0), np.sin(t0)], [-0.5, 0.0]])
    y1 = np.array([[np.cos(t1), np.sin(t1)], [9.5, 0.0]])
    f0 = np.array([[-np.sin(t0), np.cos(t0)], [10.0, 0.0]])
    f1 = np.array([[-np.sin(t1), np.cos(t1)], [10.0, 0.0]])
    h = np.array([t1 - t0, 1.0])
    ref = np.array([[1.0, 0.0], [0.0, 0.0]])
    normal = np.array([[0.0, 1.0], [1.0, 0.0]])
    a, crossing = section_crossing(y0, y1, f0, f1, h, ref, normal)
    np.testing.assert_allclose(np.sum(normal * (crossing - ref), axis=-1), 0.0, atol=1e-13)
    assert a[1] == pytest.approx(0.05, abs=1e-15)
    # The Hermite interpolant of the circle over 3 rad: the crossing near t = 0.
    assert t0 + a[0] * (t1 - t0) == pytest.approx(0.0, abs=0.1)


def test_a_crossing_is_always_within_its_step():
    """Newton on the interpolant is clamped to the step: 0 ≤ α ≤ 1 for any derivatives.

    Random one-joint steps from below the plane x = 0 to on or above it, with end
    derivatives that need not agree with the step (the interpolant may leave it:
    unclamped, α reached -6 000 and 3 000 on these).
    """
    rng = np.random.default_rng(3)
    K = 2000
    y0, y1 = -rng.uniform(0.01, 1.0, (K, 1)), rng.uniform(0.0, 1.0, (K, 1))
    f0, f1 = rng.uniform(-3.0, 5.0, (K, 1)), rng.uniform(-3.0, 5.0, (K, 1))
    a, crossing = section_crossing(y0, y1, f0, f1, np.ones(K), np.zeros((K, 1)), np.ones((K, 1)))
    assert np.all((a >= 0.0) & (a <= 1.0))
    assert np.isfinite(crossing).all()


def test_a_row_decides_alike_alone_and_in_a_batch():
    """No row's outcome, time or end depends on the rows it is simulated with."""
    q0, locked = _locks(6, seed=11)
    sols, ok = post_failure_solutions(TAPERED, q0[:1], TAPERED_XD, locked[:1])
    q0[0] = sols[0, np.argmax(ok[0])]  # a row that starts at x_d
    batch = simulate_motion(TAPERED, q0, TAPERED_XD, failed=locked, engine="numpy",
                            max_steps=800, stiff_steps=0)  # fmt: skip
    assert batch.outcome[0] == Outcome.CORRECT
    assert len(set(batch.outcome.tolist())) >= 2
    for i in range(len(q0)):
        alone = simulate_motion(TAPERED, q0[i], TAPERED_XD, failed=locked[i], engine="numpy",
                                max_steps=800, stiff_steps=0)  # fmt: skip
        assert alone.outcome == batch.outcome[i], i
        assert alone.steps == batch.steps[i], i
        # Batched and single-row linear algebra round differently, and step control
        # carries that along: measured 1.3e-10 relative in the stop time.
        np.testing.assert_allclose(alone.time, batch.time[i], rtol=1e-8, err_msg=str(i))
        np.testing.assert_allclose(alone.q_final, batch.q_final[i], atol=1e-8, err_msg=str(i))


def test_an_engine_says_its_class_and_name():
    from fttools.theory.engines import choose_engine
    from fttools.theory.options import MotionOptions

    assert repr(choose_engine("numpy", TAPERED, MotionOptions())) == "<NumpyEngine 'numpy'>"


def _rest_rows():
    """A correct sink, an erroneous sink and an erroneous saddle of the paper's arm (Fig. 2)."""
    at45 = stationary_points(PAPER_ARM, paper.XD, 2, np.radians(45.0))
    sink = next(p.q for p in at45 if p.at_target)
    saddle = next(p.q for p in at45 if not p.at_target)
    at180 = stationary_points(PAPER_ARM, paper.XD, 1, np.radians(180.0))
    wrong = next(p.q for p in at180 if not p.at_target and p.stability == "sink")
    locked = np.zeros((3, 3), dtype=bool)
    locked[[0, 1, 2], [1, 0, 1]] = True
    return np.array([sink, wrong, saddle]), locked


@pytest.mark.parametrize("certify", [False, True])
@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_rows_at_rest_together_are_decided_each_by_its_own_error(engine, certify):
    # All three are at rest at the start, so the rest test sees them in the same call.
    # Row 0 is 1e-7 rad off the correct sink (outside xtol = 3e-8, slower than rest_tol):
    # polished onto it, it is CORRECT, whatever the others' errors; the erroneous sink
    # is ERRONEOUS; a saddle does not attract, so its polish is refused and it goes on.
    q0, locked = _rest_rows()
    q0[0, 0] += 1e-7
    assert np.linalg.norm(PAPER_ARM.fkine(q0[0]) - paper.XD) > 1e-8 * PAPER_ARM.reach
    run = simulate_motion(PAPER_ARM, q0, paper.XD, failed=locked, engine=engine,
                          max_steps=30, stiff_steps=0, certify=certify)  # fmt: skip
    assert run.outcome.tolist() == [Outcome.CORRECT, Outcome.ERRONEOUS, Outcome.NOT_CONVERGED]
    assert run.steps.tolist() == [0, 0, 30]
    assert not run.certified.any()  # decided by the rest test: no certificate is tried


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_a_row_within_xtol_is_correct_at_once_beside_far_rows(engine):
    # Just off the sink (1e-9 rad: within xtol = 3e-8) with the rest test out of reach
    # (rest_tol = 1e-300: only an exactly zero speed is below it), the arrival test alone
    # decides row 0.
    q0, locked = _rest_rows()
    q0[0, 0] += 1e-9
    run = simulate_motion(PAPER_ARM, q0, paper.XD, failed=locked, engine=engine,
                          max_steps=30, stiff_steps=0, rest_tol=1e-300)  # fmt: skip
    assert run.outcome[0] == Outcome.CORRECT and run.steps[0] == 0
    assert run.outcome[2] == Outcome.NOT_CONVERGED


def test_a_row_that_runs_into_a_singularity_stops_there_in_both_engines():
    # Joint 3 locked at 0, the arm drawn to fold (q₂ → -180°, links 1 and 2 on one line
    # with link 3): it stops where σ_min/σ_max of J falls below rcond, at the same step
    # in either engine.
    q0 = np.array([-0.718433, -3.016971, 0.0])
    numpy_run, compiled = _both(PAPER_ARM, q0, paper.XD, [False, False, True], max_steps=800,
                                stiff_steps=0)  # fmt: skip
    assert numpy_run.outcome == compiled.outcome == Outcome.SINGULAR
    assert numpy_run.steps == compiled.steps
    np.testing.assert_allclose(numpy_run.q_final, compiled.q_final, atol=1e-6)


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
def test_an_engine_run_holds_the_documented_types(engine):
    from fttools.theory.engine_base import EngineRun, MotionProblem
    from fttools.theory.engines import choose_engine
    from fttools.theory.options import MotionOptions

    options = MotionOptions(max_steps=50).resolve(TAPERED.reach)
    q0, locked = _locks(3, seed=4)
    problem = MotionProblem(TAPERED, ControlLaw(), q0, np.tile(TAPERED_XD, (3, 1)), locked,
                            options)  # fmt: skip
    for run in (EngineRun.start(problem), choose_engine(engine, TAPERED, options).run(problem)):
        assert run.status.dtype == run.steps.dtype == np.int64
        assert run.certified.dtype == run.stiff.dtype == bool
        assert run.time.dtype == run.period.dtype == run.arrival.dtype == np.float64
        assert run.q_final.shape == (3, 3) and run.status.shape == (3,)


def test_the_arrival_in_a_wider_ball_is_kept_while_the_motion_goes_on():
    # With arrival_tol above xtol a motion enters the ball and goes on inside it:
    # the entry time is kept, as the compiled kernel keeps it.
    q0, locked = _locks(8, seed=5)
    numpy_run, compiled = _both(TAPERED, q0, TAPERED_XD, locked, max_steps=800, stiff_steps=0,
                                arrival_tol=1e-3)  # fmt: skip
    done = (compiled.outcome == Outcome.CORRECT) & (numpy_run.steps == compiled.steps)
    assert done.sum() >= 2
    ttc = numpy_run.time_to_converge[done]
    assert np.all(ttc < numpy_run.time[done])  # entered well before the stop
    np.testing.assert_allclose(ttc, compiled.time_to_converge[done], rtol=1e-4)


def test_a_restarted_row_tries_its_certificate_afresh():
    # The explicit budget ends after a failed certificate try (81 steps of 82); the
    # implicit continuation starts again from q0 and tries again from the first limit,
    # as the compiled engine's does (a certificate tried later stops later: 3 % here).
    q0 = np.array([-2.917407, 0.093549, -0.212334])
    numpy_run, compiled = _both(TAPERED, q0, TAPERED_XD, [False, False, True], certify=True,
                                max_steps=81)  # fmt: skip
    for run in (numpy_run, compiled):
        assert run.stiff and run.certified and run.outcome == Outcome.CORRECT
    assert numpy_run.steps == compiled.steps
    assert numpy_run.time == pytest.approx(compiled.time, rel=1e-6)


def test_a_continued_row_is_watched_and_the_others_keep_their_arrival():
    # Row 0 is STIFF_Q0; row 1 converges within the explicit budget. The
    # continuation watches row 0's arrival again from its start and leaves row 1's.
    q0 = np.array([STIFF_Q0, [0.3, 1.2, 0.4]])
    run = simulate_motion(PlanarArm(), q0, paper.XD, failed=2, engine="numpy",
                          max_steps=300, certify=True)  # fmt: skip
    assert run.stiff.tolist() == [True, False]
    assert (run.outcome == Outcome.CORRECT).all() and np.isfinite(run.time_to_converge).all()
    alone = simulate_motion(PlanarArm(), q0[1], paper.XD, failed=2, engine="numpy",
                            max_steps=300, certify=True)  # fmt: skip
    assert run.time_to_converge[1] == pytest.approx(alone.time_to_converge, rel=1e-8)


def test_the_continuation_differences_the_field_where_its_jacobian_is_refused(monkeypatch):
    # field_jacobian refuses a singular J; the continuation then takes central
    # differences of the field. Forced everywhere on the stiff row above, LSODA
    # follows the same path (measured: one step more, the stop 0.2 % later).
    import fttools.theory.engine_base as engine_base

    q0 = STIFF_Q0
    exact = simulate_motion(PlanarArm(), q0, paper.XD, failed=2, engine="numpy", max_steps=300)

    def refuse(*args, **kwargs):
        raise ValueError("J is singular")

    monkeypatch.setattr(engine_base, "field_jacobian", refuse)
    run = simulate_motion(PlanarArm(), q0, paper.XD, failed=2, engine="numpy", max_steps=300)
    assert run.stiff and run.outcome == exact.outcome == Outcome.CORRECT
    assert abs(int(run.steps) - int(exact.steps)) <= 3
    assert run.time == pytest.approx(exact.time, rel=1e-2)
    np.testing.assert_allclose(run.q_final, exact.q_final, atol=1e-6)


def test_a_polish_is_accepted_row_by_row():
    # With a rest tolerance of 10 (the residual accepted is 1e-3 of it) these rows are
    # all polished at the start.
    # Row 0 (1e-7 rad off the correct sink) lands on it; the random rows are far from
    # any rest point, so their polish moves too far and is refused (row 4's Newton also
    # ends with a residual of 0.2): they go on.
    q0, locked = (a[:6] for a in _locks(40, seed=8))
    rest, rest_locked = _rest_rows()
    q0[0], locked[0] = rest[0], rest_locked[0]
    q0[0, 0] += 1e-7
    run = simulate_motion(PAPER_ARM, q0, paper.XD, failed=locked, engine="numpy",
                          max_steps=30, stiff_steps=0, rest_tol=10.0)  # fmt: skip
    assert run.outcome[0] == Outcome.CORRECT and run.steps[0] == 0
    assert np.all(run.steps[1:] > 0)
