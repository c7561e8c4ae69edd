"""The Panda's sink ranges against motions simulated outside fttools (issue 29, §IV-C).

The brute force is pinocchio's kinematics, ``numpy.linalg.pinv`` and scipy's LSODA,
none of fttools' field: the failed arm moves by ``q̇ = P pinv(J) e``,
``e = [p_d − p; log₃(R_d Rᵀ)]`` (pinocchio's ``log3``). At lock angles inside a
joint's sink range the scan's sinks attract the simulated motion from a perturbed
start; at angles outside it every erroneous rest point of the slice repels it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from fttools.model.robots import ROBOTS, example_robot_data_dir, robot
from fttools.theory.sink_scan_numeric import scan_sink_range_numeric
from fttools.theory.sinks import is_sink, restricted_jacobian
from fttools.theory.stationary import rest_configurations

Q_GOAL = np.array([0.5, -0.2, 0.0, -1.7, 0.1, 2.1, 0.3])
#: Test angles stay this far (radians, 3°) from the range's ends: the classification of an
#: angle next to an end is the bisection's business (1e-9 rad), not a simulation's.
END_MARGIN = np.radians(3.0)
#: The perturbation of a rest point (radians, per joint) and how long a motion runs (s):
#: the Panda's slowest sinks here contract at ~0.05/s, so 400 s shrinks 1e-2 to ~1e-10.
KICK = 1e-2
HORIZON = 400.0
#: A motion this far (radians) from the rest point it was kicked off has left it: it is
#: stopped there (a saddle's motion may run on into a singular configuration, where the
#: integration would crawl).
LEAVE = 0.2


class PinocchioFailedArm:
    """The failed Panda's motion from pinocchio's kinematics alone (the independent side)."""

    def __init__(self, goal_q):
        spec = ROBOTS["panda"]
        model = pin.buildModelFromUrdf(str(example_robot_data_dir() / spec.urdf))
        fingers = [model.getJointId(f"panda_finger_joint{k}") for k in (1, 2)]
        self.model = pin.buildReducedModel(model, fingers, pin.neutral(model))
        self.data = self.model.createData()
        self.tip = self.model.getFrameId(spec.tip)
        self.goal = self._pose(goal_q)

    def _pose(self, q):
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.tip].copy()

    def error(self, q):
        M = self._pose(q)
        return np.concatenate(
            [self.goal.translation - M.translation, pin.log3(self.goal.rotation @ M.rotation.T)]
        )

    def rate(self, q, joint):
        J = pin.computeFrameJacobian(self.model, self.data, q, self.tip, pin.LOCAL_WORLD_ALIGNED)
        v = np.linalg.pinv(J) @ self.error(q)
        v[joint - 1] = 0.0
        return v

    def run(self, q0, joint, rest):
        """Where the motion from ``q0`` ends: back at ``rest``, or stopped once it has left."""

        def left(t, q):
            return LEAVE - np.linalg.norm(np.angle(np.exp(1j * (q - rest))))

        left.terminal = True
        sol = solve_ivp(
            lambda t, q: self.rate(q, joint), (0.0, HORIZON), q0, method="LSODA",
            rtol=1e-10, atol=1e-12, events=left,
        )  # fmt: skip
        return sol.y[:, -1]


@pytest.fixture(scope="module")
def setting():
    arm = robot("panda")
    goal = arm.fkine(Q_GOAL)
    # The default scan, the one users get (a coarser one misses part of joint 6's range).
    ranges = [scan_sink_range_numeric(arm, goal, j) for j in range(1, 8)]
    return arm, goal, ranges, PinocchioFailedArm(Q_GOAL)


def _test_angles(angle_set):
    """One angle inside the range and one outside, each ``END_MARGIN`` from every end."""
    grid = np.radians(np.arange(-177.5, 180.0, 5.0))
    ends = np.array([a for arc in angle_set.intervals for a in arc])
    far = [
        t
        for t in grid
        if not len(ends) or np.min(np.abs(np.angle(np.exp(1j * (t - ends))))) > END_MARGIN
    ]
    inside = [t for t in far if angle_set.contains(t)]
    outside = [t for t in far if not angle_set.contains(t)]
    return inside[len(inside) // 2 : len(inside) // 2 + 1], outside[
        len(outside) // 2 : len(outside) // 2 + 1
    ]


@pytest.mark.parametrize("joint", range(1, 8))
def test_the_sink_range_agrees_with_motions_simulated_by_pinocchio_and_scipy(setting, joint):
    arm, goal, ranges, brute = setting
    inside, outside = _test_angles(ranges[joint - 1])
    rng = np.random.default_rng(joint)
    for angle in inside + outside:
        points = [p for p in rest_configurations(arm, goal, joint, angle) if not p.at_target]
        q = np.array([p.q for p in points]).reshape(-1, 7)
        sinks = (
            is_sink(np.linalg.eigvals(restricted_jacobian(arm, q, goal, joint))) if len(q) else []
        )
        assert any(sinks) == (angle in inside)
        for q_rest, sink in zip(q, sinks, strict=True):
            kick = rng.normal(size=7) * KICK
            kick[joint - 1] = 0.0
            end = brute.run(q_rest + kick, joint, q_rest)
            back = np.linalg.norm(np.angle(np.exp(1j * (end - q_rest))))
            # A sink draws the motion back; a saddle or source sends it away.
            assert (back < 1e-6) == bool(sink), (joint, np.degrees(angle), back, sink)
