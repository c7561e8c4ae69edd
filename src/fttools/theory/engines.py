"""The failed-arm engines: one contract, a registry, and the choice by name (paper §II, §IV).

:func:`fttools.theory.motion.simulate_motion` hands the rows it simulates to an
engine from :data:`ENGINES`, chosen by :func:`choose_engine` (``engine="auto"``
or a name, validated once, as scipy's ``solve_ivp`` validates ``method``). Every
engine meets the contract below, item by item, except what its ``lacks`` names;
an engine asked for something it does not do refuses with a ``ValueError``
naming itself and the feature — there is no silent switch to another engine.

The engine contract
-------------------
A failed-arm engine integrates ``q̇ = σ(‖e‖) P G(q) e``, ``e = x_d − f(q)``, the
locked joints' rates zeroed by ``P`` (eqs. 3, 5–7), from each start
configuration until one of the stop rules holds. To be registered an engine:

1. Is a :class:`~fttools.theory.engine_base.MotionEngine` with a ``name`` (its
   key here) and ``lacks``, the items of this contract it does not meet.
2. Says what it refuses: ``refusal(arm, options)`` returns ``None`` or the feature
   it cannot do (an arm, ``record=True``); :func:`choose_engine` then raises
   ``ValueError`` naming the engine and the feature, before anything is computed.
3. Receives a :class:`~fttools.theory.engine_base.MotionProblem`: the arm, the
   control law, ``M ≥ 1`` rows of start configurations ``q0`` (M, n), targets
   ``xd`` (M, m) and locked masks (M, n) — only the rows to simulate (an
   unreachable target with ``unreachable="stop"`` never reaches an engine) — and
   resolved :class:`~fttools.theory.options.MotionOptions` (``xtol``,
   ``arrival_tol``, ``field_rcond`` are numbers). It integrates in the field with
   the singular rule ``field_rcond`` and tests in the one with ``rcond``;
   each row has its own step size and stops on its own.
4. Returns an :class:`~fttools.theory.engine_base.EngineRun` of ``M`` rows:
   ``q_final``, ``status``, ``time``, ``steps``, ``period``, ``certified``,
   ``stiff``, ``arrival``, ``error`` (and the paths with ``record=True``), whose
   ``status`` holds :class:`~fttools.theory.outcomes.Outcome` codes: ``CORRECT``,
   ``ERRONEOUS``, ``SINGULAR``, ``CYCLING`` or ``NOT_CONVERGED``
   (``UNREACHABLE`` is the dispatcher's, decided before simulating).
5. Stops a row, at the start and after every accepted step, at the first of:
   ``σ_min/σ_max`` of ``J`` below ``rcond`` → ``SINGULAR``;
   ``‖x_d − x‖ ≤ xtol`` → ``CORRECT``; the gain-free speed at most ``rest_tol``
   and Newton's method finding, within
   :data:`~fttools.theory.engine_base.REST_MAX_MOVE`, an attracting equilibrium
   (:func:`~fttools.theory.engine_base.rest_point`) → ``CORRECT`` if it lies
   within ``xtol`` of ``x_d``, else ``ERRONEOUS``, with the polished
   equilibrium as ``q_final``; the certificate (item 6) → ``CORRECT``; the
   recurrence test (item 7) → ``CYCLING``; ``max_steps`` accepted steps → the
   implicit continuation (item 8), then ``NOT_CONVERGED``. ``time`` and
   ``steps`` are those at the stop; a locked joint keeps its angle from ``q0``.
6. The certificate (``certify=True``): after an accepted step with
   ``‖x_d − x‖ ≤`` :data:`~fttools.model.certificate.CERTIFY_FROM` × reach, and
   after a failed try again once the error has shrunk by
   :data:`~fttools.model.certificate.CERTIFY_RETRY`, a row provably inside the
   region of attraction of the rest point at ``x_d``
   (:func:`fttools.model.certificate.attraction_certificate`: one locked joint)
   stops ``CORRECT`` with ``certified`` set and the point it tends to as ``q_final``.
7. The recurrence test (from :data:`~fttools.theory.engine_base.CYCLE_START_STEPS`
   accepted steps on): two consecutive returns of the path to a section plane
   within :data:`~fttools.theory.engine_base.CYCLE_TOL` rad, with periods equal to
   :data:`~fttools.theory.engine_base.CYCLE_PERIOD_RTOL`, each after an excursion of
   :data:`~fttools.theory.engine_base.CYCLE_MIN_SIZE` → ``CYCLING``, with
   ``period``; NaN for every other row. The test runs on the explicit
   method's accepted steps, from each row's start: the engines integrate by the
   same method, so they find the same cycles (the numpy engine's batched form is
   :class:`~fttools.theory.recurrence.RecurrenceTest`).
8. The implicit continuation: a row still moving after ``max_steps`` is
   integrated again from its start by LSODA with the field's analytic Jacobian
   (:func:`~fttools.theory.engine_base.continue_stiff_rows`) for ``stiff_steps``
   steps, under the stop rules of item 5 but the recurrence test (a row that
   cycles is found by item 7 within the explicit budget; ``stiff`` set,
   ``steps`` counting both); not with ``record=True`` or ``stiff_steps=0``.
9. Keeps the arrival: ``arrival`` is when ``‖x_d − x‖`` last entered the ball of
   radius ``arrival_tol`` (interpolated in ``log ‖e‖`` between accepted steps;
   NaN if outside at the stop), ``error`` the task error at the last accepted
   step. From these, for every engine alike, the dispatcher computes the
   slowest eigenvalue at the rest point
   (:func:`fttools.theory.convergence.slowest_eigenvalues`) and the time to
   converge (:func:`fttools.theory.convergence.converge_times`).

What the engines lack (their ``lacks``): ``"numpy"`` and ``"compiled"`` nothing — both
meet items 1–9; ``"chain"`` the certificate in its explicit integration (item 6: a row
runs on to ``xtol``, the same outcome; its implicit continuation certifies).

* ``"numpy"`` (:class:`~fttools.theory.numpy_engine.NumpyEngine`, any arm, the
  only one that records): the recurrence test batched
  (:class:`~fttools.theory.recurrence.RecurrenceTest`, the compiled kernel's algorithm).
* ``"compiled"`` (:class:`~fttools.theory.compiled_engine.CompiledEngine`, the
  planar 3R arm, not recording): its implicit continuation certifies by the
  numpy engine's certificate tries
  (:class:`~fttools.theory.engine_base.CertificateTries`).

* ``"chain"`` (:class:`~fttools.theory.compiled_engine.ChainEngine`, any planar arm
  of up to seven joints and either task, not recording): the chain kernel
  (:mod:`fttools.engine.chain_kernel`), checked against the numpy engine and the 3R kernel.

``"auto"`` takes, when not recording, the compiled engine for the planar 3R arm in a
position task and the chain engine for the other planar arms it runs; the numpy
engine otherwise.
"""

