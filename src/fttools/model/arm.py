"""Planar serial arms with revolute joints: kinematics (paper §II, eqs. 1–4).

The arm object follows robotics-toolbox-python: kinematics are methods that
accept one configuration of shape ``(n,)`` or a batch of shape ``(..., n)``
and return arrays with the same leading axes. Angles are radians, measured
relative to the previous link (joint 1 from the base x axis).

Two tasks are supported: ``"position"`` (``m = 2``, the end-effector ``x, y``,
the paper's examples) and ``"pose"`` (``m = 3``, adding the orientation
``φ = q₁ + … + qₙ``).
"""

from __future__ import annotations

import itertools

import numpy as np

from fttools.errors import SingularConfigurationError, UnsupportedArmError
from fttools.model.inverse import DEFAULT_RCOND, singular_value_ratio
from fttools.model.minors import signed_minors, signed_minors_derivative
from fttools.model.task import TaskSpace
from fttools.util.report import counted
from fttools.util.validation import as_batch, as_float_array, joint_indices

__all__ = ["PlanarArm", "checked_orientation_scale", "require_capability"]

#: The largest reach (sum of the link lengths) an arm may have. The kinematics
#: multiplies up to four lengths (|x|^2 against products of link lengths, J J^T and
#: its determinant); 1e50 keeps those far below the float range (1.8e308), so that
#: no step overflows to inf or NaN (at 1e100 the motion already breaks down).
MAX_REACH = 1e50
#: The smallest, for the same products the other way: at 1e-50 they stay far above the
#: smallest normal float (2.2e-308); at 1e-100 the determinant of J J^T (~1e-400)
#: underflows to 0 and a simulation never ends.
MIN_REACH = 1e-50

_TASK_DIMENSIONS = {"position": 2, "pose": 3}

#: The capability of the planar 3R positioner (three links, the position task): the
#: closed forms of §III–§IV (inverse kinematics, self-motion manifolds, the rest
#: configurations of Theorem 1, the sink scan, the post-failure solutions) and the
#: compiled kernels written for it. The analyses that need it ask the arm
#: (:meth:`PlanarArm.require`); the arms of later issues will report their own.
CLOSED_FORM_3R = "closed_form_3r"

#: The class of arms the paper's structures hold for: one degree of redundancy,
#: ``n = m + 1`` (the planar 3R positioner, the planar 4R arm with the pose task). The
#: self-motion manifolds are curves, the failed arm is square; the analyses with a
#: numeric engine (:mod:`fttools.theory.tracing`) ask for this, not for a closed form.
ONE_REDUNDANCY = "one_redundancy"

#: The capability of the planar 4R arm with the pose task: its self-motion manifold of a
#: pose ``(x, y, φ)`` is the 3R positioner's (links 1–3) for the wrist point
#: ``(x, y) − l₄[cos φ, sin φ]``, with ``q₄ = φ − q₁ − q₂ − q₃``: the closed-form samples
#: of the sweep (:mod:`fttools.theory.sampling`) reduce to the 3R arm's.
WRIST_3R = "wrist_3r"

#: A planar chain of revolute joints (every :class:`PlanarArm`): its kinematics in the
#: compiled kernels of :mod:`fttools.engine.chain` (the tracer, the rest points' Newton,
#: the failed motions, the healthy paths). Other arms take the numpy code beside them.
PLANAR_CHAIN = "planar_chain"

#: A spatial chain of revolute joints (every :class:`~fttools.model.spatial.SpatialArm`):
#: its placements and axes in the compiled kernels of :mod:`fttools.engine.spatial_chain`
#: and :mod:`fttools.engine.spatial_newton`.
SPATIAL_CHAIN = "spatial_chain"

#: What an arm must have, for each capability, in words (the one message of a refusal).
_CAPABILITY_NEEDS = {
    CLOSED_FORM_3R: "the planar 3R positioner (3 links, the position task)",
    WRIST_3R: "the planar 4R arm with the pose task",
    ONE_REDUNDANCY: (
        "arms with one degree of redundancy, n = m + 1 (planar: 3 links for the position "
        "task, 4 for the pose task; spatial: 4 joints for the position task, 7 for the pose task)"
    ),
    PLANAR_CHAIN: "planar arms (a spatial arm's is not built yet)",
    SPATIAL_CHAIN: "spatial chains of revolute joints",
}


