"""The batched Dormand–Prince integrators behind the simulations (fttools.engine.ode)."""

import numpy as np
import pytest
from scipy.special import erf

from fttools.engine import ode

# --- The tableau and the controller ---


def test_the_tableau_is_consistent():
    # Row sums of A are the nodes, the 5th-order weights sum to 1, and the 5th- and
    # 4th-order weights agree on constants (E sums to 0): to rounding of ~10 terms.
    np.testing.assert_allclose([sum(row) for row in ode.A], ode.C, rtol=0, atol=1e-15)
    assert sum(ode.B) == pytest.approx(1.0, abs=1e-15)
    assert sum(ode.E) == pytest.approx(0.0, abs=1e-15)
    assert len(ode.E) == len(ode.B) + 1 == len(ode.A) + 1
    assert ode.ERROR_EXPONENT == -1 / 5


def test_step_factor_is_the_safety_scaled_clipped_optimum():
    err = np.array([0.0, 1e-12, 0.01, 1.0, 1e6, 0.01, 4.0])
    accept = err <= 1.0
    accept[5] = False  # a rejection with a small error must not grow the step
    factor = ode.step_factor(err, accept)
    expected = [
        ode.MAX_FACTOR,  # zero error: the largest growth, no division by zero
        ode.MAX_FACTOR,  # clipped
        ode.SAFETY * 0.01**ode.ERROR_EXPONENT,  # ≈ 2.26, the optimum with safety
        ode.SAFETY,
        ode.MIN_FACTOR,  # clipped
        1.0,
        ode.SAFETY * 4.0**ode.ERROR_EXPONENT,  # ≈ 0.68: shrink after a rejection
    ]
    # Python's and numpy's pow may differ in the last bit: compare to a few ulp.
    np.testing.assert_allclose(factor, expected, rtol=1e-15, atol=0)


# --- Order of accuracy of one step ---


def _cos_growth(y, rows):
    # y' = y cos t, made autonomous with the time as a second component: y = e^{sin t}.
    return np.stack([y[:, 0] * np.cos(y[:, 1]), np.ones(len(y))], axis=1), False


def _one_step_from(t0, h):
    y = np.tile([np.exp(np.sin(t0)), t0], (h.size, 1))
    f, _ = _cos_growth(y, None)
    # rtol = 0, atol = 1: the error norm is the plain RMS of the error estimate.
    y_new, _, err_norm, bad = ode.dp_step(_cos_growth, y, f, h, np.arange(h.size), 0.0, 1.0)
    assert not np.any(bad)
    return y_new, err_norm


def test_one_step_has_local_error_of_order_h6_and_an_estimate_of_order_h5():
    # Each row is the same start with a different step: one vectorised call.
    t0 = 0.3
    h = 0.4 / 2.0 ** np.arange(5)
    y_new, err_norm = _one_step_from(t0, h)
    local = np.abs(y_new[:, 0] - np.exp(np.sin(t0 + h)))
    # Local error ~ h^6 for a 5th-order method; over h = 0.4 … 0.05 it is 1e-6 … 4e-12,
    # far above rounding (~1e-16), so the fitted slope is within ~0.1 of 6 (measured 6.07).
    # 0.3 tells order 6 from orders 5 and 7.
    slope = np.polyfit(np.log(h[:4]), np.log(local[:4]), 1)[0]
    assert slope == pytest.approx(6.0, abs=0.3)
    # The embedded estimate is the 5th- minus the 4th-order solution: ~ h^5 (measured 5.13,
    # the pre-asymptotic large steps); 0.3 tells order 5 from 4 and 6.
    slope = np.polyfit(np.log(h), np.log(err_norm), 1)[0]
    assert slope == pytest.approx(5.0, abs=0.3)
    # … and it over-estimates the error of the propagated (5th-order) solution.
    assert np.all(err_norm > local)


def test_dp_step_collects_the_bad_flags_of_every_stage():
    # Stage s of y' = 1 from 0 is evaluated at y = c_s h: flagging y > 0.85 h catches
    # only the stages at c = 8/9 and c = 1 (the new point); each must be reported.
    h = np.array([1.0, 1.0, 1.0])
    y = np.zeros((3, 1))
    for threshold, expected in ((0.85, True), (0.95, True), (1.5, False)):

        def rhs(yy, rows, threshold=threshold):
            return np.ones_like(yy), yy[:, 0] > threshold * h[rows]

        _, _, _, bad = ode.dp_step(rhs, y, np.ones_like(y), h, np.arange(3), 1e-6, 1e-9)
        assert bad.tolist() == [expected] * 3


