"""Rest configurations of a failed arm by Newton from a covering: one degree of redundancy.

Theorem 1 with one locked joint ``i`` and ``W = I`` (or a diagonal ``W``): the
failed arm is at rest with ``x ≠ x_d`` exactly when only joint ``i`` is
commanded, ``G e = α eᵢ``. Multiplying by ``J`` gives ``e = α jᵢ`` (11): the error
lies along joint ``i``'s column; and ``eᵢ`` must lie in the row space of ``J``,
orthogonal to the null vector: ``nᵢ = 0`` (12, 16). Conversely ``e = α jᵢ`` with
``nᵢ = 0`` gives ``G e = α G J eᵢ = α eᵢ``. So the erroneous rest configurations
in the slice ``qᵢ = θ`` solve the square system

``F(q_free, α) = [e(q) − α jᵢ(q); nᵢ(q)] = 0``  (``m + 1`` equations, ``m + 1`` unknowns),

whose solutions are isolated for a generic ``θ``; the correct ones (``x = x_d``)
solve ``e(q) = 0`` in the ``m`` free joints. Both are found by Newton from a
regular grid of starts over the free joints (a covering of the slice's torus;
:data:`REST_GRID` angles a joint) with the analytic Jacobians (``∂e/∂q = −J``,
``∂jᵢ/∂q`` from :meth:`~fttools.model.arm.PlanarArm.jacob_derivative`,
``∂nᵢ/∂q`` by cofactors, :func:`~fttools.model.minors.signed_minor_derivative`).

The conditions hold for the scaled task of the pose arm as they are: ``S e = α S jᵢ``
is ``e = α jᵢ``, and ``S J`` has the null vector of ``J``. So the rest points do not
depend on the orientation scale; their stability does.

For the planar 3R arm :func:`fttools.theory.stationary.rest_configurations` has the
same points in closed form, and this module is checked against it.
"""

from __future__ import annotations

import numpy as np

from fttools.model.arm import ONE_REDUNDANCY, PLANAR_CHAIN, SPATIAL_CHAIN, PlanarArm
from fttools.model.field import SINGULAR_RCOND
from fttools.model.inverse import gram_inverse
from fttools.model.minors import signed_minor, signed_minor_derivative
from fttools.model.so3 import NEAR_PI, SMALL_ANGLE, so3_exp
from fttools.util.circle import unique_on_torus, wrap
from fttools.util.validation import as_choice

__all__ = [
    "correct_in_slice",
    "erroneous_from",
    "erroneous_in_slice",
    "slice_starts",
]

#: Starts per free joint: a grid 30° apart (12² = 144 starts for the 3R arm, 12³ = 1 728
#: for the 4R pose arm). Newton's basins of the isolated solutions are the scale of the
#: slice's features; the tests check that a finer grid finds no new point.
REST_GRID = 12
#: Starts of a spatial arm's slice (:func:`slice_starts`) and their generator's seed.
SLICE_SAMPLES = 2000
SLICE_SEED = 0
#: Newton steps, each clipped to :data:`_MAX_MOVE` a joint: a start half a grid cell from
#: a basin takes a handful, the rest is margin for starts that wander first.
_NEWTON_STEPS = 50
_MAX_MOVE = 0.5
#: A Newton step this small (radians) is round-off: the row has converged.
_STEP_DONE = 1e-15
#: Below this size a step that is not at most half the one before has hit round-off (the
#: steps of a converging row fall quadratically, 1e-6 → 1e-12 → the floor, where they
#: hover at 1e-15 to 1e-13 and no longer fall): the row has converged too. Without this
#: rule such rows ran to the step limit, most of a continuation's work. Low enough that
#: a row converging only linearly (near a double root, a fold of a stationary manifold)
#: is not stopped before its error is far below the 1e-10 rad the tests hold it to.
_ROUND_OFF_BAND = 1e-12
#: A solution: ``‖e − α jᵢ‖ ≤ tol · reach`` and ``|nᵢ| ≤ tol · reach^m`` (the scale of the
#: minors), round-off of the products involved.
_TOL = 1e-11
#: The ways of :func:`erroneous_from`'s Newton.
NEWTON_ENGINES = ("auto", "compiled", "numpy")
#: ``‖e‖`` below this (relative to the reach) is the target reached: a correct solution,
#: not an erroneous one.
AT_TARGET = 1e-9


def slice_starts(
    arm: PlanarArm, i: int, theta: float, grid: int = REST_GRID, *, samples: int = SLICE_SAMPLES
) -> np.ndarray:
    """The covering of the slice ``qᵢ = theta``: Newton's starts, ``(k, n)``.

    A planar chain's is the regular grid of ``grid`` angles a free joint
    (``grid**m`` starts). A spatial arm's six free joints would make that grid
    ``grid**6`` starts (three million at 12), so its covering is ``samples`` starts
    uniform on the slice's torus from a fixed generator (:data:`SLICE_SEED`): a rest
    point is found when one start falls in its Newton basin, and the tests check that
    more starts find no new point.
    """
    if PLANAR_CHAIN in arm.capabilities:
        axis = np.linspace(-np.pi, np.pi, grid, endpoint=False) + np.pi / grid
        mesh = np.meshgrid(*[axis] * (arm.n - 1), indexing="ij")
        free = np.stack(mesh, -1).reshape(-1, arm.n - 1)
    else:
        rng = np.random.default_rng(SLICE_SEED)
        free = rng.uniform(-np.pi, np.pi, size=(samples, arm.n - 1))
    return _configurations(arm, i, theta, free)