def checked_orientation_scale(orientation_scale, task: str) -> float:
    """``orientation_scale`` as a float, or the ``ValueError`` every arm class gives for it.

    A positive finite length (the task's length per radian of orientation), and 1 for the
    position task, which has no orientation.
    """
    try:
        scale = float(orientation_scale)
    except (TypeError, ValueError):
        scale = float("nan")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(
            "orientation_scale must be a positive finite length (the task's length per "
            f"radian of orientation), got {orientation_scale!r}"
        )
    if task == "position" and scale != 1.0:
        raise ValueError(
            "orientation_scale applies to the pose task only (the position task has no "
            f"orientation), got {orientation_scale!r} with task='position'"
        )
    return scale


def require_capability(capabilities, capability: str, what: str, this_arm: str) -> None:
    """Raise the one :class:`UnsupportedArmError` of an analysis whose capability is missing.

    ``this_arm`` describes the arm in the message (``"this arm has 4 links and the
    position task"``); every arm class's ``require`` calls this, so the refusals read alike.
    """
    if capability not in _CAPABILITY_NEEDS:
        raise ValueError(f"unknown capability {capability!r}; known: {sorted(_CAPABILITY_NEEDS)}")
    if capability not in capabilities:
        raise UnsupportedArmError(
            f"{what}: implemented for {_CAPABILITY_NEEDS[capability]} only; {this_arm}"
        )


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of 3-vectors along the last axis (``np.cross`` without its overhead)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _numbers_or_refuse(links):
    """``links`` as a float array, or a ``ValueError`` saying what links must be.

    ``None`` would become NaN and a string or a mapping no number: either way the
    message would speak of a symptom, not of what was given.
    """
    try:
        values = None if links is None else np.asarray(links, dtype=np.float64)
    except (TypeError, ValueError):
        values = None
    if values is None:
        raise ValueError(
            f"links must be a sequence of positive finite numbers (the link lengths), got {links!r}"
        )
    return values


