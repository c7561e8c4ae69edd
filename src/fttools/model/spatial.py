"""Spatial serial arms with revolute joints: kinematics and tasks (paper §II, eqs. 1–4, in 3-D).

:class:`SpatialArm` meets the interface of :class:`~fttools.model.arm.PlanarArm` that the
numeric engine of §III–§IV reads (``n``, ``m``, ``fkine``, ``jacob``,
``jacob_derivative``, ``null_vector``, ``task_error``, ``task_distance``, ``reach``,
``capabilities``), for a chain of revolute joints in space: a URDF read by pinocchio
or a Denavit–Hartenberg table (:mod:`fttools.model.robots`). The chain's form and
its compiled kinematics are :mod:`fttools.engine.spatial_chain`'s; the numpy loop
here is their reference (``engine="numpy"``).

Tasks
-----
``"pose"`` (``m = 6``, for seven joints): the tool's position and orientation. A task
point is ``(p, w)``, ``w = log R`` the rotation vector of the tool's rotation
(:mod:`fttools.model.so3`); the task error is ``e = [p_d − p; log(R_d Rᵀ)]``, the
orientation part in the base frame, matching the angular rows of the geometric
Jacobian. Under resolved-rate control (``J q̇ ∝ e``) both parts of ``e`` shrink by one
common factor, so the error runs along a straight line to zero — the paper's eq. (6)
in these task coordinates (``tests/test_spatial_arm.py`` checks it).
``"position"`` (``m = 3``, for four joints): the tool's position.

The orientation scale ``s`` (length per radian) weighs the orientation error in every
"at the target" test and speed cap, ``‖S e‖`` with ``S = diag(1, 1, 1, s, s, s)``; as for
the planar arm it changes no joint rate while ``J`` has full rank.

Angles are radians; joints are numbered 1..n wherever a user names one.
"""

from __future__ import annotations

import numpy as np

from fttools.errors import SingularConfigurationError, UnreachableTargetError
from fttools.model.arm import (
    ONE_REDUNDANCY,
    SPATIAL_CHAIN,
    PlanarArm,
    checked_orientation_scale,
    cross3,
    require_capability,
)
from fttools.model.inverse import DEFAULT_RCOND, singular_value_ratio
from fttools.model.minors import signed_minors, signed_minors_derivative
from fttools.model.so3 import so3_exp, so3_log, so3_right_jacobian_inverse
from fttools.util.report import counted
from fttools.util.validation import as_batch, joint_indices

__all__ = ["SpatialArm", "arm_from_dict"]

#: The tasks of a spatial arm and their dimensions.
SPATIAL_TASKS = {"position": 3, "pose": 6}
#: Kinematics engines: ``"compiled"`` (numba), ``"numpy"`` (the reference), ``"auto"``.
KINEMATICS_ENGINES = ("auto", "compiled", "numpy")
#: How far from a unit vector a joint axis may be given (it is normalised): a URDF's
#: ``axis`` is written to a few digits.
_AXIS_TOL = 1e-6
#: A placement's rotation block must be orthonormal to this (rounded URDF angles give
#: ~1e-16; a wrong matrix is off by order one).
_ORTHONORMAL_TOL = 1e-9


def _check_placements(placements, n: int) -> np.ndarray:
    P = np.array(placements, dtype=np.float64)
    if P.shape != (n + 1, 4, 4):
        raise ValueError(
            f"placements must have shape (n + 1, 4, 4) = ({n + 1}, 4, 4) for {n} joints "
            f"(one per joint and the tool's), got {P.shape}"
        )
    if not np.all(np.isfinite(P)):
        raise ValueError("placements must be finite")
    Rt = P[:, :3, :3]
    if np.max(np.abs(Rt @ np.swapaxes(Rt, -1, -2) - np.eye(3))) > _ORTHONORMAL_TOL or np.any(
        np.linalg.det(Rt) < 0
    ):
        raise ValueError("a placement's rotation block is not a rotation (orthonormal, det +1)")
    if np.max(np.abs(P[:, 3] - [0.0, 0.0, 0.0, 1.0])) > 0:
        raise ValueError("a placement's last row must be [0, 0, 0, 1] (a homogeneous transform)")
    return P


