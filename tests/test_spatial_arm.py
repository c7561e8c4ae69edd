"""Spatial arms: kinematics against pinocchio, DH tables, the pose task's error (issue 29)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fttools.errors import UnreachableTargetError, UnsupportedArmError
from fttools.model.robots import ROBOTS, example_robot_data_dir, from_dh, from_urdf, robot
from fttools.model.so3 import so3_exp, so3_log
from fttools.model.spatial import SpatialArm

#: Round-off of a chain of seven 4×4 products and the pinocchio's own: a few ulps of a
#: metre (the issue asks ≤ 1e-12 m / rad).
KINEMATICS_TOL = 1e-12
#: The Panda's modified DH table (Franka's documentation) and its flange, 0.107 m on.
PANDA_DH = {
    "a": [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088],
    "d": [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0],
    "alpha": [0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2],
}
FLANGE = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.107], [0, 0, 0, 1.0]])


@pytest.fixture(scope="module")
def panda():
    return robot("panda")


@pytest.fixture(scope="module")
def configurations():
    return np.random.default_rng(29).uniform(-np.pi, np.pi, (10_000, 7))


def _pinocchio_reduced(name):
    """pinocchio's own model of a named robot: every joint off the chain locked (reduced)."""
    spec = ROBOTS[name]
    model = pin.buildModelFromUrdf(str(example_robot_data_dir() / spec.urdf))
    arm = robot(name)
    keep = {model.getJointId(j) for j in arm.joint_names}
    lock = [j for j in range(1, model.njoints) if j not in keep]
    reduced = pin.buildReducedModel(model, lock, pin.neutral(model))
    base = reduced.frames[reduced.getFrameId(spec.base)]
    assert base.parentJoint == 0  # the base is fixed in the world
    return reduced, reduced.getFrameId(spec.tip), base.placement


@pytest.mark.parametrize("name", ["panda", "xarm7", "baxter-left"])
def test_kinematics_equal_pinocchios_at_ten_thousand_configurations(name, configurations):
    arm = robot(name)
    model, tip, base = _pinocchio_reduced(name)
    data = model.createData()
    p, R = arm.tool_pose(configurations)
    J = arm.jacob(configurations)
    worst = np.zeros(3)
    for k, q in enumerate(configurations):
        pin.framesForwardKinematics(model, data, q)
        M = base.actInv(data.oMf[tip])  # the tip in the base frame
        Jp = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)
        Jp = np.vstack([base.rotation.T @ Jp[:3], base.rotation.T @ Jp[3:]])
        worst = np.maximum(
            worst,
            [
                np.abs(M.translation - p[k]).max(),
                np.abs(M.rotation - R[k]).max(),
                np.abs(Jp - J[k]).max(),
            ],
        )
    assert np.all(worst <= KINEMATICS_TOL), worst


