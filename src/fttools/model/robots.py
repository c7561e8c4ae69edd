"""Spatial arms from where users have them: a URDF (through pinocchio), a DH table, a named robot.

* :func:`from_urdf`: the chain of revolute joints between two frames of a URDF, read by
  pinocchio (the ``pin`` package). Joints off the chain (a gripper's fingers) stay
  fixed: the arm is the reduced model of the chain. Joint limits come from the URDF.
* :func:`from_dh`: a Denavit–Hartenberg table in the standard or the modified (Craig)
  convention.
* :func:`robot`: the arms of :data:`ROBOTS`, whose URDFs ship with the
  ``example-robot-data`` package (a Franka Panda).

Each gives a :class:`~fttools.model.spatial.SpatialArm`; ``tool`` (a 4×4 transform after
the tip frame) is a parameter of all three.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fttools.model.spatial import SpatialArm

__all__ = ["RobotSpec", "example_robot_data_dir", "from_dh", "from_dh_file", "from_urdf", "robot"]

#: Where the ``example-robot-data`` wheel puts its robots, below a ``site-packages``.
_ROBOTS_SUBDIR = Path("cmeel.prefix", "share", "example-robot-data", "robots")
#: pinocchio's revolute joints about a coordinate axis (bounded and unbounded).
_AXIS_OF = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: The conventions of :func:`from_dh`.
DH_CONVENTIONS = ("standard", "modified")


@dataclass(frozen=True)
class RobotSpec:
    """A robot of :data:`ROBOTS`: its URDF below ``example-robot-data``'s robots and its frames."""

    urdf: str
    base: str
    tip: str
    about: str


#: The named robots (``fttools … --robot NAME``). The Panda's tip is the hand's tool centre
#: point (``panda_hand_tcp``, between the fingertips), where a task puts a gripper.
ROBOTS = {
    "panda": RobotSpec(
        "panda_description/urdf/panda.urdf", "panda_link0", "panda_hand_tcp",
        "Franka Emika Panda: 7 revolute joints, the hand's tool centre point",
    ),
    "xarm7": RobotSpec(
        "xarm_description/urdf/xarm7.urdf", "link_base", "link_eef",
        "UFACTORY xArm 7: 7 revolute joints, the end-effector flange",
    ),
    "baxter-left": RobotSpec(
        "baxter_description/urdf/baxter.urdf", "left_arm_mount", "left_gripper",
        "Rethink Baxter's left arm: 7 revolute joints (head and right arm fixed)",
    ),
    "kinova": RobotSpec(
        "kinova_description/robots/kinova.urdf", "j2s6s200_link_base", "j2s6s200_end_effector",
        "Kinova Jaco j2s6s200: 6 revolute joints (no degree of redundancy for a pose)",
    ),
}  # fmt: skip


def example_robot_data_dir() -> Path:
    """The folder of ``example-robot-data``'s robots, found on ``sys.path``.

    Raises
    ------
    FileNotFoundError
        If the package is not installed (``pip install example-robot-data``).
    """
    for entry in sys.path:
        candidate = Path(entry or ".") / _ROBOTS_SUBDIR
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        "example-robot-data is not installed (its robots were looked for in "
        f"<site-packages>/{_ROBOTS_SUBDIR.as_posix()}); pip install example-robot-data"
    )


def robot(name: str, *, tip: str | None = None, tool=None, **options) -> SpatialArm:
    """A robot of :data:`ROBOTS` by name, from its URDF (``options`` as :func:`from_urdf`'s).

    ``tip`` replaces the robot's own tip frame (``panda_link8``: the Panda's flange).

    Examples
    --------
    >>> from fttools.model.robots import robot
    >>> panda = robot("panda")
    >>> panda.n, panda.m, panda.joint_names[0]
    (7, 6, 'panda_joint1')
    """
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known: {sorted(ROBOTS)}")
    spec = ROBOTS[name]
    return from_urdf(
        example_robot_data_dir() / spec.urdf, base=spec.base, tip=spec.tip if tip is None else tip,
        tool=tool, name=name, **options,
    )  # fmt: skip


def _pinocchio():
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - the pinned environment has it
        raise ImportError("reading a URDF needs pinocchio: pip install pin") from exc
    return pinocchio


def _transform(se3) -> np.ndarray:
    return np.array(se3.homogeneous, dtype=np.float64)


def _joint_axis(pin, joint, name: str):
    kind = joint.shortname()
    for prefix in ("JointModelRUB", "JointModelR"):
        letter = kind[len(prefix) :]
        if kind.startswith(prefix) and letter in _AXIS_OF:
            return np.array(_AXIS_OF[letter]), prefix == "JointModelRUB"
    if kind in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        return np.array(joint.extract().axis, dtype=np.float64), "Unbounded" in kind
    raise ValueError(
        f"joint {name!r} is a {kind.removeprefix('JointModel')} joint; an arm's chain may "
        "hold revolute joints only"
    )


