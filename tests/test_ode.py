"""The batched Dormand–Prince integrators behind the simulations (fttools.ode)."""

import numpy as np

from fttools import ode


def test_integrate_at_lands_on_the_output_times():
    # y' = λ y has y(t) = y0 e^{λt}; rows with different rates take different steps.
    rates = np.array([-2.0, 0.5, 3.0])
    t_out = np.linspace(0.0, 1.0, 7)

    def rhs(y, rows):
        return rates[rows, None] * y, np.zeros(rows.size, dtype=bool)

    Y, stop = ode.integrate_at(rhs, np.ones((3, 1)), t_out, rtol=1e-10, atol=1e-12)
    exact = np.exp(rates[:, None] * t_out[None, :])[..., None]
    # Local error control at rtol 1e-10 over ~10 steps: 1e-8 relative is generous.
    np.testing.assert_allclose(Y, exact, rtol=1e-8, atol=0)
    assert stop.tolist() == [-1, -1, -1]


def test_integrate_at_stops_a_row_at_the_bad_set_and_repeats_its_last_output():
    # y' = 1 from 0; the set y > 0.55 is bad: the row reaches t = 0.5 and no further.
    t_out = np.linspace(0.0, 1.0, 11)

    def rhs(y, rows):
        return np.ones_like(y), (y[:, 0] > 0.55) & (rows == 0)

    Y, stop = ode.integrate_at(rhs, np.zeros((2, 1)), t_out, rtol=1e-8, atol=1e-10)
    assert stop.tolist() == [6, -1]
    np.testing.assert_allclose(Y[0, :6, 0], t_out[:6], atol=1e-12)
    np.testing.assert_array_equal(Y[0, 6:, 0], Y[0, 5, 0])
    np.testing.assert_allclose(Y[1, :, 0], t_out, atol=1e-12)


def test_integrate_at_reports_a_bad_start_at_index_zero():
    def rhs(y, rows):
        return np.zeros_like(y), np.ones(rows.size, dtype=bool)

    Y, stop = ode.integrate_at(rhs, np.ones((1, 2)), np.linspace(0, 1, 3), rtol=1e-8, atol=1e-10)
    assert stop.tolist() == [0]
    np.testing.assert_array_equal(Y, 1.0)
