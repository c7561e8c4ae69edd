"""How simulated motions of the failed arm end, and what is kept of them (paper §IV).

:class:`Outcome` names the behaviours of §IV — correct and erroneous
convergence, no convergence, a singular configuration — plus a motion that
never rests (a cycle) and a target out of the failed arm's reach (§III);
:class:`MotionResult` is what :func:`fttools.theory.motion.simulate_motion`
returns, every engine of :mod:`fttools.theory.engines` alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path

import numpy as np

from fttools.model.arm import PlanarArm
from fttools.model.law import ControlLaw
from fttools.model.spatial import arm_from_dict
from fttools.util import store
from fttools.util.store import array_from_json, json_array

__all__ = ["MotionResult", "Outcome"]


#: The fields :meth:`MotionResult.to_dict` adds for :meth:`MotionResult.from_dict`, and
#: their types (its ``outcome`` is the names, ``outcome_code`` the codes).
_EXACT = {
    "locked": bool,
    "q0": np.float64,
    "q_final": np.float64,
    "outcome_code": np.int64,
    "steps": np.int64,
    "stiff": bool,
    "certified": bool,
    "time_extrapolated": bool,
}
#: The fields whose keys of :meth:`MotionResult.to_dict` are exact already.
_AS_SAVED = {
    "xd": np.float64,
    "x_final": np.float64,
    "time": np.float64,
    "period": np.float64,
    "target_reachable": bool,
    "time_to_converge": np.float64,
    "slowest_eigenvalue": np.float64,
}
#: Fields added since 0.2's first files: an older file lacks them (derived on loading).
_ADDED = frozenset({"time_extrapolated"})
#: The array fields of a :class:`MotionResult`, as its file names them.
_FIELDS = (*(k for k in _EXACT if k != "outcome_code"), "outcome", *_AS_SAVED)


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
        (:data:`fttools.theory.options.STIFF_MAX_STEPS`) integrated the motion
        again from its start (``steps`` then counts both).
    certified : numpy.ndarray of bool, shape (...)
        Where the motion was accepted as :attr:`Outcome.CORRECT` by the
        attraction certificate (``certify=True``; :mod:`fttools.model.certificate`):
        ``q_final`` is then the configuration it tends to, ``time`` and
        ``steps`` those at the certificate.
    time_to_converge : numpy.ndarray, shape (...)
        For :attr:`Outcome.CORRECT`: when ``‖x_d − x‖`` entered the ball of
        radius ``arrival_tol`` to stay in it (interpolated between accepted
        steps), in seconds (times scale as ``1/K_e``); NaN for the other outcomes.
        A motion found at rest at ``x_d`` before it entered the ball is followed
        on until it does (``follow``, the default). Where the motion was not
        followed — certified, ``follow=False``, or not inside the ball within the
        step budget — the time its linearised motion takes from the stop is
        added (``ln(‖e‖/arrival_tol)/|λ|``, with :attr:`slowest_eigenvalue`;
        :attr:`time_extrapolated`). A speed limit slows the motion only while
        ``‖x_d − x‖ > v_max/K_e``: it lengthens the first part of the move, not
        the final convergence.
    time_extrapolated : numpy.ndarray of bool, shape (...)
        Where :attr:`time_to_converge` is the linearised extrapolation beyond the
        stop, not a measured entry into the ball (measured error of the
        extrapolation seen from −3.4 % to +29 %).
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
    time_extrapolated: np.ndarray | None = None
    _paths: list | None = field(default=None, repr=False)

    def __post_init__(self):
        if self.time_extrapolated is None:
            # Results made before the flag: every time past the stop was extrapolated
            # then (a measured entry lies at or before the stop).
            with np.errstate(invalid="ignore"):
                late = (self.outcome == Outcome.CORRECT) & (self.time_to_converge > self.time)
            object.__setattr__(self, "time_extrapolated", np.asarray(late))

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
        """Final task error ``‖S(x_d − f(q_final))‖``: the arm's :meth:`task_distance`.

        For the position task ``‖x_d − x_final‖``; a pose's orientation error is wrapped
        (a configuration turned once more is the same) and scaled by the task's
        orientation scale.
        """
        return self.arm.task_distance(self.xd, self.q_final)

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
            **self.arm.summary_dict(),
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
            "law": self.law.to_dict(),
            "arm": self.arm.to_dict(),
            **{name: json_array(getattr(self, name)) for name in _EXACT if name != "outcome_code"},
            "outcome_code": self.outcome.tolist(),
            "paths": None
            if self._paths is None
            else [{"t": t.tolist(), "q": q.tolist()} for t, q in self._paths],
        }

    @classmethod
    def from_dict(cls, data: dict) -> MotionResult:
        """The result of :meth:`to_dict`, recorded paths included.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools import PlanarArm, paper
        >>> from fttools.theory.motion import simulate_motion
        >>> from fttools.theory.outcomes import MotionResult
        >>> motion = simulate_motion(PlanarArm(), [0.3, 0.6, -0.4], paper.XD, failed=2)
        >>> np.array_equal(MotionResult.from_dict(motion.to_dict()).q_final, motion.q_final)
        True
        """
        arm = arm_from_dict(data["arm"])
        shape = np.shape(data["outcome_code"])
        tails = {"xd": (arm.m,), "x_final": (arm.m,), "locked": (arm.n,)}
        tails.update(q0=(arm.n,), q_final=(arm.n,))
        fields = {}
        for name, dtype in {**_EXACT, **_AS_SAVED}.items():
            if name not in data and name in _ADDED:
                continue  # written before the field: derived in __post_init__
            a = array_from_json(data[name], dtype)
            # An empty batch is [] in JSON: its shape comes from the outcomes'.
            fields[name] = a.reshape(*shape, *tails.get(name, ())) if a.size == 0 else a
        paths = data.get("paths")
        if paths is not None:
            paths = [
                (array_from_json(p["t"]), array_from_json(p["q"], shape=(-1, arm.n))) for p in paths
            ]
        return cls(
            arm=arm,
            # "control": the name of dicts written before the law had one name everywhere.
            law=ControlLaw.from_dict(data["law"] if "law" in data else data["control"]),
            outcome=fields.pop("outcome_code"),
            _paths=paths,
            **fields,
        )

    # ----------------------------------------------------------------- files
    #: The kind of a motion's file (:meth:`save`).
    KIND = "fttools.motion"

    def save(self, path) -> Path:
        """Save to a compressed ``.npz`` file (atomically, :mod:`fttools.util.store`).

        Recorded paths are kept, concatenated, with their lengths.
        """
        path = Path(path)
        arrays = {name: getattr(self, name) for name in _FIELDS}
        if self._paths is not None:
            arrays["paths_length"] = np.array([len(t) for t, _ in self._paths], dtype=np.int64)
            arrays["paths_t"] = np.concatenate([t for t, _ in self._paths])
            arrays["paths_q"] = np.concatenate([q for _, q in self._paths]).reshape(-1, self.arm.n)
        meta = {"kind": self.KIND, "arm": self.arm.to_dict(), "law": self.law.to_dict()}
        store.save_arrays(path, store.content_key(arrays, meta), arrays, meta)
        return path

    @classmethod
    def load(cls, path) -> MotionResult:
        """Load a result saved by :meth:`save`; ``ValueError`` if the file is not one."""
        _, meta, arrays = store.read_arrays(Path(path))
        if meta.get("kind") != cls.KIND:
            raise ValueError(f"{path} is not a motion result")
        paths = None
        if "paths_length" in arrays:
            ends = np.cumsum(arrays["paths_length"])[:-1]
            paths = list(
                zip(
                    np.split(arrays["paths_t"], ends),
                    np.split(arrays["paths_q"], ends),
                    strict=True,
                )
            )
        return cls(
            arm=arm_from_dict(meta["arm"]),
            law=ControlLaw.from_dict(meta["law"]),
            _paths=paths,
            **{name: arrays[name] for name in _FIELDS if name in arrays or name not in _ADDED},
        )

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
