"""The paper's stated facts, typed once.

Every number Goel, Maciejewski & Balakrishnan state for their examples lives
here, with where they state it; tests, notebooks, doctests and the command line
take them from this module instead of typing them again. Where the paper leaves a
value open (the ``x_d`` of Figs. 2–3, the grid behind its 2032 samples), the
constant says so and is our reading.

Arrays are read-only, so that no caller can change a fact for everybody else.

Examples
--------
>>> from fttools import PlanarArm, paper
>>> from fttools.theory.boxes import bounding_boxes
>>> box = bounding_boxes(PlanarArm(paper.LINKS), paper.XD)[0]
>>> bool(abs(box.bounds_deg() - paper.BOX_BOUNDS_DEG).max() <= paper.BOX_BOUNDS_TOL_DEG)
True
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "BOX_BOUNDS_DEG",
    "BOX_BOUNDS_TOL_DEG",
    "FIG1_MANIFOLDS",
    "FIG1_XD",
    "FIG2_ANGLE_DEG",
    "FIG2_JOINT",
    "FIG3_JOINT",
    "FIG4_MEASURES",
    "GRID_SAMPLES",
    "GRID_SIZE",
    "LINKS",
    "XD",
    "XD_MANIFOLDS",
]


def _fact(values) -> np.ndarray:
    arr = np.array(values, dtype=np.float64)
    arr.setflags(write=False)
    return arr


#: The arm of every example: 3-DOF planar, unit link lengths (§III–§V).
LINKS = _fact([1.0, 1.0, 1.0])

#: The desired position of the workspace example, ``x_d = [1.5 1.5]ᵀ`` (§V).
XD = _fact([1.5, 1.5])
#: :data:`XD` has one self-motion manifold: "the single self-motion manifold corresponding
#: to x_d" (§V).
XD_MANIFOLDS = 1

#: The bounds of ``B_xd`` for :data:`XD`, degrees, rows joints 1–3 (§V).
BOX_BOUNDS_DEG = _fact([[-24.30, 114.30], [-111.80, 111.80], [-111.80, 111.80]])
#: The bounds are stated to two decimals: half a unit of the last digit.
BOX_BOUNDS_TOL_DEG = 0.005

#: The end-effector position of Fig. 1, ``x_des = [−0.65 0.35]ᵀ``.
FIG1_XD = _fact([-0.65, 0.35])
#: Fig. 1(b) speaks of "one of the two self-motion manifolds".
FIG1_MANIFOLDS = 2

#: Fig. 2: "a failure of Joint 2 at 45°" (its ``x_d`` is unstated; we use :data:`XD`).
FIG2_JOINT = 2
FIG2_ANGLE_DEG = 45.0

#: Fig. 3: "stationary curves for Joint 1 failures" (``x_d`` unstated; we use :data:`XD`).
FIG3_JOINT = 1

#: "The workspace ... is sampled on an equally spaced square grid, using 2032 samples" (§V).
GRID_SAMPLES = 2032
#: Points per side of our grid over ``[−3, 3]²`` that gives exactly :data:`GRID_SAMPLES`
#: reachable samples (our reading: the paper does not state the grid).
GRID_SIZE = 52

#: The measures shaded in Fig. 4, in the order of its panels (arbitrary joint failures).
FIG4_MEASURES = ("R100", "F100", "Ravg", "Rsens")
