"""The measures within a time budget against a brute force that simulates every reachable lock.

Issue 26: F within a budget disagreed with a brute force on arms other than the one the
prediction was calibrated on (arm 0.6 1 0.8, x_d = (1.2, 0.9), T = 40: F100 of joint 3
39.74 % against 32.05 %: joint-3 locks near q3 = 0 predicted to arrive in time, never
simulated, end singular within a second; on the unit arm a lock predicted 39.6–75.2 s
takes 6 578 s). A truth sweep with the budget computes both, point by point and joint by
joint: ``F`` (the procedure) and ``T`` (every lock simulated to the end, its arrival
measured). Here they must agree exactly — no false claim (F but not T), no miss (T but not
F) — on three arms and two budgets each; ``tools/budget_brute_force.py`` runs the same
comparison at larger sizes.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_tool

tool = load_tool("budget_brute_force")

#: Small enough for the suite (each case a few seconds), large enough that every
#: joint has guaranteed locks decided each way at both budgets.
SIZE = {"grid": 8, "configs": 4, "points": 6}


@pytest.mark.parametrize(
    "links, xd, budget",
    [(links, xd, budget) for links, xd, budgets in tool.CASES for budget in budgets],
)
def test_budgeted_measures_agree_with_the_brute_force(links, xd, budget):
    row = tool.compare(links, xd, budget, **SIZE)
    assert row["false_claims"] == [0, 0, 0] and row["missed"] == [0, 0, 0], row
    for case in ("any", "1", "2", "3"):
        for f, t in (("F100", "T100"), ("Favg", "Tavg")):
            assert row[case][f] == row[case][t] or (
                np.isnan(row[case][f]) and np.isnan(row[case][t])
            ), (case, f, row[case])
    # The comparison is not empty: guaranteed locks were decided by the budget.
    assert 0 < row["time_checks"]