def test_the_compiled_kinematics_equal_the_numpy_reference(panda, configurations):
    compiled = panda.frames(configurations)
    reference = panda.frames(configurations, engine="numpy")
    for a, b in zip(compiled, reference, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
    assert panda.frames(configurations[0])[2].shape == (3,)
    assert panda.frames(configurations.reshape(100, 100, 7))[3].shape == (100, 100, 3, 3)
    with pytest.raises(ValueError, match="engine must be one of"):
        panda.frames(configurations[0], engine="fast")


def test_the_dh_path_equals_the_urdf_path_on_the_panda(configurations):
    dh = from_dh(**PANDA_DH, convention="modified", tool=FLANGE)
    urdf = from_urdf(example_robot_data_dir() / ROBOTS["panda"].urdf, base="panda_link0",
                     tip="panda_link8")  # fmt: skip
    for a, b in zip(dh.tool_pose(configurations), urdf.tool_pose(configurations), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=KINEMATICS_TOL)
    np.testing.assert_allclose(
        dh.jacob(configurations), urdf.jacob(configurations), rtol=0, atol=KINEMATICS_TOL
    )


def _dh_matrix(a, d, alpha, theta, convention):
    """One link's transform written out as the textbooks print it (the independent form)."""
    ca, sa, ct, st_ = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    if convention == "standard":
        return np.array(
            [[ct, -st_ * ca, st_ * sa, a * ct], [st_, ct * ca, -ct * sa, a * st_],
             [0, sa, ca, d], [0, 0, 0, 1]]
        )  # fmt: skip
    return np.array(
        [[ct, -st_, 0, a], [st_ * ca, ct * ca, -sa, -sa * d], [st_ * sa, ct * sa, ca, ca * d],
         [0, 0, 0, 1]]
    )  # fmt: skip


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_dh_tables_give_the_textbook_products(convention):
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, d, alpha, offset = rng.normal(size=(4, 7))
        arm = from_dh(a=a, d=d, alpha=alpha, offset=offset, convention=convention)
        q = rng.uniform(-np.pi, np.pi, 7)
        T = np.eye(4)
        for i in range(7):
            T = T @ _dh_matrix(a[i], d[i], alpha[i], q[i] + offset[i], convention)
        p, R = arm.tool_pose(q)
        np.testing.assert_allclose(p, T[:3, 3], rtol=0, atol=1e-13)
        np.testing.assert_allclose(R, T[:3, :3], rtol=0, atol=1e-13)


def test_the_jacobian_is_the_derivative_of_the_pose(panda):
    # Central differences of p and of log(R(q + h) R(q - h)ᵀ)/2h: truncation ~h², 1e-10.
    rng, h = np.random.default_rng(5), 1e-6
    q = rng.uniform(-np.pi, np.pi, (50, 7))
    J = panda.jacob(q)
    for k in range(7):
        dq = h * np.eye(7)[k]
        (p1, R1), (p0, R0) = panda.tool_pose(q + dq), panda.tool_pose(q - dq)
        np.testing.assert_allclose(J[:, :3, k], (p1 - p0) / (2 * h), rtol=0, atol=1e-9)
        omega = so3_log(R1 @ np.swapaxes(R0, -1, -2)) / (2 * h)
        np.testing.assert_allclose(J[:, 3:, k], omega, rtol=0, atol=1e-9)


def test_the_jacobian_derivative_and_null_vector_match_finite_differences(panda):
    rng, h = np.random.default_rng(6), 1e-6
    q = rng.uniform(-np.pi, np.pi, (20, 7))
    H, D = panda.jacob_derivative(q), panda.null_vector_derivative(q)
    for k in range(7):
        dq = h * np.eye(7)[k]
        fd = (panda.jacob(q + dq) - panda.jacob(q - dq)) / (2 * h)
        np.testing.assert_allclose(H[..., k], fd, rtol=0, atol=1e-8)
        fd_n = (panda.null_vector(q + dq, normalize=False)
                - panda.null_vector(q - dq, normalize=False)) / (2 * h)  # fmt: skip
        np.testing.assert_allclose(D[..., k], fd_n, rtol=0, atol=1e-8)
    n = panda.null_vector(q)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", panda.jacob(q), n), 0, atol=1e-14)


def test_a_four_joint_spatial_positioner_has_one_degree_of_redundancy():
    arm = from_dh(a=[0, 0.5, 0.4, 0.3], d=[0.3, 0, 0, 0], alpha=[np.pi / 2, 0, 0, 0],
                  task="position")  # fmt: skip
    assert (arm.n, arm.m, arm.redundancy) == (4, 3, 1)
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (30, 4))
    n = arm.null_vector(q)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", arm.jacob(q), n), 0, atol=1e-14)
    assert "one_redundancy" in arm.capabilities


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3.1, 3.1), min_size=3, max_size=3))
def test_log_inverts_exp_within_a_half_turn(w):
    w = np.array(w)
    if np.linalg.norm(w) >= np.pi - 1e-9:
        w *= (np.pi - 1e-6) / np.linalg.norm(w)
    np.testing.assert_allclose(so3_log(so3_exp(w)), w, rtol=0, atol=1e-12)
    R = so3_exp(w)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)