class PlanarArm(TaskSpace):
    """A planar serial manipulator with revolute joints.

    Parameters
    ----------
    links : array_like of float, optional
        Link lengths ``l₁, …, lₙ`` (positive, their sum between
        :data:`MIN_REACH` and :data:`MAX_REACH`). Default: three unit links, the
        paper's 3-DOF arm.
    task : {"position", "pose"}, optional
        ``"position"`` (default) controls the end-effector position
        (``m = 2``); ``"pose"`` adds its orientation (``m = 3``).
    orientation_scale : float, optional
        Pose task only: the length ``s`` that turns a radian of orientation into
        the task's length unit, ``S = diag(1, 1, s)``. It sets the units in which
        the task error is *measured* — the speed cap ``‖S e‖`` and every "at the
        target" test (:meth:`task_distance`) — and nothing else: while ``J`` has
        full rank the controller's joint rates do not depend on it, because
        ``(S J)⁺_W S = W⁻¹JᵀS(S J W⁻¹Jᵀ S)⁻¹S = W⁻¹Jᵀ(J W⁻¹Jᵀ)⁻¹`` (the minimum-norm
        solution of ``S J q̇ = S e`` is that of ``J q̇ = e``). So motions, rest
        points, their stability and basins are the same for every ``s`` without a
        speed cap. Default 1: one length unit per radian, the neutral choice for
        the paper's unit links.
    Raises
    ------
    ValueError
        If a link length is not a positive finite number, the reach lies outside
        :data:`MIN_REACH` … :data:`MAX_REACH`, the task is unknown, or
        ``orientation_scale`` is not a positive finite number (or is given for the
        position task).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> arm = PlanarArm()
    >>> arm
    PlanarArm(links=[1.0, 1.0, 1.0], task='position')
    >>> arm.n, arm.m, arm.redundancy
    (3, 2, 1)
    >>> arm.fkine([0.0, np.pi / 2, 0.0])
    array([1., 2.])
    >>> arm.fkine(np.zeros((4, 3))).shape
    (4, 2)
    """

    def __init__(
        self, links=(1.0, 1.0, 1.0), *, task: str = "position", orientation_scale: float = 1.0
    ):
        links = as_float_array(_numbers_or_refuse(links), "links")
        if links.ndim != 1 or links.size == 0:
            raise ValueError(f"links must be a non-empty 1-D sequence, got shape {links.shape}")
        if np.any(links <= 0):
            raise ValueError(f"link lengths must be positive, got {links.tolist()}")
        with np.errstate(over="ignore"):  # a sum that overflows is inf, refused below
            reach = links.sum()
        if not MIN_REACH <= reach <= MAX_REACH:
            raise ValueError(
                f"links: the reach (sum of the link lengths) must be between {MIN_REACH:g} "
                f"and {MAX_REACH:g}, got {links.tolist()}"
            )
        if task not in _TASK_DIMENSIONS:
            raise ValueError(f"task must be one of {sorted(_TASK_DIMENSIONS)}, got {task!r}")
        if links.size < _TASK_DIMENSIONS[task]:
            raise ValueError(
                f"a {task} task needs at least {_TASK_DIMENSIONS[task]} joints, got {links.size}"
            )
        scale = checked_orientation_scale(orientation_scale, task)
        self._links = links
        self._links.setflags(write=False)
        self._task = task
        self._scale = scale

    # ----------------------------------------------------------- description
    @property
    def links(self) -> np.ndarray:
        """Link lengths, shape ``(n,)`` (read-only)."""
        return self._links

    @property
    def task(self) -> str:
        """``"position"`` or ``"pose"``."""
        return self._task

    @property
    def orientation_scale(self) -> float:
        """The pose task's length per radian of orientation (1 for the position task)."""
        return self._scale

    @property
    def task_scale(self) -> np.ndarray:
        """The diagonal of ``S``: ``(1, 1)``, or ``(1, 1, s)`` for the pose task (a new array).

        The weights of :meth:`task_distance`, the length of the task error.
        """
        return np.array([1.0, 1.0, self._scale][: self.m])

    @property
    def n(self) -> int:
        """Number of joints (dimension of the joint space)."""
        return self._links.size

    @property
    def m(self) -> int:
        """Dimension of the task space (2 for position, 3 for pose)."""
        return _TASK_DIMENSIONS[self._task]

    @property
    def redundancy(self) -> int:
        """Degree of redundancy ``n - m`` (dimension of the self-motion manifolds)."""
        return self.n - self.m

    @property
    def reach(self) -> float:
        """Outer radius of the workspace, ``l₁ + … + lₙ``."""
        return float(self._links.sum())

    @property
    def inner_radius(self) -> float:
        """Inner radius of the workspace: positions closer to the base are unreachable.

        ``max(0, 2 max(lᵢ) - Σ lᵢ)``; zero for the unit-link arm.
        """
        return float(max(0.0, 2.0 * self._links.max() - self._links.sum()))

    @property
    def capabilities(self) -> frozenset[str]:
        """What this arm offers beyond its kinematics (:data:`CLOSED_FORM_3R`, ...).

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> sorted(PlanarArm().capabilities)
        ['closed_form_3r', 'one_redundancy', 'planar_chain']
        >>> sorted(PlanarArm([1, 1, 1, 1], task="pose").capabilities)
        ['one_redundancy', 'planar_chain', 'wrist_3r']
        >>> sorted(PlanarArm([1, 1, 1, 1]).capabilities)  # position: two degrees of redundancy
        ['planar_chain']
        """
        found = {PLANAR_CHAIN}
        if self.redundancy == 1:
            found.add(ONE_REDUNDANCY)
        if self._task == "position" and self.n == 3:
            found.add(CLOSED_FORM_3R)
        if self._task == "pose" and self.n == 4:
            found.add(WRIST_3R)
        return frozenset(found)

    def require(self, capability: str, what: str) -> None:
        """Refuse, with the one message for it, an analysis that needs a capability this arm lacks.

        Parameters
        ----------
        capability : str
            One of the capabilities an arm can report (:data:`CLOSED_FORM_3R`,
            :data:`ONE_REDUNDANCY`).
        what : str
            The analysis asked for, as the user would name it (``"the sink scan"``).

        Raises
        ------
        UnsupportedArmError
            If the arm does not report ``capability``.

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> PlanarArm().require("closed_form_3r", "the sink scan")
        >>> PlanarArm([1, 1, 1, 1]).require("closed_form_3r", "the sink scan")
        Traceback (most recent call last):
        ...
        fttools.errors.UnsupportedArmError: the sink scan: implemented for the planar 3R ...
        """
        require_capability(
            self.capabilities, capability, what,
            f"this arm has {self.n} links and the {self._task} task",
        )  # fmt: skip

    def __repr__(self) -> str:
        scale = f", orientation_scale={self._scale!r}" if self._scale != 1.0 else ""
        return f"PlanarArm(links={self._links.tolist()}, task={self._task!r}{scale})"

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, PlanarArm)
            and self._task == other._task
            and self._scale == other._scale
            and np.array_equal(self._links, other._links)
        )

    def __hash__(self) -> int:
        return hash((self._task, self._scale, tuple(self._links.tolist())))

    def summary_dict(self) -> dict:
        """The arm in a result's summary: ``{"links": [...]}`` (the CLI's JSON contract)."""
        return {"links": self._links.tolist()}

    def to_dict(self) -> dict:
        """Plain-Python description for JSON (the pose task's ``orientation_scale`` with it)."""
        out = {"links": self._links.tolist(), "task": self._task}
        if self._task == "pose":
            out["orientation_scale"] = self._scale
        return out

    @classmethod
    def from_dict(cls, data: dict) -> PlanarArm:
        """The arm of :meth:`to_dict` (a dict without ``"task"`` is a position task).

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> arm = PlanarArm([1.0, 0.8, 0.5], task="pose", orientation_scale=0.5)
        >>> PlanarArm.from_dict(arm.to_dict()) == arm
        True
        """
        return cls(
            data["links"],
            task=data.get("task", "position"),
            orientation_scale=data.get("orientation_scale", 1.0),
        )

    # ------------------------------------------------------------ kinematics
    def _q(self, q) -> np.ndarray:
        return as_batch(q, self.n, "q")

    def absolute_angles(self, q) -> np.ndarray:
        """Absolute link angles ``φₖ = q₁ + … + qₖ``, shape ``(..., n)``."""
        return np.cumsum(self._q(q), axis=-1)

    def joint_positions(self, q) -> np.ndarray:
        """Positions of the base, every joint and the end effector, shape ``(..., n+1, 2)``.

        Row 0 is the base (the origin), row ``k`` the end of link ``k``; the
        last row is the end-effector position. Used to draw the arm.

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> PlanarArm([1.0, 2.0]).joint_positions([0.0, 0.0])
        array([[0., 0.],
               [1., 0.],
               [3., 0.]])
        """
        phi = self.absolute_angles(q)
        steps = self._links * np.stack([np.cos(phi), np.sin(phi)], axis=-1).swapaxes(-1, -2)
        points = np.cumsum(steps, axis=-1).swapaxes(-1, -2)
        origin = np.zeros((*points.shape[:-2], 1, 2))
        return np.concatenate([origin, points], axis=-2)

    def fkine(self, q) -> np.ndarray:
        """Forward kinematics ``x = f(q)`` (eq. 1).

        Parameters
        ----------
        q : array_like, shape (n,) or (..., n)
            Joint angles in radians.

        Returns
        -------
        numpy.ndarray, shape (..., m)
            End-effector position ``[x, y]`` (and orientation ``φ`` for the pose task).

        Raises
        ------
        ValueError
            If ``q`` does not end in an axis of length ``n`` or holds NaN/inf.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm
        >>> PlanarArm().fkine([np.pi / 2, 0.0, 0.0])
        array([1.8369702e-16, 3.0000000e+00])
        """
        phi = self.absolute_angles(q)
        x = np.stack([np.cos(phi) @ self._links, np.sin(phi) @ self._links], axis=-1)
        if self.m == 3:
            x = np.concatenate([x, phi[..., -1:]], axis=-1)
        return x

    def jacob(self, q) -> np.ndarray:
        """Jacobian ``J = ∂f/∂q`` (eq. 2), shape ``(..., m, n)``.

        Column ``i`` is ``ẑ × (x − pᵢ)``, with ``pᵢ`` the position of joint
        ``i``: ``jᵢ = Σ_{k≥i} lₖ [−sin φₖ, cos φₖ]ᵀ`` (a row of ones is
        appended for the pose task).

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm
        >>> PlanarArm().jacob([0.0, 0.0, 0.0])
        array([[0., 0., 0.],
               [3., 2., 1.]])
        """
        phi = self.absolute_angles(q)
        # Reverse cumulative sums give Σ_{k≥i}: each column collects the links beyond joint i.
        dx = 0.0 - np.cumsum((self._links * np.sin(phi))[..., ::-1], axis=-1)[..., ::-1]
        dy = np.cumsum((self._links * np.cos(phi))[..., ::-1], axis=-1)[..., ::-1]
        rows = [dx, dy]
        if self.m == 3:
            rows.append(np.ones_like(dx))
        return np.stack(rows, axis=-2)

    def jacob_derivative(self, q) -> np.ndarray:
        """Derivatives of the Jacobian, ``H[..., a, i, k] = ∂J[a, i]/∂q_k``.

        Shape ``(..., m, n, n)``.

        For the planar arm ``∂jᵢ/∂q_k = −Σ_{l ≥ max(i, k)} l_l [cos φ_l, sin φ_l]ᵀ``
        (the orientation row is constant). Needed for the linearisation of eq. (17).

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> PlanarArm().jacob_derivative([0.0, 0.0, 0.0])[0]
        array([[-3., -2., -1.],
               [-2., -2., -1.],
               [-1., -1., -1.]])
        """
        phi = self.absolute_angles(q)
        # tail[..., l] = Σ_{l' ≥ l} l_l' [cos φ_l', sin φ_l'] for each coordinate.
        tail_x = np.cumsum((self._links * np.cos(phi))[..., ::-1], axis=-1)[..., ::-1]
        tail_y = np.cumsum((self._links * np.sin(phi))[..., ::-1], axis=-1)[..., ::-1]
        idx = np.arange(self.n)
        start = np.maximum(idx[:, None], idx[None, :])
        rows = [-tail_x[..., start], -tail_y[..., start]]
        if self.m == 3:
            rows.append(np.zeros_like(rows[0]))
        return np.stack(rows, axis=-3)

    def failed_jacob(self, q, joints) -> np.ndarray:
        """Post-failure Jacobian ``ⁱJ``: ``J`` with the columns of the locked joints zeroed (eq. 4).

        Parameters
        ----------
        q : array_like, shape (..., n)
        joints : int or sequence of int
            Locked joints, numbered from 1 as in the paper.

        Raises
        ------
        JointNumberError
            If a joint number is not in ``1..n``.

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> PlanarArm().failed_jacob([0.0, 0.0, 0.0], joints=2)
        array([[0., 0., 0.],
               [3., 0., 1.]])
        """
        idx = joint_indices(joints, self.n)
        J = self.jacob(q)
        J[..., :, list(idx)] = 0.0
        return J

    def failed_workspace(self, q, joints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The positions the arm can still reach with ``joints`` locked at their angles in ``q``.

        A locked joint welds its two links into one rigid piece; the free joints
        turn the pieces freely, so the reachable set is an annulus
        ``inner ≤ ‖x − center‖ ≤ outer`` with ``outer = Σ Lⱼ`` and
        ``inner = max(0, 2 max Lⱼ − Σ Lⱼ)`` over the pieces' lengths ``Lⱼ`` (as
        :attr:`inner_radius` for the healthy arm). Its center is the base, or,
        where joint 1 is locked, the tip of the links fixed before the first
        free joint. This is the post-failure reachability of §III (a ``x_d``
        outside the annulus has no self-motion manifold point with these locked
        angles), in closed form.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Configurations; only the locked joints' angles matter.
        joints : int or sequence of int
            Locked joints, numbered from 1 as in the paper.

        Returns
        -------
        center : numpy.ndarray, shape (..., 2)
        inner, outer : numpy.ndarray, shape (...)

        Raises
        ------
        ValueError
            For the pose task (the orientation is not a position in the plane).

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm
        >>> arm = PlanarArm([1.0, 0.7, 0.4])
        >>> center, inner, outer = arm.failed_workspace(np.radians([30, 10, 40]), joints=2)
        >>> center.tolist(), round(float(inner), 3), round(float(outer), 3)
        ([0.0, 0.0], 1.294, 2.094)
        """
        if self._task != "position":
            raise ValueError("failed_workspace is defined for the position task only")
        q = self._q(q)
        locked = set(joint_indices(joints, self.n))
        free = [k for k in range(self.n) if k not in locked]
        theta = self.absolute_angles(q)
        tips = self._links[:, None] * np.stack(
            [np.cos(theta), np.sin(theta)], axis=-1
        )  # (..., n, 2)
        first = free[0] if free else self.n
        center = tips[..., :first, :].sum(axis=-2)
        if not free:
            zero = np.zeros(q.shape[:-1])
            return center, zero, zero
        bounds = [*free, self.n]
        lengths = np.stack(
            [
                np.linalg.norm(tips[..., a:b, :].sum(axis=-2), axis=-1)
                for a, b in itertools.pairwise(bounds)
            ],
            axis=-1,
        )
        outer = lengths.sum(axis=-1)
        inner = np.maximum(0.0, 2.0 * lengths.max(axis=-1) - outer)
        return center, inner, outer

    # ------------------------------------------------------------ null space
    def null_vector(self, q, *, normalize: bool = True, rcond: float = DEFAULT_RCOND) -> np.ndarray:
        """The null vector of ``J`` for an arm with one degree of redundancy.

        Built from the signed maximal minors of ``J`` (the generalized cross
        product), ``n_k = (−1)^{k+1} det(J without column k)`` for joints
        ``k = 1..n``. This vector field is smooth in ``q`` (no sign flips, unlike
        an SVD basis), its norm is ``sqrt(det(J Jᵀ))``, and its ``i``-th
        component vanishes exactly when ``ⁱJ`` is rank deficient (eq. 16).

        Parameters
        ----------
        q : array_like, shape (..., n)
        normalize : bool, optional
            Scale to unit length (default). The raw minors vector vanishes at
            singular configurations, where no direction is defined.
        rcond : float, optional
            With ``normalize=True``, configurations with ``σ_min/σ_max < rcond``
            raise instead of returning NaN.

        Returns
        -------
        numpy.ndarray, shape (..., n)

        Raises
        ------
        ValueError
            If the degree of redundancy is not 1 (use :meth:`null_space`).
        SingularConfigurationError
            If ``normalize`` is True and ``J`` is rank deficient.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm
        >>> arm = PlanarArm()
        >>> q = np.array([0.3, 1.1, -0.7])
        >>> n = arm.null_vector(q)
        >>> bool(np.allclose(arm.jacob(q) @ n, 0.0)), bool(np.isclose(np.linalg.norm(n), 1.0))
        (True, True)
        """
        if self.redundancy != 1:
            raise ValueError(
                "null_vector needs exactly one degree of redundancy, this arm has "
                f"{self.redundancy}; use null_space"
            )
        J = self.jacob(q)
        # The cross product of the two rows is the minors' vector of a 2×3 J, faster.
        v = cross3(J[..., 0, :], J[..., 1, :]) if self.m == 2 else signed_minors(J)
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
        """``D[..., k, j] = ∂n_k/∂q_j`` of the raw null vector, shape ``(..., n, n)``.

        From :meth:`jacob` and :meth:`jacob_derivative` by Jacobi's formula with
        cofactors (:func:`fttools.model.minors.signed_minors_derivative`), defined
        where a component vanishes too: the Newton step onto the extremum
        configurations of eqs. (8)–(9), ``f(q) = x`` and ``n_i(q) = 0``, needs row ``i``.

        Raises
        ------
        ValueError
            If the degree of redundancy is not 1.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm
        >>> arm = PlanarArm([1.0, 0.8, 0.6, 0.3], task="pose")
        >>> q, h = np.array([0.3, 1.1, -0.7, 0.4]), 1e-6
        >>> fd = (arm.null_vector(q + [0, 0, h, 0], normalize=False)
        ...       - arm.null_vector(q - [0, 0, h, 0], normalize=False)) / (2 * h)
        >>> bool(np.allclose(arm.null_vector_derivative(q)[:, 2], fd, atol=1e-8))
        True
        """
        if self.redundancy != 1:
            raise ValueError(
                "null_vector_derivative needs exactly one degree of redundancy, this arm has "
                f"{self.redundancy}"
            )
        q = self._q(q)
        return signed_minors_derivative(self.jacob(q), self.jacob_derivative(q))

    def null_space(self, q, *, rcond: float = DEFAULT_RCOND) -> np.ndarray:
        """An orthonormal basis of the null space of ``J``, shape ``(..., n, n − m)``.

        For one degree of redundancy the single column is :meth:`null_vector`
        (smooth in ``q``); otherwise the basis comes from the SVD and is unique
        only up to a rotation within the null space.

        Raises
        ------
        SingularConfigurationError
            If ``J`` is rank deficient (the null space then has a larger dimension).

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> PlanarArm([1, 1, 1, 1]).null_space([0.1, 0.2, 0.3, 0.4]).shape
        (4, 2)
        """
        if self.redundancy == 1:
            return self.null_vector(q, rcond=rcond)[..., None]
        J = self.jacob(q)
        if self.redundancy == 0:
            return np.zeros((*J.shape[:-2], self.n, 0))
        ratio = singular_value_ratio(J)
        if np.any(ratio < rcond):
            raise SingularConfigurationError(
                f"J is rank deficient at "
                f"{counted(int(np.count_nonzero(ratio < rcond)), 'configuration')}"
            )
        _, _, Vt = np.linalg.svd(J)
        return np.swapaxes(Vt[..., self.m :, :], -1, -2)