from __future__ import annotations

from fttools.model.arm import CLOSED_FORM_3R, PlanarArm
from fttools.theory.compiled_engine import ChainEngine, CompiledEngine
from fttools.theory.engine_base import MotionEngine
from fttools.theory.numpy_engine import NumpyEngine
from fttools.theory.options import MotionOptions

__all__ = ["choose_engine"]

#: The failed-arm engines by name.
ENGINES: dict[str, MotionEngine] = {
    "numpy": NumpyEngine(),
    "compiled": CompiledEngine(),
    "chain": ChainEngine(),
}


def choose_engine(engine: str, arm: PlanarArm, options: MotionOptions) -> MotionEngine:
    """The engine named ``engine`` (or ``"auto"``'s choice), checked against the problem.

    Raises
    ------
    ValueError
        For an unknown name (naming the choices), or an engine asked for something
        it does not do (naming the engine and the feature).

    Examples
    --------
    >>> from fttools import PlanarArm
    >>> from fttools.theory.engines import choose_engine
    >>> from fttools.theory.options import MotionOptions
    >>> choose_engine("auto", PlanarArm(), MotionOptions()).name
    'compiled'
    >>> choose_engine("auto", PlanarArm(), MotionOptions(record=True)).name
    'numpy'
    >>> choose_engine("compiled", PlanarArm(), MotionOptions(record=True))
    Traceback (most recent call last):
    ...
    ValueError: engine 'compiled' does not do record=True (recording the paths)
    """
    if engine == "auto":
        if options.record:
            engine = "numpy"
        elif CLOSED_FORM_3R in arm.capabilities:
            engine = "compiled"
        else:
            engine = "chain" if ENGINES["chain"].refusal(arm, options) is None else "numpy"
    if not isinstance(engine, str) or engine not in ENGINES:
        choices = ", ".join(repr(name) for name in ("auto", *ENGINES))
        raise ValueError(f"engine must be one of {choices}, got {engine!r}")
    chosen = ENGINES[engine]
    refused = chosen.refusal(arm, options)
    if refused is not None:
        raise ValueError(f"engine {engine!r} does not do {refused}")
    return chosen