# --- integrate: step rejection and accuracy ---

PULSE_AT, PULSE_WIDTH = 5.0, 0.05


def _pulse_exact(t):
    """u' = -u + exp(-((t - c)/w)²), u(0) = 1, in closed form (complete the square)."""
    c, w = PULSE_AT, PULSE_WIDTH
    lo, hi = (-c - w**2 / 2) / w, (t - c - w**2 / 2) / w
    return np.exp(-t) * (1.0 + np.exp(c + w**2 / 4) * w * np.sqrt(np.pi) / 2 * (erf(hi) - erf(lo)))


def test_a_sharp_transient_forces_rejections_and_the_solution_still_meets_the_tolerance():
    # Before the pulse the solution is a slow decay and the step grows (up to ×10 per
    # step) to ~1; the pulse, 0.05 wide, then makes the long steps fail.
    evaluations = 0

    def rhs(y, rows):
        nonlocal evaluations
        evaluations += len(rows)
        u, t = y[:, 0], y[:, 1]
        return np.stack([-u + np.exp(-(((t - PULSE_AT) / PULSE_WIDTH) ** 2)), np.ones_like(t)], 1)

    def check(y, f, rows):
        return np.where(y[:, 1] >= 8.0, 0, ode.CONTINUE), y

    rtol, atol = 1e-6, 1e-9
    sol = ode.integrate(
        rhs, [[1.0, 0.0]], check, rtol=rtol, atol=atol, max_steps=10_000, max_steps_status=9,
        record=True,
    )  # fmt: skip
    assert sol.status.tolist() == [0]
    # One evaluation at the start, one in the initial-step heuristic, six per attempt.
    attempts = (evaluations - 2) / 6
    assert attempts == int(attempts)
    rejected = attempts - sol.steps[0]
    assert rejected >= 3
    t, y = sol.paths[0]
    assert len(t) == sol.steps[0] + 1  # rejected steps leave no trace
    # τ' = 1 is integrated exactly up to the rounding of its sums (measured 8.9e-16 at τ ≤ 8).
    np.testing.assert_allclose(y[:, 1], t, rtol=0, atol=1e-14)
    # Each accepted step's local error is within the tolerance and the decay damps
    # earlier errors, so the global error stays a few tolerances (measured ~2).
    scale = atol + rtol * np.abs(_pulse_exact(t))
    assert np.max(np.abs(y[:, 0] - _pulse_exact(t)) / scale) < 10


# --- integrate: stopping, budgets, records, independence ---


def _decay(y, rows):
    return -y


def _stop_below_half(y, f, rows):
    # Per-row codes 10 + row, to see that each row gets its own; report the state halved
    # to see that the check's states are the ones reported.
    return np.where(y[:, 0] <= 0.5, 10 + rows, ode.CONTINUE), y / 2


def test_rows_stop_at_their_own_times_with_the_codes_check_returns():
    y0 = np.array([[0.25], [1.0], [4.0], [64.0]])
    sol = ode.integrate(
        _decay, y0, _stop_below_half, rtol=1e-9, atol=1e-12, max_steps=1000,
        max_steps_status=-2, record=True,
    )  # fmt: skip
    assert sol.status.tolist() == [10, 11, 12, 13]
    # Row 0 starts below 1/2: stopped at t = 0 without a step, its state refined.
    assert sol.t[0] == 0.0 and sol.steps[0] == 0 and sol.y[0, 0] == 0.125
    # The others stop at the first accepted step past y = 1/2, i.e. t = ln(2 y0).
    crossing = np.log(2 * y0[1:, 0])
    # The numerical crossing may precede the exact one by y's relative error, ~rtol = 1e-9.
    assert np.all(sol.t[1:] >= crossing - 1e-9)
    for i, ((t, y), t_cross) in enumerate(zip(sol.paths[1:], crossing, strict=True), start=1):
        assert t[-2] < t_cross and y[-2, 0] > 0.5 >= y[-1, 0]
        # The reported state is the check's; the path keeps the integrated one.
        assert sol.y[i, 0] == y[-1, 0] / 2
    # Relative local tolerance 1e-9 over ≤ 84 steps of a decay: measured 1.1e-9; 1e-8 allowed.
    np.testing.assert_allclose(
        [p[1][-1, 0] for p in sol.paths[1:]], y0[1:, 0] * np.exp(-sol.t[1:]), rtol=1e-8
    )


