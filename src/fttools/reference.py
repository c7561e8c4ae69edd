"""A plain, slow implementation of the §V procedure, to check the fast engine against.

Everything here is done one trajectory and one failure at a time with
:func:`scipy.integrate.solve_ivp` and scalar range tests — the procedure as
the paper's pseudocode states it, with no batching and no shortcuts. It
shares with :mod:`fttools.workspace` only what defines the problem: the
configurations on the self-motion manifolds, ``x_d``'s boxes and sink ranges
(:class:`~fttools.workspace.TargetAnalysis`), and the definitions of the
measures (:mod:`fttools.measures`). The benchmark
(``benchmarks/sweep_benchmark.py``) and the tests compare the two.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .arm import PlanarArm
from .field import SINGULAR_RCOND
from .inverse import singular_value_ratio
from .measures import configuration_fractions, measures_from_fractions, trajectory_weights
from .selfmotion import self_motion_samples
from .validation import as_float_array, joint_indices
from .workspace import RANGE_TOL, SweepSettings, TargetAnalysis

__all__ = ["reference_evaluate", "reference_reaches"]


def _generalized_inverse(arm, q, W_inv):
    J = arm.jacob(q)
    if W_inv is None:
        return np.linalg.pinv(J)
    return W_inv @ J.T @ np.linalg.inv(J @ W_inv @ J.T)


def _nominal_trajectory(arm, q0, xd, s, W_inv, rtol, atol):
    """Configurations at ``s`` along the healthy path, or ``None`` if it meets a singularity."""
    d = xd - arm.fkine(q0)

    def singular(_s, q):
        return singular_value_ratio(arm.jacob(q)) - SINGULAR_RCOND

    singular.terminal = True
    if singular(0.0, q0) < 0:
        return None
    sol = solve_ivp(
        lambda _s, q: _generalized_inverse(arm, q, W_inv) @ d,
        (0.0, 1.0),
        q0,
        t_eval=s,
        events=singular,
        rtol=rtol,
        atol=atol,
    )
    if sol.status != 0 or sol.y.shape[1] != s.size:
        return None
    return sol.y.T


def _reaches_target(arm, q, xd, joint_index, law, W_inv, t_end=1e6, method="LSODA"):
    """Whether the arm with one joint locked at ``q`` comes to rest at ``x_d``.

    Integrates until the arm is within ``1e-8 × reach`` of ``x_d``, comes to
    rest (joint speed below 1e-12) or meets a singularity. At rest it counts as
    at ``x_d`` within ``1e-4 × reach``: next to a degenerate sink at ``x_d``
    the error decays only algebraically (as ``1/t``), and such an arm creeps
    to ``x_d`` with a speed that falls below any threshold first; an
    erroneous sink lies a finite distance away.
    """
    xtol = 1e-8 * arm.reach
    free = np.ones(arm.n)
    free[joint_index] = 0.0

    def rhs(_t, qq):
        return free * (_generalized_inverse(arm, qq, W_inv) @ law.task_velocity(arm.fkine(qq), xd))

    def arrived(_t, qq):
        return np.linalg.norm(xd - arm.fkine(qq)) - xtol

    def at_rest(_t, qq):
        return np.linalg.norm(rhs(_t, qq)) - 1e-12

    def singular(_t, qq):
        return singular_value_ratio(arm.jacob(qq)) - SINGULAR_RCOND

    for event in (arrived, at_rest, singular):
        event.terminal = True
    sol = solve_ivp(
        rhs,
        (0.0, t_end),
        q,
        method=method,
        events=(arrived, at_rest, singular),
        rtol=1e-9,
        atol=1e-11,
    )
    if sol.t_events[2].size:
        return False
    return bool(np.linalg.norm(xd - arm.fkine(sol.y[:, -1])) <= 1e-4 * arm.reach)


def reference_reaches(arm: PlanarArm, q, xd, joint: int, *, law=None) -> bool:
    """Whether the arm with ``joint`` (from 1) locked at ``q`` comes to rest at ``x_d``.

    One LSODA integration (:func:`scipy.integrate.solve_ivp`, ``rtol=1e-9``)
    until the arm reaches ``x_d``, comes to rest or meets a singularity of
    ``J`` (then ``False``): an integrator independent of
    :func:`~fttools.motion.simulate_motion`, to confirm single outcomes.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> reference_reaches(PlanarArm(), np.radians([0.0, 90.0, 45.0]), paper.XD, 3)
    True
    """
    from .law import as_control_law

    (index,) = joint_indices(joint, arm.n)
    q = as_float_array(q, "q")
    if q.shape != (arm.n,):
        raise ValueError(f"q must be one configuration of shape ({arm.n},), got {q.shape}")
    xd = arm.check_reachable(xd, "x_d")
    law = as_control_law(law)
    return _reaches_target(arm, q, xd, index, law, law.weight_inverse(arm.n))


def reference_evaluate(
    arm: PlanarArm,
    xd,
    x,
    target: TargetAnalysis,
    settings: SweepSettings,
    *,
    rtol: float = 1e-9,
    atol: float = 1e-11,
) -> dict[str, np.ndarray]:
    """The §V procedure for some initial positions, one trajectory and one failure at a time.

    Same parameters and returns as :func:`fttools.workspace.evaluate_samples`
    (the counts of brute-force checks included).
    """
    xd = np.asarray(xd, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64).reshape(-1, 2)
    n = arm.n
    law = settings.law
    W_inv = law.weight_inverse(n)
    s = np.linspace(0.0, 1.0, settings.points)
    owners, r_fracs, r_fulls, c_fracs, c_fulls = [], [], [], [], []
    configurations = np.zeros(len(x), dtype=np.int64)
    valid = np.zeros(len(x), dtype=np.int64)
    brute = np.zeros((len(x), n), dtype=np.int64)
    brute_failed = np.zeros((len(x), n), dtype=np.int64)
    for k, xi in enumerate(x):
        for manifold in self_motion_samples(arm, xi, settings.configs):
            for q0 in manifold:
                configurations[k] += 1
                path = _nominal_trajectory(arm, q0, xd, s, W_inv, rtol, atol)
                if path is None:
                    continue
                valid[k] += 1
                reach = np.zeros((s.size, n), dtype=bool)
                converge = np.zeros((s.size, n), dtype=bool)
                for p, q in enumerate(path):
                    inside_box = target.boxes.contains(q, RANGE_TOL).item()
                    for i in range(n):
                        if settings.reachability == "box":
                            reach[p, i] = inside_box
                        else:
                            reach[p, i] = bool(target.reachable[i].contains(q[i], RANGE_TOL))
                        if not reach[p, i]:
                            continue
                        if target.sink_ranges[i].contains(q[i], RANGE_TOL):
                            brute[k, i] += 1
                            converge[p, i] = _reaches_target(arm, q, xd, i, law, W_inv)
                            brute_failed[k, i] += not converge[p, i]
                        else:
                            converge[p, i] = True
                reach_cases = np.concatenate([reach.all(-1, keepdims=True), reach], -1)
                conv_cases = np.concatenate([converge.all(-1, keepdims=True), converge], -1)
                w = trajectory_weights(path, settings.length)
                rf, rfull = configuration_fractions(reach_cases, w)
                cf, cfull = configuration_fractions(conv_cases, w)
                owners.append(k)
                r_fracs.append(rf)
                r_fulls.append(rfull)
                c_fracs.append(cf)
                c_fulls.append(cfull)
    empty = np.zeros((0, n + 1))
    out = measures_from_fractions(
        np.array(owners, dtype=np.int64),
        len(x),
        np.array(r_fracs) if r_fracs else empty,
        np.array(r_fulls) if r_fulls else empty.astype(bool),
        np.array(c_fracs) if c_fracs else empty,
        np.array(c_fulls) if c_fulls else empty.astype(bool),
        convergence_base=settings.convergence_base,
        empty_value=settings.empty_value,
    )
    out["configurations"] = configurations
    out["valid"] = valid
    out["brute_force"] = brute
    out["brute_force_failed"] = brute_failed
    return out