def from_urdf(
    path, *, tip: str, base: str | None = None, tool=None, name: str | None = None,
    task: str = "pose", orientation_scale: float = 1.0,
) -> SpatialArm:  # fmt: skip
    """The arm of the revolute joints from frame ``base`` to frame ``tip`` of a URDF.

    Parameters
    ----------
    path : path-like
        The URDF file (read by ``pinocchio.buildModelFromUrdf``).
    tip : str
        The frame (link or joint) whose pose is the task, before ``tool``.
    base : str, optional
        The frame the task is expressed in (default: the model's world frame). It must
        lie on the chain to ``tip`` before its first joint.
    tool : array_like (4, 4), optional
        A transform appended after ``tip`` (default: none).
    name, task, orientation_scale
        As :class:`~fttools.model.spatial.SpatialArm`'s (``name`` default: the file's stem).

    Raises
    ------
    ValueError
        If a frame is unknown, ``base`` is not before the chain, or the chain holds a
        joint that is not revolute.
    """
    pin = _pinocchio()
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"URDF file not found: {path}")
    model = pin.buildModelFromUrdf(str(path))
    frames = [f.name for f in model.frames]

    def frame(label, what):
        if not model.existFrame(label):
            raise ValueError(f"{what} frame {label!r} is not in {path.name}; its frames: {frames}")
        return model.frames[model.getFrameId(label)]

    tip_frame = frame(tip, "tip")
    chain = list(model.supports[tip_frame.parentJoint])
    start, base_offset = 0, np.eye(4)
    if base is not None:
        base_frame = frame(base, "base")
        if base_frame.parentJoint not in chain:
            raise ValueError(f"base frame {base!r} is not on the chain from the world to {tip!r}")
        start = chain.index(base_frame.parentJoint)
        base_offset = np.linalg.inv(_transform(base_frame.placement))
    joints = chain[start + 1 :]
    if not joints:
        raise ValueError(f"no joint moves {tip!r} relative to the base frame")
    axes, placements, limits = [], [], []
    for k, jid in enumerate(joints):
        joint = model.joints[jid]
        axis, unbounded = _joint_axis(pin, joint, model.names[jid])
        axes.append(axis)
        P = _transform(model.jointPlacements[jid])
        placements.append(base_offset @ P if k == 0 else P)
        if unbounded:
            limits.append((-np.inf, np.inf))
        else:
            iq = joint.idx_q
            limits.append((model.lowerPositionLimit[iq], model.upperPositionLimit[iq]))
    tool = np.eye(4) if tool is None else np.asarray(tool, dtype=np.float64)
    placements.append(_transform(tip_frame.placement) @ tool)
    return SpatialArm(
        placements, axes, task=task, orientation_scale=orientation_scale,
        joint_limits=limits, joint_names=[model.names[j] for j in joints],
        name=path.stem if name is None else name,
    )  # fmt: skip


