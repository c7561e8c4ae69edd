"""Plotting helpers (smoke tests on the Agg backend) and report tables."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # before pyplot: tests run without a display

import matplotlib.pyplot as plt
import numpy as np
import pytest

from fttools import PlanarArm
from fttools.plotting import (
    limits_around,
    plot_arm,
    plot_joint_path,
    plot_task_path,
    setup_joint_axes,
    setup_task_axes,
)
from fttools.report import markdown_table


@pytest.fixture
def ax():
    fig, ax = plt.subplots()
    yield ax
    plt.close(fig)


def test_plot_arm_draws_links_at_joint_positions(ax, unit_arm):
    q = np.array([[0.1, 0.2, 0.3], [1.0, -1.0, 0.5]])
    lines = plot_arm(unit_arm, q, ax)
    assert len(lines) == 2
    np.testing.assert_allclose(np.column_stack(lines[1].get_data()), unit_arm.joint_positions(q[1]))


def test_joint_path_breaks_at_the_seam(ax):
    q = np.zeros((3, 3))
    q[:, 0] = np.radians([170.0, 179.0, 189.0])  # crosses +180°
    line = plot_joint_path(q, ax, joints=(1, 2))
    x, _ = line.get_data()
    assert np.isnan(x).sum() == 1


def test_joint_path_rejects_bad_joint_numbers(ax):
    with pytest.raises(ValueError, match=r"1\.\.3"):
        plot_joint_path(np.zeros((2, 3)), ax, joints=(0, 4))


def test_axes_setup(ax):
    arm = PlanarArm([2.0, 0.5, 0.5])
    setup_task_axes(ax, arm)
    # reach × (1 + margin) rounds: measured 4.4e-16 (1 ulp of 3.45); 1e-14 allowed.
    assert ax.get_xlim() == pytest.approx((-3.45, 3.45), abs=1e-14)
    setup_joint_axes(ax, (2, 3), limits=((-10, 10), (0, 5)))
    assert ax.get_ylim() == (0, 5)
    plot_task_path(arm, np.zeros((4, 3)), ax)


def test_limits_around_is_square_and_ignores_nan():
    (x0, x1), (y0, y1) = limits_around([[0, 0], [4, 1], [np.nan, 9]], margin=0.0)
    # Sums of numbers ≤ 9: rounding ≤ ulp(9) ≈ 1.8e-15 (measured 0); 1e-14 allowed.
    assert (x1 - x0) == pytest.approx(4.0, abs=1e-14)
    assert (y1 - y0) == pytest.approx(4.0, abs=1e-14)


def test_markdown_table_checks_row_lengths():
    table = markdown_table(["a", "b"], [[1, 2.0]], ["{}", "{:.1f}"])
    assert table._repr_markdown_().splitlines()[-1] == "| 1 | 2.0 |"
    with pytest.raises(ValueError, match="expected 2"):
        markdown_table(["a", "b"], [[1]])
