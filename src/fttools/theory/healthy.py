"""Nominal trajectories of the healthy arm along the straight task-space line (paper §II, §V).

:func:`healthy_motion` integrates the healthy arm's point-to-point motion
(eqs. 5–6) as a function of the fraction ``s ∈ [0, 1]`` of the straight
task-space line travelled. Along it ``dq/ds = G(q) (x_d − x_0)``; a batched
adaptive Dormand–Prince method whose steps land on the samples (for the 3R arm
compiled: DOP853 and its dense output,
:func:`fttools.engine.healthy_kernel.planar_paths`), plus a Newton correction
back onto the line, keeps ``f(q(s))`` on the line to round-off. Neither ``K_e``
nor a speed limit enters the path; :meth:`HealthyMotion.time` adds them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fttools.engine import ode
from fttools.model.arm import CLOSED_FORM_3R, PLANAR_CHAIN, PlanarArm
from fttools.model.field import SINGULAR_RCOND, VelocityField
from fttools.model.law import ControlLaw, as_control_law
from fttools.model.spatial import arm_from_dict
from fttools.theory.velocities import broadcast_inputs
from fttools.util.deprecation import renamed_keywords
from fttools.util.store import array_from_json
from fttools.util.validation import as_choice, as_int, as_positive_scalar

__all__ = ["HealthyMotion", "healthy_motion"]

#: Local error tolerances of the nominal trajectories. With these the compiled
#: kernel's paths (DOP853 with its dense output) stay within 1e-9 rad of a DOP853
#: solution at rtol 1e-13: largest error 3.3e-10 over 500 start configurations of
#: the paper's sweep (1.1e-9 at rtol 2e-10; the Dormand–Prince 5(4) kernel before
#: it reached 8.4e-10 at these tolerances). That is below the range tests'
#: tolerance, so a range decision is the same as for the exact path except within
#: ~1e-9 rad of an end. The numpy engine (other arms) uses the same tolerances.
HEALTHY_RTOL = 1e-10
HEALTHY_ATOL = 1e-12
#: The integrations of :func:`healthy_motion`: ``"compiled"`` (the 3R arm's DOP853
#: kernel, or the chain kernel), ``"numpy"`` (the reference, any arm), ``"auto"``.
HEALTHY_ENGINES = ("auto", "compiled", "numpy")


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

    def to_dict(self) -> dict:
        """JSON-ready, radians: :meth:`from_dict` rebuilds it bit for bit."""
        return {
            "arm": self.arm.to_dict(),
            "law": self.law.to_dict(),
            "xd": self.xd.tolist(),
            "s": self.s.tolist(),
            "q": self.q.tolist(),
            "x": self.x.tolist(),
            "singular_index": self.singular_index.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> HealthyMotion:
        """The trajectories of :meth:`to_dict`.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm, paper
        >>> from fttools.theory.healthy import HealthyMotion, healthy_motion
        >>> paths = healthy_motion(PlanarArm(), [0.3, 0.6, -0.4], paper.XD, n_points=5)
        >>> np.array_equal(HealthyMotion.from_dict(paths.to_dict()).q, paths.q)
        True
        """
        arm = arm_from_dict(data["arm"])
        index = array_from_json(data["singular_index"], np.int64)
        s = array_from_json(data["s"])
        samples = (*index.shape, len(s))
        return cls(
            arm=arm,
            law=ControlLaw.from_dict(data["law"]),
            xd=array_from_json(data["xd"], shape=(*index.shape, arm.m)),
            s=s,
            q=array_from_json(data["q"], shape=(*samples, arm.n)),
            x=array_from_json(data["x"], shape=(*samples, arm.m)),
            singular_index=index,
        )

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
        arm = self.arm
        D = np.linalg.norm(
            arm.task_scale * arm.task_difference(self.xd, self.x[..., 0, :]), axis=-1
        )
        D = D[..., None]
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


@renamed_keywords(singular_rcond="rcond")
def healthy_motion(
    arm: PlanarArm,
    q0,
    xd,
    *,
    n_points: int = 101,
    law: ControlLaw | None = None,
    rtol: float = HEALTHY_RTOL,
    atol: float = HEALTHY_ATOL,
    rcond: float = SINGULAR_RCOND,
    engine: str = "auto",
) -> HealthyMotion:
    """Healthy point-to-point trajectories from many start configurations at once.

    Integrates ``dq/ds = G(q) (x_d − x_0)`` for ``s`` from 0 to 1 — the
    time-domain law (eqs. 5–6) reparametrised by the fraction of the straight
    task-space line travelled, so neither ``K_e`` nor a speed limit enters —
    with the batched adaptive Dormand–Prince 5(4) method, each trajectory's
    steps landing exactly on the samples (for the 3R arm compiled, by DOP853 and
    its dense output: :func:`fttools.engine.healthy_kernel.planar_paths`). Every sample then gets a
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
    rcond : float, optional
        Threshold on ``σ_min/σ_max`` of ``J`` that marks a trajectory singular.
    engine : {"auto", "compiled", "numpy"}, optional
        ``"compiled"``: the 3R arm's DOP853 kernel, or for another planar arm of at
        most seven joints the chain kernel (:mod:`fttools.engine.chain_paths`, the
        numpy path's method compiled); ``"numpy"``: the batched Dormand–Prince 5(4)
        integration in numpy (:func:`fttools.engine.ode.integrate_at`), the reference
        for any arm; ``"auto"`` (default) the compiled kernel where there is one.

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
    engine = as_choice(engine, "engine", HEALTHY_ENGINES)
    n_points = as_int(n_points, "n_points", minimum=2)
    rtol = as_positive_scalar(rtol, "rtol")
    atol = as_positive_scalar(atol, "atol")
    q0, xd, batch = broadcast_inputs(arm, q0, xd)
    N = int(np.prod(batch, dtype=np.int64))
    q = np.array(q0.reshape(N, arm.n))
    xdf = xd.reshape(N, arm.m)
    x0 = arm.fkine(q)
    # The straight line to x_d in the task space; a pose turns the short way round.
    d = arm.task_difference(xdf, x0)
    s = np.linspace(0.0, 1.0, int(n_points))

    field = VelocityField(arm, law, rcond=rcond)
    compiled = engine != "numpy"
    if compiled:
        # numba: imported (and the kernels loaded) on first use
        from fttools.engine.chain import MAX_JOINTS

        planar = PLANAR_CHAIN in arm.capabilities
        if engine == "compiled" and not (planar and arm.n <= MAX_JOINTS):
            raise ValueError(
                f"engine 'compiled' runs planar arms of at most {MAX_JOINTS} joints; this arm "
                f"has {arm.n}{'' if planar else ' and is spatial'} (engine='numpy' runs any)"
            )
        compiled = planar and arm.n <= MAX_JOINTS
    if compiled and CLOSED_FORM_3R in arm.capabilities:
        # numba: imported (and its kernel loaded) on first use
        from fttools.engine import healthy_kernel

        # The 3R arm of the paper and of every sweep: the compiled kernel, the same
        # integration and correction (fttools.engine.healthy_kernel).
        Q, X, singular_index = healthy_kernel.planar_paths(
            arm.links, field.cholesky, q, x0, d, s, rtol=rtol, atol=atol, rcond=rcond
        )
    elif compiled:
        from fttools.engine import chain_paths

        # Any other planar chain: the numpy path's method and correction, compiled.
        Q, X, singular_index = chain_paths.chain_paths(
            arm.links, field.cholesky, q, x0, d, s, rtol=rtol, atol=atol, rcond=rcond
        )
    else:

        def velocity(qq, rows):
            v, _, bad = field.solve(qq, d[rows])
            return v, bad

        Q, singular_index = ode.integrate_at(velocity, q, s, rtol=rtol, atol=atol)
        # One Gauss–Newton step squares the integration error's task-space part (~rtol).
        line = arm.task_line(x0[:, None, :], d[:, None, :], s[None, :, None])
        correction, _, bad = field.solve(Q, arm.task_error(line, Q))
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