def _rot_x(alpha: float) -> np.ndarray:
    c, s = np.cos(alpha), np.sin(alpha)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def _rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _shift(x: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[0, 3], T[2, 3] = x, z
    return T


def from_dh(
    *, a, d, alpha, offset=None, convention: str = "standard", base=None, tool=None,
    joint_limits=None, name: str = "DH arm", task: str = "pose", orientation_scale: float = 1.0,
) -> SpatialArm:  # fmt: skip
    """The arm of a Denavit–Hartenberg table, every joint revolute (angles in radians).

    ``standard``: link ``i`` is ``Rz(qᵢ + offsetᵢ) Tz(dᵢ) Tx(aᵢ) Rx(αᵢ)``;
    ``modified`` (Craig; the row's ``a``, ``α`` are Craig's ``a_{i−1}``, ``α_{i−1}``):
    ``Rx(αᵢ) Tx(aᵢ) Rz(qᵢ + offsetᵢ) Tz(dᵢ)``. The chain is ``base · links · tool``.

    Parameters
    ----------
    a, d, alpha, offset : array_like, shape (n,)
        The table's columns (``offset`` default zeros).
    convention : {"standard", "modified"}
    base, tool : array_like (4, 4), optional
    joint_limits, name, task, orientation_scale
        As :class:`~fttools.model.spatial.SpatialArm`'s.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.model.robots import from_dh
    >>> arm = from_dh(a=[0, 1, 1, 1], d=[0, 0, 0, 0], alpha=[np.pi / 2, 0, 0, 0], task="position")
    >>> arm.fkine([0.0, 0.0, np.pi / 2, 0.0]).round(12) + 0.0
    array([1., 0., 2.])
    """
    if convention not in DH_CONVENTIONS:
        raise ValueError(f"convention must be one of {list(DH_CONVENTIONS)}, got {convention!r}")
    columns = {"a": a, "d": d, "alpha": alpha}
    columns = {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in columns.items()}
    n = columns["a"].size
    columns["offset"] = np.zeros(n) if offset is None else np.asarray(offset, dtype=np.float64)
    for key, values in columns.items():
        if values.shape != (n,) or not np.all(np.isfinite(values)):
            raise ValueError(
                f"DH column {key!r} must hold {n} finite numbers, got {values.tolist()}"
            )
    base = np.eye(4) if base is None else np.asarray(base, dtype=np.float64)
    tool = np.eye(4) if tool is None else np.asarray(tool, dtype=np.float64)
    A, D, L, Z = (columns[k] for k in ("a", "d", "alpha", "offset"))
    placements = []
    if convention == "standard":
        before = base
        for i in range(n):
            placements.append(before @ _rot_z(Z[i]))
            before = _shift(z=D[i]) @ _shift(x=A[i]) @ _rot_x(L[i])
        placements.append(before @ tool)
    else:
        for i in range(n):
            link = _rot_x(L[i]) @ _shift(x=A[i]) @ _shift(z=D[i]) @ _rot_z(Z[i])
            placements.append(base @ link if i == 0 else link)
        placements.append(tool)
    return SpatialArm(
        placements, np.tile([0.0, 0.0, 1.0], (n, 1)), task=task,
        orientation_scale=orientation_scale, joint_limits=joint_limits, name=name,
    )  # fmt: skip


#: The keys of a DH file's ``[[joint]]`` (angles in degrees) and of its optional ``[tool]``.
_DH_JOINT_KEYS = {"a", "d", "alpha", "offset", "lower", "upper"}
_DH_TOOL_KEYS = {"xyz", "rpy"}


def from_dh_file(path, *, name: str | None = None, **options) -> SpatialArm:
    r"""The arm of a DH table written in TOML (angles in degrees, lengths in the arm's unit).

    The file holds ``convention = "standard"`` or ``"modified"``, one ``[[joint]]`` table
    per joint with ``a``, ``d``, ``alpha`` and optionally ``offset``, ``lower``, ``upper``
    (the joint's limits), and optionally ``[tool]`` with ``xyz`` and ``rpy`` (roll, pitch,
    yaw about the fixed x, y, z axes, degrees). ``options`` as :func:`from_dh`'s.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from fttools.model.robots import from_dh_file
    >>> rows = [(0, 90), (1, 0), (1, 0), (1, 0)]
    >>> text = 'convention = "standard"\n' + "".join(
    ...     f"[[joint]]\na = {a}\nd = 0\nalpha = {al}\n" for a, al in rows)
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "arm.toml"
    >>> _ = path.write_text(text)
    >>> from_dh_file(path, task="position").fkine([0, 0, 0, 0]).round(12) + 0.0
    array([3., 0., 0.])
    """
    import tomllib

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"DH file not found: {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"DH file {path.name} is not valid TOML: {exc}") from None
    joints = data.get("joint")
    if not isinstance(joints, list) or not joints:
        raise ValueError(f"DH file {path.name} has no [[joint]] tables")
    for k, joint in enumerate(joints, start=1):
        unknown = set(joint) - _DH_JOINT_KEYS
        missing = {"a", "d", "alpha"} - set(joint)
        if unknown or missing:
            raise ValueError(
                f"DH file {path.name}, joint {k}: "
                + (f"unknown keys {sorted(unknown)}" if unknown else f"missing {sorted(missing)}")
                + f" (a joint has {sorted(_DH_JOINT_KEYS)})"
            )
    column = {
        key: [float(j.get(key, 0.0)) for j in joints] for key in ("a", "d", "alpha", "offset")
    }
    limits = [
        [np.radians(j.get("lower", -np.inf)), np.radians(j.get("upper", np.inf))] for j in joints
    ]
    tool = np.eye(4)
    if "tool" in data:
        unknown = set(data["tool"]) - _DH_TOOL_KEYS
        if unknown:
            raise ValueError(f"DH file {path.name}: unknown [tool] keys {sorted(unknown)}")
        roll, pitch, yaw = np.radians(data["tool"].get("rpy", [0.0, 0.0, 0.0]))
        tool[:3, :3] = _rot_z(yaw)[:3, :3] @ _rot_y(pitch)[:3, :3] @ _rot_x(roll)[:3, :3]
        tool[:3, 3] = data["tool"].get("xyz", [0.0, 0.0, 0.0])
    return from_dh(
        a=column["a"], d=column["d"], alpha=np.radians(column["alpha"]),
        offset=np.radians(column["offset"]), convention=data.get("convention", "standard"),
        tool=tool, joint_limits=limits, name=path.stem if name is None else name, **options,
    )  # fmt: skip


def _rot_y(beta: float) -> np.ndarray:
    c, s = np.cos(beta), np.sin(beta)
    T = np.eye(4)
    T[0, 0], T[0, 2], T[2, 0], T[2, 2] = c, s, -s, c
    return T