def _newton(system, z, steps):
    """Newton on a square batched system ``system(z, rows) -> (F, A)``, the step ``A⁻¹F``, clipped.

    ``rows`` are the indices of ``z``'s rows in the batch (the system may hold per-row
    data, e.g. lock angles). A row stops once its step falls to round-off
    (:data:`_STEP_DONE`, or within :data:`_ROUND_OFF_BAND` a step no smaller than half
    the one before) or it is no longer finite: later steps would only add noise.
    """
    z = np.array(z, dtype=np.float64)
    live = np.arange(len(z))
    previous = np.full(len(z), np.inf)
    for _ in range(steps):
        if not len(live):
            break
        F, A = system(z[live], live)
        with np.errstate(invalid="ignore", over="ignore"):
            ok = np.abs(np.linalg.det(A)) > 1e-300
        step = np.zeros((len(live), z.shape[1]))
        if np.any(ok):
            step[ok] = np.linalg.solve(A[ok], F[ok][..., None])[..., 0]
        step = np.clip(step, -_MAX_MOVE, _MAX_MOVE)
        z[live] += step
        size = np.max(np.abs(step), axis=-1)
        with np.errstate(invalid="ignore"):
            floor = (size < _ROUND_OFF_BAND) & (size > 0.5 * previous[live])
            moving = (size > _STEP_DONE) & ~floor & np.all(np.isfinite(z[live]), axis=-1) & ok
        previous[live] = size
        live = live[moving]
    return z


def _keep(arm, q, singular):
    """Rest points off the singular configurations of ``J`` (unless ``singular``), deduplicated."""
    if len(q) and not singular:
        q = q[gram_inverse(arm.jacob(q), None)[1] >= SINGULAR_RCOND]
    q = wrap(q)
    if not len(q):
        return q.reshape(0, arm.n)
    _, first = np.unique(np.round(q, 7), axis=0, return_index=True)
    return unique_on_torus(q[np.sort(first)], tol=1e-7)


def _erroneous_system(arm: PlanarArm, xd: np.ndarray, i: int, theta):
    """``(z, rows) ↦ (−F, ∂F/∂z)`` of the module's system, ``z = (q_free, α)``, ``qᵢ = θ[rows]``.

    ``theta``: one lock angle, or one per row of the batch.
    """
    free = [k for k in range(arm.n) if k != i]
    m = arm.m
    theta = np.asarray(theta, dtype=np.float64)

    def system(z, rows):
        q = _configurations(arm, i, theta if theta.ndim == 0 else theta[rows], z[:, :m])
        alpha = z[:, m]
        J = arm.jacob(q)
        H = arm.jacob_derivative(q)
        e = arm.task_error(xd, q)
        ji = J[..., :, i]
        # The null vector's component i and its gradient from J and H alone: the
        # arm's null_vector_derivative would build every component and H again.
        F = np.concatenate([e - alpha[:, None] * ji, signed_minor(J, i)[:, None]], -1)
        A = np.zeros((len(z), m + 1, m + 1))
        D = arm.error_derivative(e, J)  # −J, but for a spatial pose's orientation rows
        A[:, :m, :m] = (D - alpha[:, None, None] * H[:, :, i, :])[:, :, free]
        A[:, :m, m] = -ji
        A[:, m, :m] = signed_minor_derivative(J, H, i)[:, free]
        return -F, A

    return system


def _configurations(arm, i, theta, free_angles):
    q = np.empty((len(free_angles), arm.n))
    q[:, i] = theta
    q[:, [k for k in range(arm.n) if k != i]] = free_angles
    return q