class SpatialArm:
    """A spatial serial manipulator with revolute joints.

    Parameters
    ----------
    placements : array_like, shape (n + 1, 4, 4)
        ``P₁ … Pₙ``: joint ``i``'s frame at ``qᵢ = 0`` in joint ``i − 1``'s frame (the
        base's for joint 1); ``P_tool``: the tool frame in joint ``n``'s frame.
    axes : array_like, shape (n, 3)
        Each joint's axis in its own frame (normalised here).
    task : {"pose", "position"}, optional
        ``"pose"`` (default, ``m = 6``) or ``"position"`` (``m = 3``).
    orientation_scale : float, optional
        Pose task only: the length per radian of orientation error in ``‖S e‖``
        (default 1: a metre per radian for an arm given in metres).
    joint_limits : array_like, shape (n, 2), optional
        Lower and upper angle of each joint (radians; ``±inf`` for none). Default: none.
        The arm only carries them; the analyses that honour them take a switch.
    joint_names : sequence of str, optional
        Default ``"joint 1"``, ….
    name : str, optional
        What the arm is called in reprs and results (``"panda"``).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.model.robots import from_dh
    >>> arm = from_dh(a=[0, 1, 1, 1], d=[0, 0, 0, 0], alpha=[np.pi / 2, 0, 0, 0], task="position")
    >>> arm.n, arm.m, arm.redundancy
    (4, 3, 1)
    >>> arm.fkine(np.zeros(4)).round(12) + 0.0
    array([3., 0., 0.])
    """

    def __init__(
        self,
        placements,
        axes,
        *,
        task: str = "pose",
        orientation_scale: float = 1.0,
        joint_limits=None,
        joint_names=None,
        name: str = "spatial arm",
    ):
        axes = np.array(axes, dtype=np.float64)
        if axes.ndim != 2 or axes.shape[1] != 3 or axes.shape[0] == 0:
            raise ValueError(f"axes must have shape (n, 3) with n ≥ 1, got {axes.shape}")
        norms = np.linalg.norm(axes, axis=-1)
        if not np.all(np.isfinite(norms)) or np.any(np.abs(norms - 1.0) > _AXIS_TOL):
            raise ValueError(
                f"every joint axis must be a unit vector, got lengths {norms.tolist()}"
            )
        n = axes.shape[0]
        self._placements = _check_placements(placements, n)
        self._axes = axes / norms[:, None]
        if task not in SPATIAL_TASKS:
            raise ValueError(f"task must be one of {sorted(SPATIAL_TASKS)}, got {task!r}")
        if n < SPATIAL_TASKS[task]:
            raise ValueError(f"a {task} task needs at least {SPATIAL_TASKS[task]} joints, got {n}")
        scale = checked_orientation_scale(orientation_scale, task)
        limits = np.tile([-np.inf, np.inf], (n, 1)) if joint_limits is None else joint_limits
        limits = np.array(limits, dtype=np.float64)
        shape_ok = limits.shape == (n, 2) and not np.any(np.isnan(limits))
        if not shape_ok or np.any(limits[:, 0] > limits[:, 1]):
            raise ValueError(
                f"joint_limits must be {n} pairs (lower ≤ upper, radians), got {limits.tolist()}"
            )
        names = [f"joint {k + 1}" for k in range(n)] if joint_names is None else list(joint_names)
        if len(names) != n:
            raise ValueError(f"joint_names must name {n} joints, got {len(names)}")
        self._task, self._scale, self._limits = task, scale, limits
        self._names, self._name = tuple(str(v) for v in names), str(name)
        for array in (self._placements, self._axes, self._limits):
            array.setflags(write=False)
        # Consecutive joint origins are rigidly apart by the placements' offsets: their sum
        # (and the tool's) bounds the tip's distance from joint 1.
        self._reach = float(np.sum(np.linalg.norm(self._placements[1:, :3, 3], axis=-1)))
        if not self._reach > 0:
            raise ValueError("the arm has no extent: every placement after joint 1 is at zero")

    # ----------------------------------------------------------- description
    @property
    def placements(self) -> np.ndarray:
        """``P₁ … Pₙ, P_tool``, shape ``(n + 1, 4, 4)`` (read-only)."""
        return self._placements

    @property
    def axes(self) -> np.ndarray:
        """The joint axes in their own frames, shape ``(n, 3)`` (read-only)."""
        return self._axes

    @property
    def joint_limits(self) -> np.ndarray:
        """Lower and upper angle of each joint, shape ``(n, 2)`` (read-only; ±inf for none)."""
        return self._limits

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self._names

    @property
    def name(self) -> str:
        return self._name

    @property
    def task(self) -> str:
        """``"pose"`` or ``"position"``."""
        return self._task

    @property
    def orientation_scale(self) -> float:
        return self._scale

    @property
    def task_scale(self) -> np.ndarray:
        """The diagonal of ``S``: ``(1, 1, 1)``, or ``(1, 1, 1, s, s, s)`` for a pose (a copy)."""
        return np.array([1.0, 1.0, 1.0, self._scale, self._scale, self._scale][: self.m])

    @property
    def n(self) -> int:
        return self._axes.shape[0]

    @property
    def m(self) -> int:
        return SPATIAL_TASKS[self._task]

    @property
    def redundancy(self) -> int:
        return self.n - self.m

    @property
    def reach(self) -> float:
        """A bound on the tool's distance from joint 1's origin: the sum of the offsets beyond it.

        The length scale of every tolerance (as the planar arm's sum of links).
        """
        return self._reach

    @property
    def capabilities(self) -> frozenset[str]:
        """:data:`~fttools.model.arm.SPATIAL_CHAIN`, and ONE_REDUNDANCY where ``n = m + 1``."""
        found = {SPATIAL_CHAIN}
        if self.redundancy == 1:
            found.add(ONE_REDUNDANCY)
        return frozenset(found)

    def require(self, capability: str, what: str) -> None:
        """Refuse an analysis that needs a capability this arm lacks (one message for it)."""
        require_capability(
            self.capabilities, capability, what,
            f"this arm ({self._name}) has {self.n} joints and the spatial {self._task} task",
        )  # fmt: skip

    def with_task(self, task: str, *, orientation_scale: float = 1.0) -> SpatialArm:
        """The same chain with another task (the tool frame and limits kept)."""
        return SpatialArm(
            self._placements, self._axes, task=task, orientation_scale=orientation_scale,
            joint_limits=self._limits, joint_names=self._names, name=self._name,
        )  # fmt: skip

    def __repr__(self) -> str:
        scale = f", orientation_scale={self._scale!r}" if self._scale != 1.0 else ""
        return f"SpatialArm(name={self._name!r}, n={self.n}, task={self._task!r}{scale})"

    def _key(self):
        return (
            self._task, self._scale, self._names, self._name,
            self._placements.tobytes(), self._axes.tobytes(), self._limits.tobytes(),
        )  # fmt: skip

    def __eq__(self, other) -> bool:
        return isinstance(other, SpatialArm) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def summary_dict(self) -> dict:
        """The arm in a result's summary: its name, joints and the limits' use (off so far)."""
        return {
            "robot": self._name,
            "joints": self.n,
            "joint_names": list(self._names),
            "joint_limits": "off",
        }

    def to_dict(self) -> dict:
        """Plain-Python description for JSON (the whole chain: a result's key names the arm)."""
        limits = [[None if not np.isfinite(v) else float(v) for v in row] for row in self._limits]
        out = {
            "kind": "spatial",
            "name": self._name,
            "task": self._task,
            "joint_names": list(self._names),
            "placements": self._placements.tolist(),
            "axes": self._axes.tolist(),
            "joint_limits": limits,
        }
        if self._task == "pose":
            out["orientation_scale"] = self._scale
        return out

    @classmethod
    def from_dict(cls, data: dict) -> SpatialArm:
        """The arm of :meth:`to_dict`."""
        limits = [
            [(-np.inf, np.inf)[k] if v is None else v for k, v in enumerate(row)]
            for row in data["joint_limits"]
        ]
        return cls(
            data["placements"], data["axes"], task=data["task"],
            orientation_scale=data.get("orientation_scale", 1.0), joint_limits=limits,
            joint_names=data["joint_names"], name=data["name"],
        )  # fmt: skip

    # ------------------------------------------------------------ kinematics
    def _q(self, q) -> np.ndarray:
        return as_batch(q, self.n, "q")

    def frames(self, q, *, engine: str = "auto"):
        """Joint origins ``pᵢ``, axes ``zᵢ`` ``(..., n, 3)``, the tool's ``p`` ``(..., 3)``, ``R``.

        All in the base frame (:func:`fttools.engine.spatial_chain.chain_frames`;
        ``engine="numpy"`` the reference loop).
        """
        q = self._q(q)
        shape = q.shape[:-1]
        flat = np.ascontiguousarray(q.reshape(-1, self.n))
        N = flat.shape[0]
        if engine == "numpy":
            origins, zaxes, p, R = self._frames_numpy(flat)
        elif engine in ("auto", "compiled"):
            from fttools.engine.spatial_chain import chain_frames

            origins, zaxes = np.empty((N, self.n, 3)), np.empty((N, self.n, 3))
            p, R = np.empty((N, 3)), np.empty((N, 3, 3))
            chain_frames(self._placements, self._axes, flat, origins, zaxes, p, R)
        else:
            raise ValueError(f"engine must be one of {list(KINEMATICS_ENGINES)}, got {engine!r}")
        return (
            origins.reshape(*shape, self.n, 3), zaxes.reshape(*shape, self.n, 3),
            p.reshape(*shape, 3), R.reshape(*shape, 3, 3),
        )  # fmt: skip

    def _frames_numpy(self, q):
        N = q.shape[0]
        R = np.broadcast_to(np.eye(3), (N, 3, 3))
        p = np.zeros((N, 3))
        origins, zaxes = [], []
        for i in range(self.n + 1):
            P = self._placements[i]
            p = p + R @ P[:3, 3]
            R = R @ P[:3, :3]
            if i == self.n:
                break
            origins.append(p)
            zaxes.append(R @ self._axes[i])
            R = R @ so3_exp(q[:, i, None] * self._axes[i])
        return np.stack(origins, 1), np.stack(zaxes, 1), p, R

    def tool_pose(self, q) -> tuple[np.ndarray, np.ndarray]:
        """The tool's position ``(..., 3)`` and rotation ``(..., 3, 3)`` in the base frame."""
        _, _, p, R = self.frames(q)
        return p, R

    def joint_positions(self, q) -> np.ndarray:
        """The base, every joint's origin and the tool, ``(..., n + 2, 3)`` (to draw the arm)."""
        origins, _, p, _ = self.frames(q)
        base = np.zeros((*p.shape[:-1], 1, 3))
        return np.concatenate([base, origins, p[..., None, :]], axis=-2)

    def fkine(self, q) -> np.ndarray:
        """The task point ``x = f(q)`` (eq. 1), shape ``(..., m)``: ``p``, or ``(p, log R)``.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools.model.robots import robot
        >>> robot("panda").fkine(np.zeros(7)).shape
        (6,)
        """
        _, _, p, R = self.frames(q)
        if self.m == 3:
            return p
        return np.concatenate([p, so3_log(R)], axis=-1)

    def jacob(self, q) -> np.ndarray:
        """The geometric Jacobian (eq. 2) in the base frame, shape ``(..., m, n)``.

        Column ``i`` is ``[zᵢ × (p − pᵢ); zᵢ]`` (the angular rows for the pose task).
        """
        origins, zaxes, p, _ = self.frames(q)
        lever = cross3(zaxes, p[..., None, :] - origins)
        rows = lever if self.m == 3 else np.concatenate([lever, zaxes], axis=-1)
        return np.swapaxes(rows, -1, -2)

    def jacob_derivative(self, q) -> np.ndarray:
        """``H[..., a, i, k] = ∂J[a, i]/∂q_k``, shape ``(..., m, n, n)``.

        With ``∂zᵢ/∂q_k = z_k × zᵢ`` and ``∂pᵢ/∂q_k = z_k × (pᵢ − p_k)`` for ``k < i``
        (zero for ``k ≥ i``) and ``∂p/∂q_k = z_k × (p − p_k)``:
        ``∂(zᵢ × (p − pᵢ))/∂q_k = (z_k × zᵢ) × (p − pᵢ) + zᵢ × (z_k × (p − pᵢ))`` for
        ``k < i`` and ``zᵢ × (z_k × (p − p_k))`` for ``k ≥ i``.
        """
        origins, zaxes, p, _ = self.frames(q)
        n = self.n
        zi = zaxes[..., :, None, :]  # (..., i, 1, 3)
        zk = zaxes[..., None, :, :]  # (..., 1, k, 3)
        lever_i = (p[..., None, :] - origins)[..., :, None, :]
        lever_k = (p[..., None, :] - origins)[..., None, :, :]
        earlier = (np.arange(n)[None, :] < np.arange(n)[:, None])[..., None]  # k < i
        zk_x_zi = cross3(zk, zi)
        before = cross3(zk_x_zi, lever_i) + cross3(zi, cross3(zk, lever_i))
        after = cross3(zi, cross3(zk, lever_k))
        dlin = np.where(earlier, before, after)
        parts = [dlin]
        if self.m == 6:
            parts.append(np.where(earlier, zk_x_zi, 0.0))
        H = np.concatenate(parts, axis=-1)  # (..., i, k, m)
        return np.moveaxis(H, -1, -3)

    def failed_jacob(self, q, joints) -> np.ndarray:
        """``ⁱJ``: ``J`` with the locked joints' columns zeroed (eq. 4); joints from 1."""
        idx = joint_indices(joints, self.n)
        J = self.jacob(q)
        J[..., :, list(idx)] = 0.0
        return J

    # ------------------------------------------------------------ null space
    def null_vector(self, q, *, normalize: bool = True, rcond: float = DEFAULT_RCOND) -> np.ndarray:
        """The null vector of ``J`` by signed maximal minors (as :meth:`PlanarArm.null_vector`)."""
        if self.redundancy != 1:
            raise ValueError(
                "null_vector needs exactly one degree of redundancy, this arm has "
                f"{self.redundancy}"
            )
        J = self.jacob(q)
        v = signed_minors(J)
        if not normalize:
            return v
        ratio = singular_value_ratio(J)
        if np.any(ratio < rcond):
            raise SingularConfigurationError(
                f"J is rank deficient at "
                f"{counted(int(np.count_nonzero(ratio < rcond)), 'configuration')};"
                " the null direction is undefined there"
            )
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    def null_vector_derivative(self, q) -> np.ndarray:
        """``∂n_k/∂q_j`` of the raw null vector, shape ``(..., n, n)`` (Jacobi's formula)."""
        if self.redundancy != 1:
            raise ValueError("null_vector_derivative needs exactly one degree of redundancy")
        q = self._q(q)
        return signed_minors_derivative(self.jacob(q), self.jacob_derivative(q))

    # ------------------------------------------------------------------ task
    def task_difference(self, xd, x) -> np.ndarray:
        """``x_d − x`` of task points: ``p_d − p`` and ``log(R_d Rᵀ)`` for a pose, ``(..., m)``."""
        xd = np.asarray(xd, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64)
        if self.m == 3:
            return xd - x
        shape = np.broadcast_shapes(xd.shape, x.shape)
        rot = so3_log(so3_exp(xd[..., 3:]) @ np.swapaxes(so3_exp(x[..., 3:]), -1, -2))
        return np.broadcast_to(
            np.concatenate(np.broadcast_arrays(xd[..., :3] - x[..., :3], rot), -1), shape
        ).copy()

    def task_error(self, xd, q) -> np.ndarray:
        """``e = x_d − f(q)`` (eq. 7): ``[p_d − p; log(R_d Rᵀ)]`` for a pose, ``(..., m)``.

        The orientation error is the rotation vector of the turn from the tool's
        rotation to the desired one, in the base frame (see the module notes).
        """
        xd = np.asarray(xd, dtype=np.float64)
        _, _, p, R = self.frames(q)
        if self.m == 3:
            return xd - p
        rot = so3_log(so3_exp(xd[..., 3:]) @ np.swapaxes(R, -1, -2))
        return np.concatenate(np.broadcast_arrays(xd[..., :3] - p, rot), -1)

    def error_derivative(self, error, J) -> np.ndarray:
        """``∂e/∂q`` given ``e = x_d − f(q)`` and ``J`` at ``q``, shape ``(..., m, n)``.

        ``−J`` in the position rows; ``−J_r(e_ω)⁻¹ J_ω`` in the orientation rows
        (:func:`~fttools.model.so3.so3_right_jacobian_inverse`): the rotation vector of
        ``R_d Rᵀ`` does not move as ``−ω`` away from ``e_ω = 0``. Newton on Theorem 1's
        system, whose rest points have large errors, needs this exact derivative.
        """
        D = -np.array(J, dtype=np.float64)
        if self.m == 6:
            A = so3_right_jacobian_inverse(np.asarray(error)[..., 3:])
            D[..., 3:, :] = A @ D[..., 3:, :]
        return D

    def task_line(self, x0, d, s) -> np.ndarray:
        """The task point a fraction ``s`` along the straight line from ``x0`` by ``d`` (eq. 6).

        The position moves by ``s`` of ``d``'s position part; the orientation turns by ``s``
        of its rotation vector about that fixed axis, ``R(s) = exp(s [d_ω]) R₀``, so the
        error to ``x0``'s target falls as ``(1 − s) e₀`` in every coordinate (the line the
        resolved-rate arm follows, see the module notes). Broadcast over leading axes.
        """
        x0, d, s = np.broadcast_arrays(
            np.asarray(x0, np.float64), np.asarray(d, np.float64), np.asarray(s, np.float64)
        )
        position = x0[..., :3] + s[..., :3] * d[..., :3]
        if self.m == 3:
            return position
        turned = so3_exp(s[..., 3:] * d[..., 3:]) @ so3_exp(x0[..., 3:])
        return np.concatenate([position, so3_log(turned)], axis=-1)

    def task_distance(self, xd, q) -> np.ndarray:
        """``‖S e‖``, shape ``(...)``: the task error's length in the controller's units."""
        return np.linalg.norm(self.task_scale * self.task_error(xd, q), axis=-1)

    def check_reachable(self, x, name: str = "x_d") -> np.ndarray:
        """``x`` as an array ``(..., m)``, refused where its position is beyond the reach.

        Only the necessary condition ``‖p − p₁‖ < reach`` (``p₁`` joint 1's origin) is
        decided here; a pose inside it that no configuration attains is found by the
        tracer (no seed reaches it) and refused there.
        """
        x = as_batch(x, self.m, name)
        shoulder = self._placements[0, :3, 3]
        r = np.linalg.norm(x[..., :3] - shoulder, axis=-1)
        bad = r >= self._reach * (1 - 1e-12)
        if np.any(bad):
            where = tuple(np.argwhere(np.atleast_1d(bad))[0])
            first = x[where] if x.ndim > 1 else x
            raise UnreachableTargetError(
                f"{name} = {first.tolist()} is out of reach: its distance from joint 1, "
                f"{float(np.atleast_1d(r)[where]):.6g}, is not below the reach {self._reach:.6g}"
            )
        return x

    def singular_target_gap(self, x) -> float:
        """No closed form says which targets are singular for a spatial arm: ``inf``.

        The tracer watches ``σ_min/σ_max`` along every curve instead.
        """
        return float("inf")


def arm_from_dict(data: dict):
    """The arm of a result's ``"arm"`` entry: a :class:`SpatialArm` or a planar arm.

    A spatial arm's entry says ``"kind": "spatial"``; a planar arm's has no kind (as
    before spatial arms), read by :meth:`~fttools.model.arm.PlanarArm.from_dict`.

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.model.spatial import arm_from_dict
    >>> arm_from_dict(PlanarArm().to_dict())
    PlanarArm(links=[1.0, 1.0, 1.0], task='position')
    """
    if data.get("kind") == "spatial":
        return SpatialArm.from_dict(data)
    return PlanarArm.from_dict(data)