def test_a_row_out_of_steps_gets_max_steps_status():
    def never(y, f, rows):
        return np.full(len(rows), ode.CONTINUE), y

    def stop_row_0_late(y, f, rows):
        return np.where((rows == 0) & (y[:, 0] < 1e-3), 5, ode.CONTINUE), y

    y0 = np.ones((3, 1))
    sol = ode.integrate(_decay, y0, never, rtol=1e-8, atol=1e-12, max_steps=17, max_steps_status=9)
    assert sol.status.tolist() == [9, 9, 9] and sol.steps.tolist() == [17, 17, 17]
    assert np.all(sol.t > 0)
    sol = ode.integrate(
        _decay, y0, stop_row_0_late, rtol=1e-3, atol=1e-6, max_steps=10_000, max_steps_status=9
    )
    # Row 0 stops by its check; rows 1 and 2 never do and decay until the step budget.
    assert sol.status.tolist() == [5, 9, 9] and sol.steps[1] == sol.steps[2] == 10_000


def test_recorded_paths_increase_in_t_and_end_at_the_final_state():
    y0 = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, -1.0]])

    def oscillator(y, rows):
        return np.stack([y[:, 1], -(1.0 + rows) * y[:, 0] - 0.2 * y[:, 1]], axis=1)

    def at_rest(y, f, rows):
        return np.where(np.linalg.norm(y, axis=1) < 0.05, 1, ode.CONTINUE), y

    sol = ode.integrate(
        oscillator, y0, at_rest, rtol=1e-7, atol=1e-10, max_steps=5000, max_steps_status=9,
        record=True,
    )  # fmt: skip
    assert sol.status.tolist() == [1, 1, 1]
    for i, (t, y) in enumerate(sol.paths):
        assert t[0] == 0.0 and np.array_equal(y[0], y0[i])
        assert np.all(np.diff(t) > 0)
        assert len(t) == sol.steps[i] + 1
        assert t[-1] == sol.t[i] and np.array_equal(y[-1], sol.y[i])
    assert ode.integrate(
        oscillator, y0, at_rest, rtol=1e-7, atol=1e-10, max_steps=5000, max_steps_status=9
    ).paths is None  # fmt: skip


def test_rows_are_independent_bit_for_bit():
    # Every operation of the integrator is per row (elementwise, or reduced along a row),
    # so a row run in a batch gives exactly the numbers it gives alone.
    rng = np.random.default_rng(1)
    rates = rng.uniform(0.5, 3.0, size=6)
    y0 = rng.normal(size=(6, 2))

    def rhs(y, rows):
        return np.stack([y[:, 1], -rates[rows] * np.sin(y[:, 0]) - 0.3 * y[:, 1]], axis=1)

    def check(y, f, rows):
        return np.where(np.linalg.norm(f, axis=1) < 1e-2, 1, ode.CONTINUE), y

    kw = dict(rtol=1e-6, atol=1e-9, max_steps=400, max_steps_status=9, record=True)
    batch = ode.integrate(rhs, y0, check, **kw)
    assert len(set(batch.t.tolist())) == 6  # rows really take different paths
    for i in range(6):
        as_row_i = np.full(1, i)
        alone = ode.integrate(
            lambda y, rows, r=as_row_i: rhs(y, r[rows]),
            y0[i : i + 1],
            lambda y, f, rows, r=as_row_i: check(y, f, r[rows]),
            **kw,
        )
        for field in ("y", "t", "status", "steps"):
            np.testing.assert_array_equal(getattr(batch, field)[i], getattr(alone, field)[0])
        np.testing.assert_array_equal(batch.paths[i][0], alone.paths[0][0])
        np.testing.assert_array_equal(batch.paths[i][1], alone.paths[0][1])


# --- integrate_at ---


