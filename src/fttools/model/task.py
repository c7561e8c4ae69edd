"""The task space of a planar arm: the task error, its length, reachability, singular targets.

:class:`TaskSpace` is the part of :class:`~fttools.model.arm.PlanarArm` that speaks of
targets rather than configurations (paper §II, eqs. 1 and 7): the error ``x_d − f(q)``
(the pose task's orientation error an angle, wrapped), its length in the
controller's units, which targets the arm reaches, and at which distances a
target's self-motion manifolds pass through a singularity. It reads the arm through
its public kinematics only (``links``, ``m``, ``fkine``, ``reach``, ``task_scale``).
"""

from __future__ import annotations

import itertools

import numpy as np

from fttools.errors import UnreachableTargetError
from fttools.util.circle import wrap
from fttools.util.validation import as_batch

__all__ = ["TaskSpace"]


class TaskSpace:
    """Targets of a planar arm's task: mixed into :class:`~fttools.model.arm.PlanarArm`."""

    @property
    def positioning_links(self) -> np.ndarray:
        """The links that place :meth:`positioning_point`: all, or all but the last for a pose."""
        return self.links if self.m == 2 else self.links[:-1]

    def task_error(self, xd, q) -> np.ndarray:
        """``e = x_d − f(q)`` (eq. 7), shape ``(..., m)``, any orientation error wrapped.

        Joint angles live on a torus: ``q`` and ``q`` with a joint turned once
        more are one configuration, so the error must not tell them apart. For the
        pose task the orientation error is therefore the angle ``φ_d − φ``
        wrapped (the planar case of the rotation vector of ``R_d Rᵀ``); the field
        is discontinuous where the end effector points exactly away from
        ``φ_d``, a set the motions cross with probability zero. The error is not
        scaled (:attr:`task_scale` is applied by the controller).

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm
        >>> arm = PlanarArm([1.0, 1.0, 1.0, 1.0], task="pose")
        >>> q = np.array([0.0, 0.0, 0.0, 2 * np.pi])  # joint 4 turned once: no orientation error
        >>> arm.task_error([4.0, 0.0, 0.0], q).round(12).tolist()
        [0.0, 0.0, 0.0]
        """
        return self.task_difference(xd, self.fkine(q))

    def task_difference(self, xd, x) -> np.ndarray:
        """``x_d − x`` of two task points, shape ``(..., m)``, an orientation difference wrapped.

        :meth:`task_error` with ``x = f(q)`` given (e.g. stored points of a path).
        """
        error = np.asarray(xd, dtype=np.float64) - np.asarray(x, dtype=np.float64)
        if self.m == 3:
            error[..., 2] = wrap(error[..., 2])
        return error

    def error_derivative(self, error, J) -> np.ndarray:
        """``∂e/∂q`` given ``e`` and ``J`` at ``q``: ``−J`` (the wrapped angle moves as ``−φ``).

        The spatial arm's differs in its orientation rows
        (:meth:`fttools.model.spatial.SpatialArm.error_derivative`); code that
        differentiates the error asks the arm.
        """
        return -np.asarray(J, dtype=np.float64)

    def task_line(self, x0, d, s) -> np.ndarray:
        """The task point a fraction ``s`` along the straight line from ``x0`` by ``d`` (eq. 6).

        ``x0 + s d`` (the pose's angle too: it moves linearly); broadcast over leading axes.
        A spatial pose's line turns about a fixed axis instead
        (:meth:`fttools.model.spatial.SpatialArm.task_line`).
        """
        return np.asarray(x0) + np.asarray(s) * np.asarray(d)

    def task_distance(self, xd, q) -> np.ndarray:
        """``‖S e‖``, shape ``(...)``: the task error's length in the controller's units.

        :meth:`task_error` scaled by :attr:`task_scale` (the position task: ``‖x_d − f(q)‖``).
        Every test of "at the target" and the speed cap measure this.
        """
        return np.linalg.norm(self.task_scale * self.task_error(xd, q), axis=-1)

    def check_reachable(self, x, name: str = "x_d") -> np.ndarray:
        """Return ``x`` as an array of shape ``(..., m)`` if the arm can reach it, else raise.

        A position is reachable when its distance from the base lies in
        ``[inner_radius, reach]``. Points on either boundary are reachable only
        at singular configurations, where no generalized inverse exists, so
        they are refused too (with a relative margin of ``1e-12``). For the
        pose task the wrist point ``x − lₙ[cos φ, sin φ]`` must be reachable by
        the first ``n − 1`` links.

        Raises
        ------
        UnreachableTargetError
            If any position in the batch is out of reach.

        Examples
        --------
        >>> from fttools import PlanarArm, paper
        >>> PlanarArm().check_reachable(paper.XD)
        array([1.5, 1.5])
        >>> PlanarArm().check_reachable([3.0, 1.0])
        Traceback (most recent call last):
        ...
        fttools.errors.UnreachableTargetError: x_d = [3.0, 1.0] is out of reach: ...
        """
        x = as_batch(x, self.m, name)
        links = self.positioning_links
        outer, inner = float(links.sum()), float(max(0.0, 2.0 * links.max() - links.sum()))
        r = np.linalg.norm(self.positioning_point(x), axis=-1)
        margin = 1e-12 * self.reach
        bad = (r > outer - margin) | ((inner > 0) & (r < inner + margin))
        if np.any(bad):
            where = tuple(np.argwhere(np.atleast_1d(bad))[0])
            first = x[where] if x.ndim > 1 else x
            radius = float(np.atleast_1d(r)[where])
            raise UnreachableTargetError(
                f"{name} = {first.tolist()} is out of reach: its distance from the base, "
                f"{radius:.6g}, is outside the reachable annulus {inner:.6g} < r < {outer:.6g}"
            )
        return x

    def positioning_point(self, x) -> np.ndarray:
        """The point whose distance from the base decides whether ``x`` is singular, ``(..., 2)``.

        The end-effector position for the position task; for the pose task the
        wrist ``(x, y) − lₙ [cos φ, sin φ]``, which the first ``n − 1`` links place
        (joint ``n`` then sets the orientation), so ``J`` is singular exactly where
        those links are collinear (:meth:`critical_radii`).
        """
        x = as_batch(x, self.m, "x")
        if self.m == 2:
            return x
        last = self.links[-1]
        return x[..., :2] - last * np.stack([np.cos(x[..., 2]), np.sin(x[..., 2])], -1)

    def critical_radii(self) -> np.ndarray:
        """Distances of :meth:`positioning_point` at which a self-motion manifold is singular.

        ``J`` (position rows, and the row of ones for the pose task) loses rank
        exactly when the positioning links (all of them, or the first ``n − 1``
        for the pose task) are collinear, at distances ``|l₁ ± … ± l_k|``.

        Examples
        --------
        >>> from fttools import PlanarArm
        >>> PlanarArm().critical_radii(), PlanarArm([1, 1, 1, 0.5], task="pose").critical_radii()
        (array([1., 3.]), array([1., 3.]))
        """
        links = self.positioning_links
        signs = np.array(list(itertools.product([1.0, -1.0], repeat=links.size - 1)))
        sums = np.abs(links[0] + signs.reshape(-1, links.size - 1) @ links[1:])
        return np.unique(np.round(sums, 12))
