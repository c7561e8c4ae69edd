"""The six measures of §V from per-point guarantees (fttools.analysis.measures)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fttools.analysis.measures import (
    MEASURES,
    configuration_fractions,
    joint_labels,
    measures_from_fractions,
    trajectory_weights,
)


def test_labels_put_the_arbitrary_joint_first():
    assert joint_labels(3) == ("any", "1", "2", "3")


class TestWeights:
    def test_task_length_is_the_trapezoid_rule_on_even_samples(self):
        w = trajectory_weights(np.zeros((2, 3, 5)))
        np.testing.assert_allclose(w, [[0.25, 0.5, 0.25]] * 2, rtol=0, atol=1e-15)

    def test_joint_length_weights_by_arc_length(self):
        # Segments of joint-space length 1 and 3: weights ½·(1, 1+3, 3)/4.
        q = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0]])
        np.testing.assert_allclose(trajectory_weights(q, "joint"), [0.125, 0.5, 0.375], atol=1e-15)

    def test_a_trajectory_of_zero_length_gets_even_weights(self):
        np.testing.assert_allclose(trajectory_weights(np.ones((3, 3)), "joint"), [0.25, 0.5, 0.25])

    @pytest.mark.parametrize("bad", [{"length": "time"}, {"q": np.zeros((1, 3))}])
    def test_bad_input(self, bad):
        kw = {"q": np.zeros((4, 3)), "length": "task"} | bad
        with pytest.raises(ValueError):
            trajectory_weights(**kw)


def test_fractions_integrate_point_flags():
    flags = np.array([[True], [True], [False]])
    fraction, full = configuration_fractions(flags, trajectory_weights(np.zeros((3, 1))))
    np.testing.assert_allclose(fraction, [0.75], atol=1e-15)
    assert full.tolist() == [False]


class TestMeasures:
    def test_hand_computed_values_relative_to_the_trajectory(self):
        # Sample 0: three configurations; sample 1: none.
        rf = np.array([[1.0], [0.5], [0.0]])
        rfull = np.array([[True], [False], [False]])
        cf = np.array([[1.0], [0.25], [0.0]])
        cfull = np.array([[True], [False], [False]])
        m = measures_from_fractions(
            np.zeros(3, int), 2, rf, rfull, cf, cfull, convergence_base="trajectory"
        )
        got = {k: float(v[0, 0]) for k, v in m.items()}
        expected = {"R100": 100 / 3, "Ravg": 50.0, "Rsens": 100.0}
        expected |= {"F100": 100 / 3, "Favg": 125 / 3, "Fsens": 100.0}
        assert got == pytest.approx(expected, rel=1e-12)
        assert all(np.isnan(m[k][1, 0]) for k in MEASURES)

    def test_relative_to_the_reachable_portion(self):
        rf = np.array([[1.0], [0.5], [0.0]])
        rfull = np.array([[True], [False], [False]])
        cf = np.array([[0.5], [0.5], [0.0]])
        cfull = np.array([[False], [False], [False]])
        m = measures_from_fractions(
            np.zeros(3, int), 1, rf, rfull, cf, cfull, convergence_base="reachable"
        )
        # F100: 0 of the 1 fully reachable; Favg over the 2 with reachable length:
        # ratios 0.5 and 1.0; Fsens their spread.
        assert [float(m[k][0, 0]) for k in ("F100", "Favg", "Fsens")] == pytest.approx(
            [0.0, 75.0, 50.0]
        )

    def test_reachable_base_is_undefined_without_reachable_length(self):
        z = np.zeros((2, 1))
        f = np.zeros((2, 1), dtype=bool)
        m = measures_from_fractions(np.zeros(2, int), 1, z, f, z, f, convergence_base="reachable")
        assert np.isnan(m["F100"][0, 0]) and np.isnan(m["Favg"][0, 0])
        assert m["R100"][0, 0] == 0.0

    def test_empty_value(self):
        m = measures_from_fractions(
            np.zeros(0, int), 1, np.zeros((0, 1)), np.zeros((0, 1), bool),
            np.zeros((0, 1)), np.zeros((0, 1), bool), empty_value=0.0,
        )  # fmt: skip
        assert all(m[k][0, 0] == 0.0 for k in MEASURES)

    def test_bad_base(self):
        with pytest.raises(ValueError, match="convergence_base"):
            measures_from_fractions(
                np.zeros(0, int), 1, np.zeros((0, 1)), np.zeros((0, 1), bool),
                np.zeros((0, 1)), np.zeros((0, 1), bool), convergence_base="path",
            )  # fmt: skip

    @given(
        arrays(np.bool_, (6, 9, 2)),
        arrays(np.bool_, (6, 9, 2)),
        arrays(np.int64, 6, elements=st.integers(0, 2)),
    )
    def test_convergence_measures_never_exceed_reachability(self, reach, extra, owner):
        # A convergence guarantee implies reachability, so F ≤ R relative to the whole
        # trajectory (relative to the reachable portion F may exceed R).
        conv = reach & extra
        w = trajectory_weights(np.zeros((6, 9, 1)))
        rf, rfull = configuration_fractions(reach, w)
        cf, cfull = configuration_fractions(conv, w)
        m = measures_from_fractions(owner, 3, rf, rfull, cf, cfull, convergence_base="trajectory")
        for r, f in (("R100", "F100"), ("Ravg", "Favg")):
            ok = ~np.isnan(m[r])
            assert np.all(m[f][ok] <= m[r][ok] + 1e-12)
        for name in MEASURES:
            values = m[name][~np.isnan(m[name])]
            assert np.all((values >= 0) & (values <= 100 + 1e-12))


class TestEdges:
    def test_two_samples_and_messages(self):
        np.testing.assert_allclose(trajectory_weights(np.zeros((2, 3))), [0.5, 0.5], atol=0)
        with pytest.raises(ValueError, match=r"^length must be one of 'task', 'joint'"):
            trajectory_weights(np.zeros((4, 3)), "time")
        with pytest.raises(ValueError, match=r"^a trajectory needs at least 2 samples, got 1"):
            trajectory_weights(np.zeros((1, 3)))
        with pytest.raises(ValueError, match=r"^convergence_base must be one of"):
            measures_from_fractions(
                np.zeros(0, int), 1, np.zeros((0, 1)), np.zeros((0, 1), bool),
                np.zeros((0, 1)), np.zeros((0, 1), bool), convergence_base="path",
            )  # fmt: skip

    def test_task_length_ignores_the_joint_path(self):
        q = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0]])
        np.testing.assert_allclose(trajectory_weights(q), [0.25, 0.5, 0.25], rtol=0, atol=0)

    def test_batches_of_trajectories(self):
        # One moving and one still trajectory in a batch: each normalised on its own.
        q = np.zeros((2, 3, 2))
        q[0] = [[0.0, 0.0], [3.0, 4.0], [3.0, 16.0]]  # segments of length 5 and 12
        w = trajectory_weights(q, "joint")
        expected = [[5 / 34, 0.5, 12 / 34], [0.25, 0.5, 0.25]]
        np.testing.assert_allclose(w, expected, rtol=0, atol=1e-15)  # a few ulps
        w4 = trajectory_weights(np.zeros((2, 3, 4, 5)))
        assert w4.shape == (2, 3, 4)
        np.testing.assert_allclose(w4, np.broadcast_to([1 / 6, 1 / 3, 1 / 3, 1 / 6], w4.shape))

    def test_full_guarantee_is_a_fraction_of_exactly_one(self):
        # Eleven equal weights whose dot product with ones rounds to 1 + 1 ulp: the fraction
        # of an all-True trajectory is still exactly 1.
        w = np.full(11, 0.3)
        w /= w.sum()
        assert w @ np.ones(11) > 1.0
        fraction, full = configuration_fractions(np.ones((11, 2), dtype=bool), w)
        assert fraction.tolist() == [1.0, 1.0] and full.tolist() == [True, True]

    def test_one_configuration_is_a_sample(self):
        rf, rfull = np.array([[0.5]]), np.array([[False]])
        m = measures_from_fractions(np.array([1]), 2, rf, rfull, rf, rfull)
        assert np.isnan(m["Ravg"][0, 0]) and m["Ravg"][1, 0] == 50.0 and m["Favg"][1, 0] == 100.0

    def test_f100_counts_only_fully_reachable_configurations(self):
        # Configuration 1 "converges" all along without being fully reachable (inconsistent
        # flags): relative to the reachable portion it does not count.
        rf = np.array([[1.0], [0.5]])
        rfull = np.array([[True], [False]])
        cfull = np.array([[False], [True]])
        m = measures_from_fractions(np.zeros(2, int), 1, rf, rfull, rf, cfull)
        assert m["F100"][0, 0] == 0.0

    def test_convergent_share_is_capped_at_the_reachable_length(self):
        # More convergent than reachable length (inconsistent flags): the share is at most 1.
        rf, cf = np.array([[0.5], [0.25]]), np.array([[0.75], [0.25]])
        full = np.zeros((2, 1), dtype=bool)
        m = measures_from_fractions(np.zeros(2, int), 1, rf, full, cf, full)
        assert m["Favg"][0, 0] == 100.0 and m["Fsens"][0, 0] == 0.0