def test_log_near_and_at_a_half_turn():
    axis = np.array([2.0, -1.0, 0.5]) / np.linalg.norm([2.0, -1.0, 0.5])
    for angle in [np.pi - 1e-2, np.pi - 1e-4, np.pi - 1e-7, np.pi]:
        w = so3_log(so3_exp(angle * axis))
        np.testing.assert_allclose(so3_exp(w), so3_exp(angle * axis), atol=1e-14)
        assert np.linalg.norm(w) <= np.pi + 1e-15
    for tiny in [0.0, 1e-9, 1e-5]:
        np.testing.assert_allclose(so3_log(so3_exp(tiny * axis)), tiny * axis, atol=1e-16)


def test_the_pose_error_is_zero_at_the_pose_and_the_log_of_the_turn(panda):
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, (40, 7))
    x = panda.fkine(q)
    np.testing.assert_allclose(panda.task_error(x, q), 0, atol=1e-12)
    turn = rng.normal(size=(40, 3)) * 0.5
    p, R = panda.tool_pose(q)
    target = np.concatenate([p, so3_log(so3_exp(turn) @ R)], -1)
    np.testing.assert_allclose(panda.task_error(target, q)[:, 3:], turn, atol=1e-12)
    np.testing.assert_allclose(panda.task_difference(target, x), panda.task_error(target, q),
                               atol=1e-12)  # fmt: skip
    scaled = panda.with_task("pose", orientation_scale=0.25)
    e = panda.task_error(target, q)
    expected = np.sqrt(np.sum(e[:, :3] ** 2, -1) + 0.0625 * np.sum(e[:, 3:] ** 2, -1))
    np.testing.assert_allclose(scaled.task_distance(target, q), expected, rtol=1e-14)


def test_the_healthy_arm_converges_on_a_straight_line_in_the_pose_coordinates(panda):
    # Resolved rate q' = pinv(J) e: e = [p_d - p; log(R_d R^T)] shrinks by one factor in all
    # six coordinates (module notes), so it stays parallel to its start, to the integrator's
    # tolerance, while it falls by six orders of magnitude.
    q0 = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.8, 0.5])
    target = panda.fkine(np.array([0.5, 0.1, -0.3, -1.6, -0.2, 2.2, 0.9]))
    e0 = panda.task_error(target, q0)

    def rate(t, q):
        return np.linalg.pinv(panda.jacob(q)) @ panda.task_error(target, q)

    sol = solve_ivp(rate, (0, 14), q0, rtol=1e-11, atol=1e-12, dense_output=True)
    e = panda.task_error(target, sol.sol(np.linspace(0, 14, 50)).T)
    along = e @ e0 / (e0 @ e0)
    off_line = np.linalg.norm(e - along[:, None] * e0, axis=-1)
    assert along[-1] < 1e-5 and np.all(np.diff(along) < 0)
    assert off_line.max() <= 1e-8 * np.linalg.norm(e0)


def test_arms_round_trip_and_compare(panda):
    again = SpatialArm.from_dict(panda.to_dict())
    assert again == panda and hash(again) == hash(panda)
    np.testing.assert_array_equal(again.joint_limits, panda.joint_limits)
    assert panda.with_task("position") != panda
    kinova = robot("kinova")
    assert np.isinf(kinova.joint_limits[0]).all()  # a continuous joint has no limits
    assert SpatialArm.from_dict(kinova.to_dict()) == kinova


def test_joint_limits_come_from_the_urdf(panda):
    np.testing.assert_array_equal(panda.joint_limits[3], [-3.0718, -0.0698])
    np.testing.assert_array_equal(panda.joint_limits[5], [-0.0175, 3.7525])


