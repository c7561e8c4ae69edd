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

from fttools.model.field import SINGULAR_RCOND
from fttools.model.robots import ROBOTS, example_robot_data_dir, robot
from fttools.theory.sink_scan_numeric import scan_sink_range_numeric
from fttools.theory.sinks import is_sink, restricted_jacobian
from fttools.theory.stationary import rest_configurations

Q_GOAL = np.array([0.5, -0.2, 0.0, -1.7, 0.1, 2.1, 0.3])
#: Test angles stay this far (radians, 3°) from the range's ends: the classification of an
#: angle next to an end is the bisection's business (1e-9 rad), not a simulation's.
END_MARGIN = np.radians(3.0)
#: The perturbation of a rest point (radians, per joint).
KICK = 1e-2
#: How long a motion runs: this many time constants of the rest point's slowest mode (its
#: eigenvalue of smallest |Re| among the attracting ones for a sink, the largest repelling
#: one otherwise), so that a sink's motion shrinks by e^-30 and a saddle's unstable part
#: grows by e^30 — whatever the rates (the Panda's here run from 1e-3/s to 3/s).
TIME_CONSTANTS = 30.0
#: A motion this far (radians) from the rest point it was kicked off has left it: it is
#: stopped there (a saddle's motion may run on into a singular configuration, where the
#: integration would crawl).
LEAVE = 0.2
#: Rest points whose orientation error is within this of a half turn (radians) are not
#: simulated: there the rotation vector of R_d R^T meets the logarithm's cut, the field is
#: discontinuous (in fttools and in pinocchio's log3 alike) and no integrator follows a
#: motion across it; they are saddles of the failed arm's field on one side of the cut.
NEAR_CUT = 0.05
#: A motion that needs more evaluations of its rate than this is reported, not waited for
#: (the motions here take a few thousand).
MAX_EVALUATIONS = 100_000


class _TooLong(Exception):
    pass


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

    def run(self, q0, joint, rest, horizon):
        """Where the motion from ``q0`` ends: back at ``rest``, or stopped once it has left."""

        def left(t, q):
            return LEAVE - np.linalg.norm(np.angle(np.exp(1j * (q - rest))))

        def singular(t, q):
            # fttools' singular rule (SINGULAR_RCOND): a motion drawn into a singularity of J
            # stops there, in both; it has left the rest point.
            J = pin.computeFrameJacobian(
                self.model, self.data, q, self.tip, pin.LOCAL_WORLD_ALIGNED
            )
            s = np.linalg.svd(J, compute_uv=False)
            return s[-1] / s[0] - SINGULAR_RCOND

        left.terminal = singular.terminal = True
        count = [0]

        def rate(t, q):
            count[0] += 1
            if count[0] > MAX_EVALUATIONS:
                raise _TooLong
            return self.rate(q, joint)

        try:
            sol = solve_ivp(rate, (0.0, horizon), q0, method="LSODA", rtol=1e-10, atol=1e-12,
                            events=(left, singular))  # fmt: skip
        except _TooLong:
            pytest.fail(f"the motion from {q0.tolist()} took over {MAX_EVALUATIONS} evaluations")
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
    if len(ends):
        gaps = np.abs(np.angle(np.exp(1j * (grid[:, None] - ends[None, :]))))
        grid = grid[np.min(gaps, axis=1) > END_MARGIN]
    inside = [t for t in grid if angle_set.contains(t)]
    outside = [t for t in grid if not angle_set.contains(t)]
    return [inside[len(inside) // 2]] if inside else [], [
        outside[len(outside) // 2]
    ] if outside else []


@pytest.mark.parametrize("joint", range(1, 8))
def test_the_sink_range_agrees_with_motions_simulated_by_pinocchio_and_scipy(setting, joint):
    arm, goal, ranges, brute = setting
    inside, outside = _test_angles(ranges[joint - 1])
    rng = np.random.default_rng(joint)
    for angle in inside + outside:
        points = [p for p in rest_configurations(arm, goal, joint, angle) if not p.at_target]
        q = np.array([p.q for p in points]).reshape(-1, 7)
        lams = np.linalg.eigvals(restricted_jacobian(arm, q, goal, joint)).reshape(-1, 6)
        sinks = is_sink(lams)
        # The scan's range says whether the slice has a sink; the slice's own rest points agree.
        assert bool(np.any(sinks)) == (angle in inside), (joint, np.degrees(angle))
        for q_rest, sink, lam in zip(q, sinks, lams, strict=True):
            if np.linalg.norm(brute.error(q_rest)[3:]) > np.pi - NEAR_CUT:
                assert not sink  # a sink on the cut would be a finding of its own
                continue
            kick = rng.normal(size=7) * KICK
            kick[joint - 1] = 0.0
            rate = np.min(-lam.real) if sink else np.max(lam.real)
            end = brute.run(q_rest + kick, joint, q_rest, TIME_CONSTANTS / rate)
            back = np.linalg.norm(np.angle(np.exp(1j * (end - q_rest))))
            # A sink draws the motion back; a saddle or source sends it away.
            assert (back < 1e-6) == bool(sink), (joint, np.degrees(angle), back, sink, lam)