def erroneous_from(
    arm: PlanarArm,
    xd: np.ndarray,
    i: int,
    theta,
    q,
    *,
    steps: int = _NEWTON_STEPS,
    engine: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Newton on the module's system in the slice ``qᵢ = theta`` from configurations ``q``.

    The continuation step of a scan of lock angles: ``q`` (``(k, n)``, e.g. the rest
    points of a nearby angle) start the iteration; ``α`` starts at its least-squares
    value; ``theta`` is one angle or one per row. Returns the configurations ``(k, n)``
    (joint ``i`` at its angle) and a mask of the rows that converged to an erroneous rest
    configuration (not at ``x_d``).

    ``engine``: ``"numpy"`` the batched iteration here (the reference), ``"compiled"``
    the same iteration row by row in :func:`fttools.engine.rest_newton.erroneous_newton`
    (a planar chain of up to :data:`~fttools.engine.chain.MAX_JOINTS` joints) or
    :func:`fttools.engine.spatial_newton.spatial_erroneous_newton` (a spatial chain),
    ``"auto"`` (default) the compiled one where it applies. They differ by round-off.
    """
    engine = as_choice(engine, "engine", NEWTON_ENGINES)
    q = np.asarray(q, dtype=np.float64).reshape(-1, arm.n)
    free = [k for k in range(arm.n) if k != i]
    m = arm.m
    q0 = q.copy()
    q0[:, i] = theta
    ji = arm.jacob(q0)[..., :, i]
    alpha0 = np.sum(arm.task_error(xd, q0) * ji, -1) / np.maximum(np.sum(ji * ji, -1), 1e-300)
    system = _erroneous_system(arm, xd, i, theta)
    z = np.concatenate([q0[:, free], alpha0[:, None]], -1)
    if engine != "numpy":
        # Imported here: numba compiles the kernels on first use, not on import of fttools.
        from fttools.engine.chain import MAX_JOINTS
        from fttools.engine.rest_newton import erroneous_newton

        if arm.n > MAX_JOINTS or not {PLANAR_CHAIN, SPATIAL_CHAIN} & arm.capabilities:
            if engine == "compiled":
                raise ValueError(
                    f"the compiled Newton runs planar and spatial chains of at most "
                    f"{MAX_JOINTS} joints"
                )
            engine = "numpy"
    if engine != "numpy" and SPATIAL_CHAIN in arm.capabilities:
        from fttools.engine.spatial_newton import spatial_erroneous_newton

        angles = np.ascontiguousarray(np.broadcast_to(np.asarray(theta, np.float64), len(z)))
        xd = np.asarray(xd, dtype=np.float64)
        Rd = so3_exp(xd[3:]) if m == 6 else np.eye(3)
        z = spatial_erroneous_newton(
            arm.placements, arm.axes, m, i, angles, np.ascontiguousarray(xd[:3]), Rd, z, steps,
            _MAX_MOVE, _STEP_DONE, _ROUND_OFF_BAND, SMALL_ANGLE, NEAR_PI,
        )  # fmt: skip
    elif engine != "numpy":
        angles = np.ascontiguousarray(np.broadcast_to(np.asarray(theta, np.float64), len(z)))
        z = erroneous_newton(arm.links.astype(np.float64), m, i, angles,
                             np.asarray(xd, dtype=np.float64), z, steps, _MAX_MOVE,
                             _STEP_DONE, _ROUND_OFF_BAND)  # fmt: skip
    else:
        z = _newton(system, z, steps)
    F, _ = system(z, np.arange(len(z)))
    finite = np.all(np.isfinite(z), axis=-1)
    with np.errstate(invalid="ignore"):
        solved = np.linalg.norm(F[:, :m], axis=-1) <= _TOL * arm.reach
        solved &= np.abs(F[:, m]) <= _TOL * arm.reach**m
    out = _configurations(arm, i, np.asarray(theta), np.where(finite[:, None], z[:, :m], 0.0))
    solved &= finite & (arm.task_distance(xd, out) > AT_TARGET * arm.reach)
    return out, solved


def erroneous_in_slice(
    arm: PlanarArm, xd: np.ndarray, i: int, theta: float, *, grid: int = REST_GRID, singular=False
) -> np.ndarray:
    """The erroneous rest configurations with joint ``i`` (from 0) locked at ``theta``, ``(k, n)``.

    ``xd`` is a checked target ``(m,)``. See the module notes for the system and
    the covering; configurations where ``J`` is singular or nearly so
    (``σ_min/σ_max < SINGULAR_RCOND``) are left out unless ``singular``.
    """
    arm.require(ONE_REDUNDANCY, "the rest configurations")
    q, solved = erroneous_from(arm, xd, i, theta, slice_starts(arm, i, theta, grid))
    return _keep(arm, q[solved], singular)


def correct_in_slice(
    arm: PlanarArm, xd: np.ndarray, i: int, theta: float, *, grid: int = REST_GRID, singular=False
) -> np.ndarray:
    """The post-failure solutions (``f(q) = x_d``) with joint ``i`` locked at ``theta``, ``(k, n)``.

    Newton on the square system ``e(q) = 0`` in the ``m`` free joints from the grid.
    """
    arm.require(ONE_REDUNDANCY, "the rest configurations")
    free = [k for k in range(arm.n) if k != i]

    def system(z, rows):
        q = _configurations(arm, i, theta, z)
        return arm.task_error(xd, q), arm.jacob(q)[:, :, free]

    q0 = slice_starts(arm, i, theta, grid)
    z = _newton(system, q0[:, free], _NEWTON_STEPS)
    q = _configurations(arm, i, theta, z)[np.all(np.isfinite(z), axis=-1)]
    q = q[arm.task_distance(xd, q) <= 1e-13 * arm.reach]
    return _keep(arm, q, singular)