def test_bad_arms_and_targets_are_refused_by_name(panda, tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="unknown robot 'franka'; known:"):
        robot("franka")
    path = example_robot_data_dir() / ROBOTS["panda"].urdf
    with pytest.raises(ValueError, match=r"tip frame 'hand' is not in panda\.urdf"):
        from_urdf(path, tip="hand")
    with pytest.raises(ValueError, match="base frame 'panda_hand' is not on the chain"):
        from_urdf(path, base="panda_hand", tip="panda_link3")
    with pytest.raises(ValueError, match="URDF file not found"):
        from_urdf(tmp_path / "none.urdf", tip="x")
    # A finger's prismatic joint on the chain.
    with pytest.raises(ValueError, match=r"'panda_finger_joint1' is a PY joint; .* revolute"):
        from_urdf(path, tip="panda_leftfinger")
    with pytest.raises(ValueError, match=r"placements must have shape \(n \+ 1, 4, 4\)"):
        SpatialArm(np.tile(np.eye(4), (3, 1, 1)), np.tile([0, 0, 1.0], (3, 1)))
    with pytest.raises(ValueError, match="unit vector"):
        SpatialArm(np.tile(np.eye(4), (4, 1, 1)), [[0, 0, 2.0]] * 3)
    with pytest.raises(ValueError, match="joint_limits must be 3 pairs"):
        SpatialArm(panda.placements[:4], panda.axes[:3], task="position",
                   joint_limits=[[1, 0]] * 3)  # fmt: skip
    with pytest.raises(ValueError, match="a pose task needs at least 6 joints"):
        SpatialArm(panda.placements[:4], panda.axes[:3])
    with pytest.raises(ValueError, match="convention must be one of"):
        from_dh(a=[1], d=[0], alpha=[0], convention="craig")
    with pytest.raises(ValueError, match="DH column 'd' must hold 2 finite numbers"):
        from_dh(a=[1, 1], d=[0], alpha=[0, 0])
    with pytest.raises(UnreachableTargetError, match="out of reach: its distance from joint 1"):
        panda.check_reachable([2.0, 0, 0.3, 0, 0, 0])
    with pytest.raises(UnsupportedArmError, match=r"this arm \(kinova\) has 6 joints"):
        robot("kinova").require("one_redundancy", "the self-motion manifolds")
    monkeypatch.setattr("sys.path", [str(tmp_path)])
    with pytest.raises(FileNotFoundError, match="pip install example-robot-data"):
        example_robot_data_dir()


def test_the_healthy_paths_follow_the_straight_line_of_the_pose_error(panda):
    # fttools' nominal trajectories (eq. 6) for a spatial pose: the error to the target falls
    # as (1 - s) e0 in all six coordinates, and the path ends on the target. Before the line
    # was the rotation vectors' sum, which is no rotation's path: the corrector pulled the
    # arm to another orientation.
    from fttools.theory.healthy import healthy_motion

    q0 = np.array([0.1, -0.4, 0.2, -2.0, 0.3, 1.8, 0.5])
    target = panda.fkine(np.array([0.5, 0.1, -0.3, -1.6, -0.2, 2.2, 0.9]))
    path = healthy_motion(panda, q0, target, n_points=11)
    e0 = panda.task_error(target, q0)
    along = panda.task_error(target, path.q)
    np.testing.assert_allclose(along, (1 - path.s)[:, None] * e0, rtol=0, atol=1e-9)
    assert panda.task_distance(target, path.q[-1]) <= 1e-9
    line = panda.task_line(panda.fkine(q0), e0, 0.5)
    np.testing.assert_allclose(panda.task_error(target, path.q[5]), 0.5 * e0, atol=1e-9)
    np.testing.assert_allclose(panda.task_difference(line, path.x[5]), 0, atol=1e-9)