def test_integrate_at_lands_on_the_output_times():
    # y' = λ y has y(t) = y0 e^{λt}; rows with different rates take different steps.
    rates = np.array([-2.0, 0.5, 3.0])
    t_out = np.linspace(0.0, 1.0, 7)

    def rhs(y, rows):
        return rates[rows, None] * y, np.zeros(rows.size, dtype=bool)

    Y, stop = ode.integrate_at(rhs, np.ones((3, 1)), t_out, rtol=1e-10, atol=1e-12)
    exact = np.exp(rates[:, None] * t_out[None, :])[..., None]
    # Local error control at rtol 1e-10 over ~10 steps: measured 5.9e-11 relative; 1e-9 allowed.
    np.testing.assert_allclose(Y, exact, rtol=1e-9, atol=0)
    assert stop.tolist() == [-1, -1, -1]


def test_integrate_at_lands_exactly_on_uneven_output_times():
    # The time rides along as a component (τ' = 1): it must come out as the output
    # times themselves (τ is summed exactly up to rounding), not nearby times.
    t_out = np.array([0.0, 1e-4, 0.0105, 0.3, 0.31, 2.0, 2.000001, 5.0])
    rates = np.array([-1.0, 0.7, -4.0])

    def rhs(y, rows):
        return np.stack([rates[rows] * y[:, 0], np.ones(len(y))], axis=1), np.zeros(len(y), bool)

    rtol, atol = 1e-8, 1e-14
    Y, stop = ode.integrate_at(rhs, np.tile([1.0, 0.0], (3, 1)), t_out, rtol=rtol, atol=atol)
    assert stop.tolist() == [-1, -1, -1]
    # Rounding of sums of steps up to t = 5 (ulp 8.9e-16; measured 3.6e-15): 1e-14 allowed.
    np.testing.assert_allclose(Y[:, :, 1], np.broadcast_to(t_out, (3, 8)), rtol=0, atol=1e-14)
    # Local error ≤ atol + rtol |y| per step, a few dozen steps, growth e^{0.7·5} ≈ 33 at
    # most: the global error is a small multiple of that scale (measured 2.5; bound 100).
    exact = np.exp(rates[:, None] * t_out)
    assert np.max(np.abs(Y[:, :, 0] - exact) / (atol + rtol * exact)) < 100


def test_integrate_at_stops_a_row_at_the_bad_set_and_repeats_its_last_output():
    # y' = 1 from 0; the set y > 0.55 is bad: the row reaches t = 0.5 and no further.
    t_out = np.linspace(0.0, 1.0, 11)

    def rhs(y, rows):
        return np.ones_like(y), (y[:, 0] > 0.55) & (rows == 0)

    Y, stop = ode.integrate_at(rhs, np.zeros((2, 1)), t_out, rtol=1e-8, atol=1e-10)
    assert stop.tolist() == [6, -1]
    # y' = 1 is integrated exactly but for the rounding of sums ≤ 1 (measured 1.1e-16).
    np.testing.assert_allclose(Y[0, :6, 0], t_out[:6], atol=1e-15)
    np.testing.assert_array_equal(Y[0, 6:, 0], Y[0, 5, 0])
    np.testing.assert_allclose(Y[1, :, 0], t_out, atol=1e-15)


def test_integrate_at_reports_a_bad_start_at_index_zero():
    def rhs(y, rows):
        return np.zeros_like(y), np.ones(rows.size, dtype=bool)

    Y, stop = ode.integrate_at(rhs, np.ones((1, 2)), np.linspace(0, 1, 3), rtol=1e-8, atol=1e-10)
    assert stop.tolist() == [0]
    np.testing.assert_array_equal(Y, 1.0)


def test_integrate_at_out_of_steps_stops_like_a_bad_row():
    # Each step is at most ×10 longer than the last; from the initial step (~1e-3 here)
    # three steps cannot reach t = 10.
    def rhs(y, rows):
        return -y, np.zeros(len(y), bool)

    t_out = np.array([0.0, 1e-4, 10.0])
    Y, stop = ode.integrate_at(rhs, np.ones((2, 1)), t_out, rtol=1e-6, atol=1e-9, max_steps=3)
    assert stop.tolist() == [2, 2]
    np.testing.assert_array_equal(Y[:, 2], Y[:, 1])
    # One step of h = 1e-4: truncation ~h⁶/720 ≈ 1e-27, so only rounding (measured 0).
    np.testing.assert_allclose(Y[:, 1, 0], np.exp(-1e-4), rtol=1e-15)
