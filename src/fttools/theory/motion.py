"""Point-to-point control, locked joints, and batched motion (paper §II, eqs. 3 and 5–7).

The controller commands straight-line motion of the end effector towards
``x_d`` (eq. 6), ``ẋ_c = K_e (x_d − x_a)``, optionally capped at a maximum
speed, and maps it to joint rates with a generalized inverse (eq. 5):
``q̇_c = G ẋ_c``. A locked joint ignores its command, so the actual joint
velocity is ``q̇_c`` with the locked entries zeroed and the end effector moves
with ``ẋ_a = ⁱJ G ẋ_c`` (eqs. 3, 7). The controller does not know about the
failure: ``G`` is always the inverse of the full Jacobian.

Two integrators, both batched over many start configurations:

* :func:`healthy_motion` — the nominal trajectory of the healthy arm, as a
  function of the fraction ``s ∈ [0, 1]`` of the straight task-space line
  travelled. Along it ``dq/ds = G(q) (x_d − x_0)``; a batched adaptive
  Dormand–Prince method whose steps land on the samples, plus a Newton
  correction back onto the line, keeps ``f(q(s))`` on the line to round-off.
* :func:`simulate_motion` — the arm with any set of locked joints (or none),
  integrated in time with the actual control law until it comes to rest,
  with a batched adaptive Dormand–Prince method (one step size per
  trajectory).

**Gain invariance.** ``K_e`` and the speed limit multiply the velocity field
by a positive scalar ``σ(q) = min(K_e, v_max/‖x_d − x‖)``. That changes how
fast the arm moves along its path, never the path or where it ends; the rest
tests below are made on the field divided by ``σ``, so outcomes do not depend
on the gain either. The tests check this on integrations, not by assumption.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from fttools.engine import ode
from fttools.model.arm import PlanarArm
from fttools.model.certificate import (
    CERTIFY_EIGEN_GAP,
    CERTIFY_FROM,
    CERTIFY_MAX_CONDITION,
    CERTIFY_NEWTON_STEPS,
    CERTIFY_RADIUS,
    CERTIFY_RETRY,
    attraction_certificate,
    jacobian_lipschitz,
)
from fttools.model.field import (
    SINGULAR_RCOND,
    VelocityField,
    field_jacobian,
    finite_difference_jacobian,
    is_attracting,
    locked_mask,
    newton_rest,
)
from fttools.model.inverse import generalized_inverse, gram_inverse
from fttools.model.law import ControlLaw, as_control_law
from fttools.util.validation import as_angles, as_batch, as_int, as_positive_scalar

__all__ = [
    "CYCLE_MIN_SIZE",
    "CYCLE_NEAR",
    "CYCLE_PERIOD_RTOL",
    "CYCLE_START_STEPS",
    "CYCLE_TOL",
    "FIELD_RCOND_RATIO",
    "HEALTHY_ATOL",
    "HEALTHY_RTOL",
    "SINGULAR_RCOND",
    "STIFF_FD_STEP",
    "STIFF_MAX_STEPS",
    "UNREACHABLE_MARGIN",
    "ControlLaw",
    "HealthyMotion",
    "MotionResult",
    "Outcome",
    "actual_joint_velocity",
    "actual_task_velocity",
    "commanded_joint_velocity",
    "commanded_task_velocity",
    "healthy_motion",
    "locked_mask",
    "simulate_motion",
    "slowest_eigenvalues",
    "target_reachable",
]


class Outcome(IntEnum):
    """How a simulated motion ended (the behaviours of paper §IV)."""

    #: Came to rest at ``x_d`` ("correct convergence").
    CORRECT = 0
    #: Came to rest at a stationary configuration away from ``x_d`` ("erroneous convergence").
    ERRONEOUS = 1
    #: Still moving after the step budget ("no convergence").
    NOT_CONVERGED = 2
    #: Reached a singular configuration of ``J``, where ``G`` does not exist.
    SINGULAR = 3
    #: Never comes to rest: the motion is periodic on the torus of joint angles
    #: (:attr:`MotionResult.period`), e.g. the arm turning about its base forever.
    CYCLING = 4
    #: ``x_d`` lies outside what the arm reaches with its locked angles
    #: (:meth:`PlanarArm.failed_workspace`): decided without simulating, where
    #: ``simulate_motion(..., unreachable="stop")`` asks for it.
    UNREACHABLE = 5


def _broadcast_inputs(arm: PlanarArm, q, xd):
    q = as_batch(as_angles(q, "q"), arm.n, "q")
    xd = arm.check_reachable(xd, "x_d")
    try:
        batch = np.broadcast_shapes(q.shape[:-1], xd.shape[:-1])
    except ValueError:
        raise ValueError(
            f"q of shape {q.shape} and x_d of shape {xd.shape} do not broadcast"
        ) from None
    return (
        np.broadcast_to(q, (*batch, arm.n)),
        np.broadcast_to(xd, (*batch, arm.m)),
        batch,
    )


def commanded_task_velocity(x, xd, law: ControlLaw | None = None) -> np.ndarray:
    """Commanded end-effector velocity ``ẋ_c = K_e (x_d − x_a)`` (eq. 6), with the optional cap.

    Examples
    --------
    >>> from fttools import ControlLaw, commanded_task_velocity, paper
    >>> commanded_task_velocity([1.0, 0.0], paper.XD, ControlLaw(gain=2.0))
    array([1., 3.])
    """
    return as_control_law(law).task_velocity(
        np.asarray(x, dtype=np.float64), np.asarray(xd, dtype=np.float64)
    )


def commanded_joint_velocity(arm: PlanarArm, q, xd, law: ControlLaw | None = None) -> np.ndarray:
    """Commanded joint rates ``q̇_c = G ẋ_c`` (eqs. 5, 10), shape ``(..., n)``.

    Raises
    ------
    SingularConfigurationError
        If ``J`` is rank deficient at any configuration.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, commanded_joint_velocity, paper
    >>> arm = PlanarArm()
    >>> q = np.array([0.2, 0.9, 0.6])
    >>> qdot = commanded_joint_velocity(arm, q, paper.XD)
    >>> np.allclose(arm.jacob(q) @ qdot, paper.XD - arm.fkine(q))
    True
    """
    law = as_control_law(law)
    q, xd, _ = _broadcast_inputs(arm, q, xd)
    G = generalized_inverse(arm.jacob(q), law.weight)
    return (G @ law.task_velocity(arm.fkine(q), xd)[..., None])[..., 0]


def actual_joint_velocity(
    arm: PlanarArm, q, xd, failed, law: ControlLaw | None = None
) -> np.ndarray:
    """Actual joint rates ``q̇_a``: the command with the locked joints' entries zeroed (§II).

    Parameters
    ----------
    arm : PlanarArm
    q : array_like, shape (..., n)
    xd : array_like, shape (m,) or (..., m)
    failed : int, sequence of int, or bool array
        Locked joints, numbered from 1 (see :func:`locked_mask`).
    law : ControlLaw, optional

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, actual_joint_velocity, paper
    >>> qa = actual_joint_velocity(PlanarArm(), [0.2, 0.9, 0.6], paper.XD, failed=2)
    >>> float(qa[1])
    0.0
    """
    qc = commanded_joint_velocity(arm, q, xd, law)
    mask = locked_mask(failed, arm.n, qc.shape[:-1])
    return np.where(mask, 0.0, qc)


def actual_task_velocity(
    arm: PlanarArm, q, xd, failed, law: ControlLaw | None = None
) -> np.ndarray:
    """Actual end-effector velocity ``ẋ_a = ⁱJ G K_e (x_d − x_a)`` (eq. 7).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, actual_task_velocity, commanded_joint_velocity, paper
    >>> arm, q, xd = PlanarArm(), np.array([0.2, 0.9, 0.6]), paper.XD
    >>> xa = actual_task_velocity(arm, q, xd, failed=2)
    >>> np.allclose(xa, arm.failed_jacob(q, 2) @ commanded_joint_velocity(arm, q, xd))
    True
    """
    qa = actual_joint_velocity(arm, q, xd, failed, law)
    q = np.broadcast_to(as_batch(q, arm.n, "q"), qa.shape)
    return (arm.jacob(q) @ qa[..., None])[..., 0]


# --------------------------------------------------------------------------- healthy motion
#: Local error tolerances of the nominal trajectories. With these the compiled
#: kernel's paths (DOP853 with its dense output) stay within 1e-9 rad of a DOP853
#: solution at rtol 1e-13: largest error 3.3e-10 over 500 start configurations of
#: the paper's sweep (1.1e-9 at rtol 2e-10; the Dormand–Prince 5(4) kernel before
#: it reached 8.4e-10 at these tolerances). That is below the range tests'
#: tolerance, so a range decision is the same as for the exact path except within
#: ~1e-9 rad of an end. The numpy engine (other arms) uses the same tolerances.
HEALTHY_RTOL = 1e-10
HEALTHY_ATOL = 1e-12


@dataclass(frozen=True, eq=False)
class HealthyMotion:
    """Nominal trajectories of the healthy arm, sampled evenly along the task-space line.

    Attributes
    ----------
    arm : PlanarArm
    law : ControlLaw
        Only ``law.weight`` shapes the path; gain and speed limit set :meth:`time`.
    xd : numpy.ndarray, shape (..., m)
    s : numpy.ndarray, shape (k,)
        Fraction of the straight line from ``x_0`` to ``x_d`` travelled, ``0 … 1``.
    q : numpy.ndarray, shape (..., k, n)
        Configurations at ``s`` (continuous angles, not wrapped).
    x : numpy.ndarray, shape (..., k, m)
        End-effector positions ``f(q)``; equal to ``x_0 + s (x_d − x_0)`` to round-off.
    singular_index : numpy.ndarray of int, shape (...)
        Index into ``s`` of the first sample at which the trajectory met a
        singular configuration, −1 if it never did. From that sample on ``q``
        repeats the last complete sample before it (which lies on the line).
    """

    arm: PlanarArm
    law: ControlLaw
    xd: np.ndarray
    s: np.ndarray
    q: np.ndarray
    x: np.ndarray
    singular_index: np.ndarray

    @property
    def singular(self) -> np.ndarray:
        """True for trajectories that met a singular configuration."""
        return self.singular_index >= 0

    def time(self, law: ControlLaw | None = None) -> np.ndarray:
        """Time at which the arm passes each sample, for a gain and speed limit.

        Without a cap the task error decays as ``e^{−K_e t}``, so
        ``t = −ln(1 − s)/K_e``; with a cap ``v`` the arm first moves at speed
        ``v`` until ``‖x_d − x‖ = v/K_e``. ``t = inf`` at ``s = 1``: the target is
        approached exponentially.

        Returns
        -------
        numpy.ndarray, shape (..., k)
        """
        law = self.law if law is None else as_control_law(law)
        D = np.linalg.norm(self.xd - self.x[..., 0, :], axis=-1)[..., None]
        remaining = (1.0 - self.s) * D
        K = law.gain
        with np.errstate(divide="ignore", invalid="ignore"):
            if law.max_speed is None:
                t = -np.log1p(-self.s) / K + 0.0 * D
            else:
                v = law.max_speed
                r_c = v / K
                capped = (D - remaining) / v
                t_enter = np.maximum(D - r_c, 0.0) / v
                expo = t_enter + np.log(np.minimum(D, r_c) / remaining) / K
                t = np.where(remaining > r_c, capped, expo)
            t = np.where(D == 0.0, 0.0, t)
        return t

    def plot(self, index=(), ax=None, **kwargs):
        """One nominal trajectory in the plane of two joints, in degrees.

        Delegates to :func:`fttools.plotting.plot_joint_path`, with ``q[index]``.

        Parameters
        ----------
        index : int or tuple of int
            The trajectory's position in the batch (``()`` for an unbatched call).
        ax : matplotlib.axes.Axes, optional
            A new figure's axes when omitted.
        **kwargs
            ``joints`` (default ``(1, 2)``) and the line's style: those of
            :func:`~fttools.plotting.plot_joint_path`.

        Returns
        -------
        matplotlib.lines.Line2D

        Examples
        --------
        >>> from fttools import PlanarArm, healthy_motion, paper
        >>> traj = healthy_motion(PlanarArm(), [[0.0, 1.0, 1.0], [1.0, -1.0, -1.0]], paper.XD)
        >>> traj.plot(1, joints=(2, 3)).get_xdata().shape
        (101,)
        """
        from fttools.plotting import plot_joint_path

        q = self.q[index]
        if q.ndim != 2:
            raise ValueError(
                f"index must pick one trajectory of the batch of shape {self.q.shape[:-2]}, "
                f"got {index!r}"
            )
        return plot_joint_path(q, ax, **kwargs)


def healthy_motion(
    arm: PlanarArm,
    q0,
    xd,
    *,
    n_points: int = 101,
    law: ControlLaw | None = None,
    rtol: float = HEALTHY_RTOL,
    atol: float = HEALTHY_ATOL,
    singular_rcond: float = SINGULAR_RCOND,
) -> HealthyMotion:
    """Healthy point-to-point trajectories from many start configurations at once.

    Integrates ``dq/ds = G(q) (x_d − x_0)`` for ``s`` from 0 to 1 — the
    time-domain law (eqs. 5–6) reparametrised by the fraction of the straight
    task-space line travelled, so neither ``K_e`` nor a speed limit enters —
    with the batched adaptive Dormand–Prince 5(4) method, each trajectory's
    steps landing exactly on the samples (for the 3R arm compiled, by DOP853 and
    its dense output: :func:`fttools.engine.compiled.planar_paths`). Every sample then gets a
    Gauss–Newton correction ``q ← q + G (x(s) − f(q))`` onto the line; the
    minimum-norm correction adds no self-motion, so it does not bias the
    path of the pseudoinverse (or ``W``-weighted) flow.

    Parameters
    ----------
    arm : PlanarArm
    q0 : array_like, shape (n,) or (..., n)
        Start configurations (radians).
    xd : array_like, shape (m,) or (..., m)
        Desired task position(s); broadcast against ``q0``.
    n_points : int, optional
        Samples along each trajectory, ``s = 0, 1/(k−1), …, 1`` (default 101).
    law : ControlLaw, optional
        Its ``weight`` selects the generalized inverse; the default is the pseudoinverse.
    rtol, atol : float, optional
        Integration tolerances (defaults :data:`HEALTHY_RTOL`, :data:`HEALTHY_ATOL`).
    singular_rcond : float, optional
        Threshold on ``σ_min/σ_max`` of ``J`` that marks a trajectory singular.

    Returns
    -------
    HealthyMotion

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §II eqs. (5)–(6); §V ("the forward
    trajectory to x_d for the healthy manipulator").

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, healthy_motion, paper
    >>> arm = PlanarArm()
    >>> traj = healthy_motion(arm, [[0.0, 1.0, 1.0], [1.0, -1.0, -1.0]], paper.XD, n_points=11)
    >>> traj.q.shape
    (2, 11, 3)
    >>> np.allclose(traj.x[:, -1], paper.XD)
    True
    """
    law = as_control_law(law)
    n_points = as_int(n_points, "n_points", minimum=2)
    rtol = as_positive_scalar(rtol, "rtol")
    atol = as_positive_scalar(atol, "atol")
    q0, xd, batch = _broadcast_inputs(arm, q0, xd)
    N = int(np.prod(batch, dtype=np.int64))
    q = np.array(q0.reshape(N, arm.n))
    xdf = xd.reshape(N, arm.m)
    x0 = arm.fkine(q)
    d = xdf - x0
    s = np.linspace(0.0, 1.0, int(n_points))

    field = VelocityField(arm, law, rcond=singular_rcond)
    if arm.m == 2 and arm.n == 3:
        from fttools.engine import compiled  # numba: imported (and its kernels loaded) on first use

        # The 3R arm of the paper and of every sweep: the compiled kernel, the same
        # integration and correction (fttools.engine.compiled).
        Q, X, singular_index = compiled.planar_paths(
            arm.links, field.cholesky, q, x0, d, s, rtol=rtol, atol=atol, rcond=singular_rcond
        )
    else:

        def velocity(qq, rows):
            v, _, bad = field.solve(qq, d[rows])
            return v, bad

        Q, singular_index = ode.integrate_at(velocity, q, s, rtol=rtol, atol=atol)
        # One Gauss–Newton step squares the integration error's task-space part (~rtol).
        line = x0[:, None, :] + s[None, :, None] * d[:, None, :]
        correction, _, bad = field.solve(Q, line - arm.fkine(Q))
        # Samples a singular trajectory did not reach repeat its last one reached.
        reached = (singular_index[:, None] < 0) | (np.arange(s.size) < singular_index[:, None])
        Q = np.where((reached & ~bad)[..., None], Q + correction, Q)
        last = np.where(singular_index < 0, s.size, singular_index) - 1
        Q = np.where(reached[..., None], Q, Q[np.arange(N), np.maximum(last, 0)][:, None, :])
        X = arm.fkine(Q)
    Q = Q.reshape((*batch, n_points, arm.n))
    return HealthyMotion(
        arm=arm,
        law=law,
        xd=np.array(xd),
        s=s,
        q=Q,
        x=X.reshape((*batch, n_points, arm.m)),
        singular_index=singular_index.reshape(batch),
    )


# --------------------------------------------------------------------------- motion with failures
@dataclass(frozen=True, eq=False)
class MotionResult:
    """Where simulated arms came to rest, and how.

    Attributes
    ----------
    arm : PlanarArm
    law : ControlLaw
    xd : numpy.ndarray, shape (..., m)
    locked : numpy.ndarray of bool, shape (..., n)
        Which joints were locked (joint ``i`` is column ``i − 1``).
    q0, q_final : numpy.ndarray, shape (..., n)
        Start and final configurations (continuous angles, not wrapped).
    x_final : numpy.ndarray, shape (..., m)
    outcome : numpy.ndarray of int, shape (...)
        :class:`Outcome` codes.
    time : numpy.ndarray, shape (...)
        Time at which each motion was stopped (in the units of ``1/K_e``).
    steps : numpy.ndarray of int, shape (...)
        Accepted integration steps.
    period : numpy.ndarray, shape (...)
        The period of a :attr:`Outcome.CYCLING` motion (time units of ``1/K_e``),
        NaN for the others.
    target_reachable : numpy.ndarray of bool, shape (...)
        Whether ``x_d`` lies in what the arm reaches with its locked angles
        (:meth:`PlanarArm.failed_workspace`; True for the pose task), decided
        before simulating.
    stiff : numpy.ndarray of bool, shape (...)
        Where the explicit step budget ran out and the implicit method
        (:data:`STIFF_MAX_STEPS`) integrated the motion again from its start
        (``steps`` then counts both).
    certified : numpy.ndarray of bool, shape (...)
        Where the motion was accepted as :attr:`Outcome.CORRECT` by the
        attraction certificate (``certify=True``; :mod:`fttools.model.certificate`):
        ``q_final`` is then the configuration it tends to, ``time`` and
        ``steps`` those at the certificate.
    time_to_converge : numpy.ndarray, shape (...)
        For :attr:`Outcome.CORRECT`: when ``‖x_d − x‖`` entered the ball of
        radius ``arrival_tol`` to stay in it (interpolated between accepted
        steps), in seconds (times scale as ``1/K_e``); NaN for the other outcomes. A
        motion stopped outside the ball — certified, or found at rest at
        ``x_d`` while still creeping toward it — adds the time its linearised
        motion takes from there (``ln(‖e‖/arrival_tol)/|λ|``, with
        :attr:`slowest_eigenvalue`). A speed limit slows the motion only while
        ``‖x_d − x‖ > v_max/K_e``: it lengthens the first part of the move, not
        the final convergence.
    slowest_eigenvalue : numpy.ndarray, shape (...)
        At the rest point reached (:attr:`Outcome.CORRECT` or
        :attr:`Outcome.ERRONEOUS`), the eigenvalue of the linearised motion
        (eq. 17, the healthy joints) with the largest real part (its real part;
        negative at a sink, in units of ``K_e``): how fast the last stretch
        converges. NaN elsewhere.
    """

    arm: PlanarArm
    law: ControlLaw
    xd: np.ndarray
    locked: np.ndarray
    q0: np.ndarray
    q_final: np.ndarray
    x_final: np.ndarray
    outcome: np.ndarray
    time: np.ndarray
    steps: np.ndarray
    period: np.ndarray
    target_reachable: np.ndarray
    stiff: np.ndarray
    certified: np.ndarray
    time_to_converge: np.ndarray
    slowest_eigenvalue: np.ndarray
    _paths: list | None = field(default=None, repr=False)

    @property
    def reached(self) -> np.ndarray:
        """True where the arm came to rest at ``x_d`` (correct convergence)."""
        return self.outcome == Outcome.CORRECT

    @property
    def at_rest(self) -> np.ndarray:
        """True where the arm came to rest (at ``x_d`` or at an erroneous stationary point)."""
        return (self.outcome == Outcome.CORRECT) | (self.outcome == Outcome.ERRONEOUS)

    @property
    def distance(self) -> np.ndarray:
        """Final task error ``‖x_d − f(q_final)‖``."""
        return np.linalg.norm(self.xd - self.x_final, axis=-1)

    def path(self, index=()) -> tuple[np.ndarray, np.ndarray]:
        """Times and configurations along one recorded motion (``record=True``).

        Parameters
        ----------
        index : int or tuple of int
            Position in the batch (``()`` for an unbatched call).

        Returns
        -------
        t : numpy.ndarray, shape (k,)
        q : numpy.ndarray, shape (k, n)
        """
        if self._paths is None:
            raise ValueError("paths were not recorded: call simulate_motion(..., record=True)")
        shape = self.outcome.shape
        flat = int(np.ravel_multi_index(np.atleast_1d(index), shape)) if shape else 0
        return self._paths[flat]

    def to_dict(self) -> dict:
        """JSON-ready summary, joint numbers from 1 and angles in degrees."""
        from fttools.util.circle import to_degrees

        return {
            "links": self.arm.links.tolist(),
            "xd": self.xd.tolist(),
            "failed_joints": [
                (np.flatnonzero(row) + 1).tolist() for row in self.locked.reshape(-1, self.arm.n)
            ]
            if self.locked.ndim > 1
            else (np.flatnonzero(self.locked) + 1).tolist(),
            "q0_deg": to_degrees(self.q0).tolist(),
            "q_final_deg": to_degrees(self.q_final).tolist(),
            "x_final": self.x_final.tolist(),
            "outcome": np.vectorize(lambda c: Outcome(c).name.lower(), otypes=[object])(
                self.outcome
            ).tolist(),
            "reached": self.reached.tolist(),
            "target_reachable": self.target_reachable.tolist(),
            "time": self.time.tolist(),
            "period": np.where(np.isnan(self.period), None, self.period).tolist(),
            "time_to_converge": np.where(
                np.isnan(self.time_to_converge), None, self.time_to_converge
            ).tolist(),
            "slowest_eigenvalue": np.where(
                np.isnan(self.slowest_eigenvalue), None, self.slowest_eigenvalue
            ).tolist(),
            "control": self.law.to_dict(),
        }

    def plot(self, index=(), ax=None, **kwargs):
        """One recorded motion (``record=True``) in the plane of two joints, in degrees.

        Delegates to :func:`fttools.plotting.plot_joint_path`, with the configurations
        of :meth:`path` ``(index)``.

        Parameters
        ----------
        index : int or tuple of int
            Position in the batch (``()`` for an unbatched call).
        ax : matplotlib.axes.Axes, optional
            A new figure's axes when omitted.
        **kwargs
            ``joints`` (default ``(1, 2)``) and the line's style: those of
            :func:`~fttools.plotting.plot_joint_path`.

        Returns
        -------
        matplotlib.lines.Line2D

        Examples
        --------
        >>> from fttools import PlanarArm, paper
        >>> from fttools.theory.motion import simulate_motion
        >>> motion = simulate_motion(PlanarArm(), [0.3, 0.6, -0.4], paper.XD, failed=2, record=True)
        >>> motion.plot(joints=(1, 3)).get_xdata().shape == motion.path()[0].shape
        True
        """
        from fttools.plotting import plot_joint_path

        return plot_joint_path(self.path(index)[1], ax, **kwargs)


#: Newton's method polishes a near-rest configuration with these finite-difference
#: and least-squares settings; it counts as at rest only if it moved at most
#: ``REST_MAX_MOVE`` rad and no eigenvalue of the healthy block of ``∂h/∂q`` has a
#: real part above ``REST_STABILITY_TOL`` (passing slowly near a saddle is not rest).
REST_NEWTON_STEPS = 10
REST_FD_STEP = 1e-6
REST_RCOND = 1e-10
REST_MAX_MOVE = 1e-2
REST_STABILITY_TOL = 1e-7


#: The recurrence test for arms that never come to rest (:attr:`Outcome.CYCLING`):
#: it starts after ``CYCLE_START_STEPS`` accepted steps (arms that rest take far
#: fewer), takes a plane through a point of the path normal to its velocity, and
#: looks at the path's forward crossings within ``CYCLE_NEAR`` rad of the point;
#: each becomes the next point, and two consecutive returns within ``CYCLE_TOL``
#: rad whose times agree to ``CYCLE_PERIOD_RTOL``, each after the path went at least
#: ``CYCLE_MIN_SIZE`` rad away, make the motion periodic (at a loose tolerance the
#: integration noise about a rest point loops by ~1e-6 rad; a motion that never rests
#: turns by whole radians). The
#: crossings are interpolated to ``O(h⁴)``; a slowly tightening spiral (a weak
#: focus) returns short of its start by more than ``CYCLE_TOL`` until it is close
#: to its rest point. Only the compiled 3R engine runs the test.
CYCLE_START_STEPS = 500
CYCLE_NEAR = 0.5
CYCLE_TOL = 1e-6
CYCLE_PERIOD_RTOL = 1e-6
CYCLE_MIN_SIZE = 1e-3
#: Rows still moving after ``max_steps`` explicit steps are integrated again from their
#: start by an implicit method (:func:`fttools.engine.ode.continue_stiff`, LSODA with the
#: analytic Jacobian of the field, :func:`fttools.model.field.field_jacobian`) for at most
#: this many steps.
STIFF_MAX_STEPS = 20_000
#: Central-difference step (rad) of the Jacobian where the analytic one is undefined.
STIFF_FD_STEP = 1e-7
#: The motions are integrated in the field with this singular rule, far inside the
#: stop test's (:data:`SINGULAR_RCOND`): a field zeroed just where the motion stops is
#: discontinuous there, and a motion drawn to the threshold crawls along it (its steps
#: into the zeroed band are rejected, the accepted ones stay outside). The reference
#: integrates the field band-free and stops at the threshold by event location
#: (:mod:`fttools.reference`); here the band moves, by this factor, to where no
#: accepted step can reach it without stopping first (1e-8 at the default threshold).
FIELD_RCOND_RATIO = 1e-4
#: ``x_d`` within this fraction of the reach outside the failed arm's annulus still
#: counts as reachable (it would be reached only at a singular configuration).
UNREACHABLE_MARGIN = 1e-9
#: The numpy engine's stop code for a certified row (reported as CORRECT).
_CERTIFIED = max(Outcome) + 1
#: The settings and status codes the compiled kernel takes, in its order.
_KERNEL_REST = (REST_NEWTON_STEPS, REST_FD_STEP, REST_RCOND, REST_MAX_MOVE, REST_STABILITY_TOL)
_KERNEL_CYCLE = (CYCLE_START_STEPS, CYCLE_NEAR, CYCLE_TOL, CYCLE_PERIOD_RTOL, CYCLE_MIN_SIZE)
_KERNEL_CODES = (ode.CONTINUE, Outcome.CORRECT, Outcome.ERRONEOUS, Outcome.SINGULAR,
                 Outcome.NOT_CONVERGED, Outcome.CYCLING)  # fmt: skip


#: ``field_jacobian`` is undefined below this singular-value ratio of ``J``.
SLOWEST_RCOND_FLOOR = 1e-9


def slowest_eigenvalues(
    arm: PlanarArm, q, xd, failed, law: ControlLaw | None = None, *, rcond=SINGULAR_RCOND
) -> np.ndarray:
    """Real part of the slowest eigenvalue of the failed arm's linearised motion at ``q`` (eq. 17).

    The eigenvalue with the largest real part of ``J̄ = ∂g/∂q``
    (:func:`fttools.model.field.field_jacobian`) restricted to the healthy joints;
    at a sink it is negative, and ``1/|λ|`` is the time constant of the last
    stretch of the motion. With more healthy joints than task coordinates the
    eigenvalues 0 of the self-motion are left out. NaN where ``J`` is singular
    (``rcond``, at least :data:`SLOWEST_RCOND_FLOOR`).

    Parameters
    ----------
    arm : PlanarArm
    q : array_like, shape (..., n)
    xd : array_like, shape (m,) or (..., m)
    failed : int, sequence of int, or bool array
    law : ControlLaw, optional

    Returns
    -------
    numpy.ndarray, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.theory.motion import slowest_eigenvalues
    >>> arm = PlanarArm()
    >>> q = np.radians([10.0, 80.0, 30.0])
    >>> bool(slowest_eigenvalues(arm, q, arm.fkine(q), failed=3) < 0)
    True
    """
    law = as_control_law(law)
    q = as_batch(q, arm.n, "q")
    batch = q.shape[:-1]
    xd = np.broadcast_to(np.asarray(xd, dtype=np.float64), (*batch, arm.m))
    locked = locked_mask(failed, arm.n, batch)
    # The singular rule of the field (the weighted J), and field_jacobian's own floor.
    _, ratio, _ = gram_inverse(arm.jacob(q), law.weight_inverse(arm.n))
    ok = ratio >= max(rcond, SLOWEST_RCOND_FLOOR)
    out = np.full(batch, np.nan)
    if not np.any(ok):
        return out
    A = field_jacobian(arm, q[ok], xd[ok], locked[ok], law)
    # The locked joints' zero rows and columns would add eigenvalues 0: push them far down.
    scale = 1.0 + np.abs(A).sum(axis=(-2, -1))
    A = A - np.eye(arm.n) * (locked[ok] * 1e6 * scale[:, None])[:, None, :]
    values = np.linalg.eigvals(A).real
    # With more healthy joints than task coordinates the rest points form a manifold
    # (self-motion): its directions add eigenvalues 0, which say nothing of the approach.
    extra = np.maximum((~locked[ok]).sum(axis=-1) - arm.m, 0)
    order = np.argsort(np.abs(values), axis=-1)
    rank = np.argsort(order, axis=-1)  # rank of each eigenvalue by |real part|
    values = np.where(rank < extra[:, None], -np.inf, values)
    slowest = values.max(axis=-1)
    out[ok] = np.where(np.isfinite(slowest), slowest, np.nan)
    return out
    A = field_jacobian(arm, q[ok], xd[ok], locked[ok], law)
    # The locked joints' zero rows and columns would add eigenvalues 0: push them far down.
    scale = 1.0 + np.abs(A).sum(axis=(-2, -1))
    A = A - np.eye(arm.n) * (locked[ok] * 1e6 * scale[:, None])[:, None, :]
    out[ok] = np.linalg.eigvals(A).real.max(axis=-1)
    return out


def target_reachable(arm: PlanarArm, q, xd, failed) -> np.ndarray:
    """Whether each failed arm can still reach ``x_d`` with its locked angles (§III).

    The closed-form annulus of :meth:`PlanarArm.failed_workspace` per row, with
    :data:`UNREACHABLE_MARGIN`; a healthy row, or the pose task, is True.

    Parameters
    ----------
    arm : PlanarArm
    q : array_like, shape (..., n)
    xd : array_like, shape (..., m)
    failed : int, sequence of int, or bool array
        Locked joints, as for :func:`simulate_motion`.

    Returns
    -------
    numpy.ndarray of bool, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm
    >>> from fttools.theory.motion import target_reachable
    >>> arm = PlanarArm([1.0, 0.7, 0.4])
    >>> q = np.radians([[30, 10, 40], [30, 90, 40]])
    >>> target_reachable(arm, q, [0.735, 0.735], failed=2).tolist()
    [False, True]
    """
    q, xd, batch = _broadcast_inputs(arm, q, xd)
    locked = locked_mask(failed, arm.n, batch)
    N = int(np.prod(batch, dtype=np.int64))
    return _reachable_rows(
        arm, q.reshape(N, arm.n), xd.reshape(N, arm.m), locked.reshape(N, arm.n)
    ).reshape(batch)


def _reachable_rows(arm, q, xd, locked):
    out = np.ones(len(q), dtype=bool)
    if arm.task != "position" or not locked.any():
        return out
    patterns, inverse = np.unique(locked, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    margin = UNREACHABLE_MARGIN * arm.reach
    for k, pattern in enumerate(patterns):
        if not pattern.any():
            continue
        rows = np.flatnonzero(inverse == k)
        center, inner, outer = arm.failed_workspace(q[rows], (np.flatnonzero(pattern) + 1).tolist())
        r = np.linalg.norm(xd[rows] - center, axis=-1)
        out[rows] = (r >= inner - margin) & (r <= outer + margin)
    return out


def _rest_point(field, q, locked, rest_tol):
    """Polish near-rest configurations onto the equilibrium they approach.

    Returns the polished configurations and a mask of those that qualified
    (see the constants above): the residual of the gain-free field is at most
    ``1e-3 · rest_tol``, the move is small and the equilibrium attracts.
    """
    tol = 1e-3 * rest_tol
    start = q.copy()
    q = newton_rest(
        field, q, locked, tol=tol, max_iter=REST_NEWTON_STEPS, step=REST_FD_STEP, rcond=REST_RCOND
    )
    A = finite_difference_jacobian(field, q, locked, REST_FD_STEP)
    ok = (
        (np.linalg.norm(field(q), axis=-1) <= tol)
        & (np.linalg.norm(q - start, axis=-1) <= REST_MAX_MOVE)
        & is_attracting(A, locked, tol=REST_STABILITY_TOL)
    )
    return q, ok


def simulate_motion(
    arm: PlanarArm,
    q0,
    xd,
    *,
    failed=(),
    law: ControlLaw | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    xtol: float | None = None,
    rest_tol: float = 1e-6,
    max_steps: int = 20_000,
    singular_rcond: float = SINGULAR_RCOND,
    record: bool = False,
    unreachable: str = "simulate",
    stiff_steps: int = STIFF_MAX_STEPS,
    field_rcond: float | None = None,
    certify: bool = False,
    arrival_tol: float | None = None,
) -> MotionResult:
    """Simulate many arms with locked joints under the control law until they come to rest.

    Integrates ``q̇ = P G(q) ẋ_c(q)`` in time, where ``P`` zeroes the locked
    joints' rates (eqs. 3, 5–7), for every start configuration at once with
    a batched adaptive Dormand–Prince 5(4) method. The locked joints keep
    their angles from ``q0``: the failure happens at the start configuration.
    For the 3R arm the integration and the stop test below run compiled, row by
    row (:func:`fttools.engine.compiled.planar_failed_motions`, the same method and the
    same tests); ``record=True`` and other arms use the batched numpy engine.

    A motion stops, per configuration, at the first of:

    * ``σ_min/σ_max`` of ``J`` below ``singular_rcond`` → :attr:`Outcome.SINGULAR`;
    * ``‖x_d − x‖ ≤ xtol`` → :attr:`Outcome.CORRECT`;
    * the gain-free speed ``‖q̇‖/σ`` below ``rest_tol`` and Newton's method
      finds, within 0.01 rad, an attracting equilibrium of the failed arm →
      the arm is at rest there (the polished equilibrium is reported) and
      the outcome is :attr:`Outcome.CORRECT` if it lies at ``x_d``, else
      :attr:`Outcome.ERRONEOUS`. Near-rest passages close to a saddle do
      not stop the motion;
    * (3R arm, compiled engine) the motion found periodic by the recurrence
      test (see :data:`CYCLE_START_STEPS`) → :attr:`Outcome.CYCLING`, with its
      period;
    * ``max_steps`` accepted steps: the motion is integrated again from its
      start by an implicit method (LSODA with the field's analytic Jacobian,
      the same stop tests; :attr:`MotionResult.stiff`) for up to
      ``stiff_steps`` steps (not with ``record=True``), then →
      :attr:`Outcome.NOT_CONVERGED`.

    Before simulating, each row's ``x_d`` is checked against what the arm
    reaches with its locked angles (:attr:`MotionResult.target_reachable`). An
    arm that cannot reach ``x_d`` may still come to rest elsewhere or move
    forever; ``unreachable="stop"`` skips simulating it
    (:attr:`Outcome.UNREACHABLE`), where only "reaches ``x_d`` or not" matters
    (the sweep's brute force, the truth).

    The rest test uses the velocity field with unit gain and no cap, so it
    does not depend on ``K_e`` or the speed limit.

    Parameters
    ----------
    arm : PlanarArm
    q0 : array_like, shape (n,) or (..., n)
        Configurations at the moment of failure (radians).
    xd : array_like, shape (m,) or (..., m)
        Desired task position(s); broadcast against ``q0``.
    failed : int, sequence of int, or bool array, optional
        Locked joints, numbered from 1, or a mask per configuration (see
        :func:`locked_mask`). Default: none (the healthy arm).
    law : ControlLaw, optional
        Gain, speed limit and weighting; default ``K_e = 1``, no cap, ``W = I``.
    rtol, atol : float, optional
        Integration tolerances on the joint angles.
    xtol : float, optional
        Task-space tolerance for "at ``x_d``"; default ``1e-8 × reach``.
    rest_tol : float, optional
        Gain-free joint speed (rad per unit time at ``K_e = 1``) below which
        the arm is tested for rest (default 1e-6).
    max_steps : int, optional
        Step budget per configuration.
    singular_rcond : float, optional
    record : bool, optional
        Keep every accepted step, for :meth:`MotionResult.path` (the numpy engine).
    unreachable : {"simulate", "stop"}, optional
        What to do with a row whose ``x_d`` is out of the failed arm's reach:
        simulate it (default) or report :attr:`Outcome.UNREACHABLE` at once.
    stiff_steps : int, optional
        Steps of the implicit method for a motion still moving after
        ``max_steps`` explicit ones (default :data:`STIFF_MAX_STEPS`; 0: none).
    field_rcond : float, optional
        The singular rule of the field the motions are integrated in (default
        :data:`FIELD_RCOND_RATIO` × ``singular_rcond``); at most
        ``singular_rcond``. ``singular_rcond`` itself zeroes the field just where
        the motion stops: some motions then crawl along the threshold and end
        :attr:`Outcome.NOT_CONVERGED`.
    certify : bool, optional
        Accept a motion as :attr:`Outcome.CORRECT` as soon as it is provably
        inside the region of attraction of the rest point at ``x_d``
        (:func:`fttools.model.certificate.attraction_certificate`, tried after an
        accepted step once ``‖x_d − x‖`` is below
        :data:`~fttools.model.certificate.CERTIFY_FROM` of the reach, and after a
        failed try again once the error has shrunk by
        :data:`~fttools.model.certificate.CERTIFY_RETRY`) instead of
        integrating the last digits: the outcomes are the same, fewer steps are
        taken, ``q_final`` is where the motion tends to and ``time`` is when it
        was certified (default False: the whole motion).
    arrival_tol : float, optional
        The radius of the ball around ``x_d`` for :attr:`MotionResult.time_to_converge`
        (default ``xtol``).

    Returns
    -------
    MotionResult

    References
    ----------
    Goel, Maciejewski & Balakrishnan, §II eqs. (3)–(7), §IV.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper, simulate_motion
    >>> arm = PlanarArm()
    >>> res = simulate_motion(arm, np.radians([0.0, 90.0, 45.0]), paper.XD, failed=3)
    >>> res.outcome.item() == 0, bool(res.distance < 1e-7)
    (True, True)
    >>> float(np.degrees(res.q_final[2]))  # joint 3 stayed locked
    45.0
    """
    law = as_control_law(law)
    q0, xd, batch = _broadcast_inputs(arm, q0, xd)
    locked = locked_mask(failed, arm.n, batch)
    if xtol is None:
        xtol = 1e-8 * arm.reach
    xtol = as_positive_scalar(xtol, "xtol")
    rest_tol = as_positive_scalar(rest_tol, "rest_tol")
    max_steps = as_int(max_steps, "max_steps", minimum=1)
    stiff_steps = as_int(stiff_steps, "stiff_steps", minimum=0)
    singular_rcond = as_positive_scalar(singular_rcond, "singular_rcond")
    if field_rcond is None:
        field_rcond = FIELD_RCOND_RATIO * singular_rcond
    field_rcond = as_positive_scalar(field_rcond, "field_rcond")
    if field_rcond > singular_rcond:
        raise ValueError(
            f"field_rcond ({field_rcond:g}) must not exceed singular_rcond ({singular_rcond:g}):"
            " the motions would be stopped by a field already zero"
        )
    if not isinstance(certify, (bool, np.bool_)):
        raise TypeError(f"certify must be True or False, got {certify!r}")
    arrival_tol = xtol if arrival_tol is None else as_positive_scalar(arrival_tol, "arrival_tol")
    if unreachable not in ("simulate", "stop"):
        raise ValueError(f"unreachable must be 'simulate' or 'stop', got {unreachable!r}")
    N = int(np.prod(batch, dtype=np.int64))
    y0 = q0.reshape(N, arm.n)
    xdf = xd.reshape(N, arm.m)
    lockf = locked.reshape(N, arm.n)

    reachable = _reachable_rows(arm, y0, xdf, lockf)
    q_final = y0.copy()
    status = np.full(N, int(Outcome.UNREACHABLE), dtype=np.int64)
    t = np.zeros(N)
    steps = np.zeros(N, dtype=np.int64)
    period = np.full(N, np.nan)
    certified = np.zeros(N, dtype=bool)
    # When ‖x_d − x‖ last entered the ball of radius arrival_tol (NaN while outside), and
    # the error and time of the last accepted step: the arrival time of every row.
    arrival = np.full(N, np.nan)
    last_error = np.full(N, np.inf)
    last_t = np.zeros(N)
    rows = np.arange(N) if unreachable == "simulate" else np.flatnonzero(reachable)
    paths = [(np.zeros(1), y0[i][None].copy()) for i in range(N)] if record else None
    field = VelocityField(arm, law, rcond=singular_rcond)
    certify_from = CERTIFY_FROM * arm.reach
    certify_limit = np.full(rows.size, certify_from)
    lockf_free = (~lockf[rows]).sum(axis=-1) == arm.m
    dynamics = VelocityField(arm, law, rcond=field_rcond)
    # The numpy engine's field and stop test on the rows simulated (its row numbers are theirs).
    xds, locks = xdf[rows], lockf[rows]

    def unit_gain_field(q, rows):
        h, error, ratio, _ = field.gain_free(q, xds[rows], locks[rows])
        return h, error, ratio

    def rhs(q, rows):
        h, error, _, _ = dynamics.gain_free(q, xds[rows], locks[rows])
        return law.speed_factor(np.linalg.norm(error, axis=-1))[:, None] * h

    def watch(tt, q, which):
        # The arrival time as the compiled kernel keeps it (``which`` index all N rows).
        error = np.linalg.norm(xdf[which] - arm.fkine(q), axis=-1)
        inside = error <= arrival_tol
        entered = inside & (last_error[which] > arrival_tol)
        with np.errstate(divide="ignore", invalid="ignore"):
            share = np.where(
                error > 0,
                np.log(last_error[which] / arrival_tol) / np.log(last_error[which] / error),
                1.0,
            )
        share = np.where(np.isfinite(share), share, 1.0)
        t_in = last_t[which] + share * (tt - last_t[which])
        arrival[which] = np.where(inside, np.where(entered, t_in, arrival[which]), np.nan)
        last_error[which], last_t[which] = error, tt

    def check(q, f, rows):
        h, error, ratio = unit_gain_field(q, rows)
        code = np.full(rows.size, ode.CONTINUE, dtype=np.int64)
        code = np.where(np.linalg.norm(error, axis=-1) <= xtol, Outcome.CORRECT, code)
        code = np.where(ratio < singular_rcond, Outcome.SINGULAR, code)
        q_out = q
        near_rest = (code == ode.CONTINUE) & (np.linalg.norm(h, axis=-1) <= rest_tol)
        if np.any(near_rest):
            idx = np.flatnonzero(near_rest)
            sub_rows = rows[idx]
            q_star, ok = _rest_point(
                lambda qq: unit_gain_field(qq, sub_rows)[0],
                q[idx],
                locks[sub_rows],
                rest_tol,
            )
            at_target = np.linalg.norm(xds[sub_rows] - arm.fkine(q_star), axis=-1) <= xtol
            code[idx] = np.where(
                ok, np.where(at_target, Outcome.CORRECT, Outcome.ERRONEOUS), code[idx]
            )
            q_out = q.copy()
            q_out[idx] = q_star
        distance = np.linalg.norm(error, axis=-1)
        near = (code == ode.CONTINUE) & (distance <= certify_limit[rows])
        if certify and np.any(near):
            idx = np.flatnonzero(near)
            ok, q_limit = attraction_certificate(
                arm, q[idx], xds[rows[idx]], locks[rows[idx]], law, rcond=singular_rcond, xtol=xtol
            )
            # As the compiled kernel: the next try once the error has shrunk by CERTIFY_RETRY.
            certify_limit[rows[idx]] = np.where(
                lockf_free[rows[idx]], CERTIFY_RETRY * distance[idx], -1.0
            )
            code[idx[ok]] = _CERTIFIED
            q_out = q_out.copy() if q_out is q else q_out
            q_out[idx[ok]] = q_limit[ok]
        return code, q_out

    if rows.size and arm.m == 2 and arm.n == 3 and not record:
        from fttools.engine import compiled  # numba: imported (and its kernels loaded) on first use

        # The 3R arm of every sweep and of the truth: the compiled kernel, the same
        # integration and stop test row by row, and the recurrence test (fttools.engine.compiled).
        kernel_certify = (
            float(certify), jacobian_lipschitz(arm.links),
            1.0 if field.cholesky is None else float(np.linalg.norm(field.cholesky, 2)),
            certify_from, CERTIFY_RADIUS, CERTIFY_EIGEN_GAP, CERTIFY_MAX_CONDITION,
            CERTIFY_NEWTON_STEPS, CERTIFY_RETRY,
        )  # fmt: skip
        (q_final[rows], status[rows], steps[rows], t[rows], period[rows], certified[rows],
         arrival[rows], last_error[rows]) = compiled.planar_failed_motions(
            arm.links, field.cholesky, y0[rows], xdf[rows], lockf[rows],
            gain=law.gain, max_speed=np.inf if law.max_speed is None else law.max_speed,
            rtol=rtol, atol=atol, xtol=xtol, rest_tol=rest_tol, max_steps=max_steps,
            rcond=singular_rcond, field_rcond=field_rcond, rest=_KERNEL_REST,
            cycle=_KERNEL_CYCLE, certify=kernel_certify, codes=_KERNEL_CODES,
            arrival_tol=arrival_tol,
        )  # fmt: skip
    elif rows.size:
        sol = ode.integrate(
            rhs,
            y0[rows],
            check,
            rtol=rtol,
            atol=atol,
            max_steps=max_steps,
            max_steps_status=int(Outcome.NOT_CONVERGED),
            record=record,
            observe=lambda tt, q, sub: watch(tt, q, rows[sub]),
        )
        q_final[rows], status[rows], t[rows], steps[rows] = sol.y, sol.status, sol.t, sol.steps
        certified[rows] = sol.status == _CERTIFIED
        status[certified] = Outcome.CORRECT
        if record:
            for k, i in enumerate(rows):
                paths[i] = sol.paths[k]
    stiff = np.zeros(N, dtype=bool)
    crawling = (
        np.flatnonzero(status[rows] == Outcome.NOT_CONVERGED) if stiff_steps and not record else []
    )
    if len(crawling):
        # Rows that exhausted the explicit budget crawl past a nearly singular configuration,
        # where the field is stiff. An implicit method integrates them again from their
        # start: where the explicit one crawled it may have left the path (continued from
        # there, LSODA crawls too; from the start it passes in a few hundred steps).
        def jacobian(q, k):
            i = crawling[k]
            try:
                return field_jacobian(arm, q, xds[i], locks[i], law)
            except ValueError:  # J singular at this stage: central differences of the field
                eye = np.eye(arm.n) * STIFF_FD_STEP
                f = [rhs(np.stack([q + e, q - e]), np.array([i, i])) for e in eye]
                return np.stack([(a - b) / (2 * STIFF_FD_STEP) for a, b in f], axis=-1)

        row_rhs, row_check = (
            (lambda q, k: rhs(q, crawling[k])),
            (lambda q, f, k: check(q, f, crawling[k])),
        )
        if arm.m == 2 and arm.n == 3 and not record:
            # The compiled kernel's field and stop test, one configuration at a time.
            L = np.eye(3) if field.cholesky is None else field.cholesky
            max_speed = np.inf if law.max_speed is None else law.max_speed
            rest, codes = np.array(_KERNEL_REST), np.array(_KERNEL_CODES)

            def row_rhs(q, k):
                i = crawling[k[0]]
                return compiled.failed_rhs(
                    arm.links, L, q[0], xds[i], locks[i], field_rcond, law.gain, max_speed
                )[None]

            def row_check(q, f, k):
                i = crawling[k[0]]
                code, q_star = compiled.failed_check(
                    arm.links,
                    L,
                    q[0],
                    xds[i],
                    locks[i],
                    singular_rcond,
                    xtol,
                    rest_tol,
                    rest,
                    codes,
                )
                return np.array([code]), q_star[None]

        where = rows[crawling]
        arrival[where], last_error[where], last_t[where] = np.nan, np.inf, 0.0
        certify_limit[crawling] = certify_from  # integrated again from the start
        done = ode.continue_stiff(
            row_rhs, jacobian, y0[where], np.zeros(len(crawling)), row_check,
            rtol=rtol, atol=atol, max_steps=stiff_steps,
            max_steps_status=int(Outcome.NOT_CONVERGED),
            observe=lambda tt, q, k: watch(tt, q, where[k]),
        )  # fmt: skip
        q_final[where], status[where], t[where] = done.y, done.status, done.t
        steps[where] += done.steps
        stiff[where] = True
        # The numpy engine's check certifies in the continuation too (the compiled one does not).
        certified[where] = done.status == _CERTIFIED
        status[where[certified[where]]] = Outcome.CORRECT
    slowest = np.full(N, np.nan)
    at_rest = np.flatnonzero((status == Outcome.CORRECT) | (status == Outcome.ERRONEOUS))
    if at_rest.size:
        slowest[at_rest] = slowest_eigenvalues(
            arm, q_final[at_rest], xdf[at_rest], lockf[at_rest], law, rcond=singular_rcond
        )
    converged = np.zeros(N)
    converged[:] = np.nan
    correct = status == Outcome.CORRECT
    converged[correct] = arrival[correct]
    # A certified motion was accepted before it entered the ball: its last stretch is the
    # linearised one, ‖e‖ ∝ exp(λ t), from the error at the certificate.
    tail = correct & np.isnan(arrival) & np.isfinite(last_error) & (slowest < 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        converged[tail] = t[tail] + np.log(last_error[tail] / arrival_tol) / -slowest[tail]
    q_final = q_final.reshape((*batch, arm.n))
    return MotionResult(
        arm=arm,
        law=law,
        xd=np.array(xd),
        locked=locked,
        q0=np.array(q0),
        q_final=q_final,
        x_final=arm.fkine(q_final),
        outcome=status.reshape(batch),
        time=t.reshape(batch),
        steps=steps.reshape(batch),
        period=period.reshape(batch),
        target_reachable=reachable.reshape(batch),
        stiff=stiff.reshape(batch),
        certified=certified.reshape(batch),
        time_to_converge=converged.reshape(batch),
        slowest_eigenvalue=slowest.reshape(batch),
        _paths=paths,
    )
