"""Rough edges of the library as a user meets them (issue 26, item 19).

Each test names what a user sees: a repr that shows what an object is and stays
short, and errors that name the user's own argument, path or keyword.
"""

from __future__ import annotations

import numpy as np
import pytest

from fttools import ControlLaw, PlanarArm, paper

ARM = PlanarArm(paper.LINKS)
SMALL = {"configs": 2, "n_points": 5}


# ------------------------------------------------------------ 1. ControlLaw's repr
@pytest.mark.parametrize(
    "law, text",
    [
        (ControlLaw(), "ControlLaw(gain=1.0, max_speed=None)"),
        (ControlLaw(gain=2.0, max_speed=0.5), "ControlLaw(gain=2.0, max_speed=0.5)"),
        (
            ControlLaw(gain=2.0, weight=[1.0, 2.0, 4.0]),
            "ControlLaw(gain=2.0, max_speed=None, weight=[1.0, 2.0, 4.0])",
        ),
        (
            ControlLaw(weight=np.diag([1.0, 2.0, 4.0])),  # a diagonal matrix: its diagonal
            "ControlLaw(gain=1.0, max_speed=None, weight=[1.0, 2.0, 4.0])",
        ),
        (
            ControlLaw(weight=[[2.0, 1.0], [1.0, 2.0]]),
            "ControlLaw(gain=1.0, max_speed=None, weight=[[2.0, 1.0], [1.0, 2.0]])",
        ),
    ],
)
def test_the_repr_of_a_law_shows_its_weight_and_evaluates_to_it(law, text):
    assert repr(law) == text
    assert eval(repr(law), {"ControlLaw": ControlLaw}) == law


def test_laws_that_differ_only_in_weight_have_different_reprs():
    assert repr(ControlLaw(weight=[1.0, 1.0, 2.0])) != repr(ControlLaw(weight=[1.0, 1.0, 1.0]))
    assert repr(ControlLaw(weight=np.eye(3))) != repr(ControlLaw())
