"""The integration and stop settings of a failed-arm simulation, in one object (paper §II, §IV).

:class:`MotionOptions` holds what :func:`fttools.theory.motion.simulate_motion`
used to take as a dozen keywords — tolerances, the step budgets, the singular
rules, the certificate, what to do with an unreachable target, recording — and
checks them once, where it is made (as scipy's ``solve_ivp`` checks its options
at the boundary). The defaults that depend on the arm (``xtol``, hence
``arrival_tol``) are filled in by :meth:`MotionOptions.resolve`. Every engine of
:mod:`fttools.theory.engines` receives the resolved options.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fttools.model.field import SINGULAR_RCOND
from fttools.util.deprecation import renamed_keywords, warn_renamed
from fttools.util.validation import as_int, as_positive_scalar

__all__ = ["MotionOptions"]

#: Rows still moving after ``max_steps`` explicit steps are integrated again from their
#: start by an implicit method (:func:`fttools.engine.ode.continue_stiff`, LSODA with the
#: analytic Jacobian of the field, :func:`fttools.model.field.field_jacobian`) for at most
#: this many steps.
STIFF_MAX_STEPS = 20_000
#: The motions are integrated in the field with this singular rule, far inside the
#: stop test's (:data:`~fttools.model.field.SINGULAR_RCOND`): a field zeroed just where
#: the motion stops is discontinuous there, and a motion drawn to the threshold crawls
#: along it (its steps into the zeroed band are rejected, the accepted ones stay
#: outside). The reference integrates the field band-free and stops at the threshold by
#: event location (:mod:`fttools.reference`); here the band moves, by this factor, to
#: where no accepted step can reach it without stopping first (1e-8 at the default
#: threshold).
FIELD_RCOND_RATIO = 1e-4
#: The task-space tolerance of "at ``x_d``", relative to the arm's reach: the default
#: ``xtol`` (times the reach), hence the default arrival tolerance of the time to converge.
RELATIVE_XTOL = 1e-8

_UNREACHABLE_CHOICES = ("simulate", "stop")


def _check_flag(value, name):
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


@dataclass(frozen=True)
class MotionOptions:
    """How failed-arm motions are integrated and when they stop.

    Parameters
    ----------
    rtol, atol : float, optional
        Integration tolerances on the joint angles (defaults 1e-8, 1e-10).
    xtol : float, optional
        Task-space tolerance for "at ``x_d``"; default :data:`RELATIVE_XTOL`
        × reach, ``1e-8 × reach`` (filled in by :meth:`resolve`).
    rest_tol : float, optional
        Gain-free joint speed (rad per unit time at ``K_e = 1``) below which
        the arm is tested for rest (default 1e-6).
    max_steps : int, optional
        Explicit step budget per configuration (default 20 000).
    rcond : float, optional
        Threshold on ``σ_min/σ_max`` of ``J`` that stops a motion
        (default :data:`~fttools.model.field.SINGULAR_RCOND`).
    field_rcond : float, optional
        The singular rule of the field the motions are integrated in (default
        :data:`FIELD_RCOND_RATIO` × ``rcond``); at most
        ``rcond``. ``rcond`` itself zeroes the field just where
        the motion stops: some motions then crawl along the threshold and end
        :attr:`~fttools.theory.outcomes.Outcome.NOT_CONVERGED`.
    stiff_steps : int, optional
        Steps of the implicit method for a motion still moving after
        ``max_steps`` explicit ones (default :data:`STIFF_MAX_STEPS`; 0: none).
    certify : bool, optional
        Accept a motion as :attr:`~fttools.theory.outcomes.Outcome.CORRECT` as
        soon as it is provably inside the region of attraction of the rest point
        at ``x_d`` (:func:`fttools.model.certificate.attraction_certificate`,
        tried after an accepted step once ``‖x_d − x‖`` is below
        :data:`~fttools.model.certificate.CERTIFY_FROM` of the reach, and after a
        failed try again once the error has shrunk by
        :data:`~fttools.model.certificate.CERTIFY_RETRY`) instead of integrating
        the last digits: the outcomes are the same, fewer steps are taken,
        ``q_final`` is where the motion tends to and ``time`` is when it was
        certified (default False: the whole motion).
    arrival_tol : float, optional
        The radius of the ball around ``x_d`` for
        :attr:`~fttools.theory.outcomes.MotionResult.time_to_converge` (default ``xtol``).
    unreachable : {"simulate", "stop"}, optional
        What to do with a row whose ``x_d`` is out of the failed arm's reach:
        simulate it (default) or report
        :attr:`~fttools.theory.outcomes.Outcome.UNREACHABLE` at once.
    follow : bool, optional
        Without the certificate, follow a motion found at rest at ``x_d`` before it
        entered the ball of ``arrival_tol`` on until it does, to measure its
        :attr:`~fttools.theory.outcomes.MotionResult.time_to_converge` (default
        True; it integrates those motions again at tighter tolerances,
        :func:`fttools.theory.motion.simulate_motion`). False: the time is
        extrapolated past the rest stop along the slowest eigenvalue (its error
        seen from −3.4 % to +29 %;
        :attr:`~fttools.theory.outcomes.MotionResult.time_extrapolated`).
    record : bool, optional
        Keep every accepted step, for :meth:`~fttools.theory.outcomes.MotionResult.path`
        (the numpy engine only; no implicit continuation then).

    Raises
    ------
    ValueError, TypeError
        For a value out of its range, naming the option.

    Examples
    --------
    >>> from fttools.theory.options import MotionOptions
    >>> MotionOptions(certify=True).field_rcond  # FIELD_RCOND_RATIO × rcond
    1e-08
    >>> MotionOptions(field_rcond=1e-3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: field_rcond (0.001) must not exceed rcond (0.0001): ...
    """

    rtol: float = 1e-8
    atol: float = 1e-10
    xtol: float | None = None
    rest_tol: float = 1e-6
    max_steps: int = 20_000
    rcond: float = SINGULAR_RCOND
    field_rcond: float | None = None
    stiff_steps: int = STIFF_MAX_STEPS
    certify: bool = False
    arrival_tol: float | None = None
    unreachable: str = "simulate"
    follow: bool = True
    record: bool = False

    def __post_init__(self):
        put = object.__setattr__  # frozen: the checked values replace the given ones
        put(self, "rtol", as_positive_scalar(self.rtol, "rtol"))
        put(self, "atol", as_positive_scalar(self.atol, "atol"))
        if self.xtol is not None:
            put(self, "xtol", as_positive_scalar(self.xtol, "xtol"))
        put(self, "rest_tol", as_positive_scalar(self.rest_tol, "rest_tol"))
        put(self, "max_steps", as_int(self.max_steps, "max_steps", minimum=1))
        put(self, "stiff_steps", as_int(self.stiff_steps, "stiff_steps", minimum=0))
        put(self, "rcond", as_positive_scalar(self.rcond, "rcond"))
        field_rcond = self.field_rcond
        if field_rcond is None:
            field_rcond = FIELD_RCOND_RATIO * self.rcond
        field_rcond = as_positive_scalar(field_rcond, "field_rcond")
        if field_rcond > self.rcond:
            raise ValueError(
                f"field_rcond ({field_rcond:g}) must not exceed rcond"
                f" ({self.rcond:g}): the motions would be stopped by a field already zero"
            )
        put(self, "field_rcond", field_rcond)
        put(self, "certify", _check_flag(self.certify, "certify"))
        if self.arrival_tol is not None:
            put(self, "arrival_tol", as_positive_scalar(self.arrival_tol, "arrival_tol"))
        if self.unreachable not in _UNREACHABLE_CHOICES:
            raise ValueError(f"unreachable must be 'simulate' or 'stop', got {self.unreachable!r}")
        put(self, "follow", _check_flag(self.follow, "follow"))
        put(self, "record", _check_flag(self.record, "record"))

    @classmethod
    def merged(cls, options: MotionOptions | None, flat: dict) -> MotionOptions:
        """``options`` with the flat keywords of ``flat`` applied (the convenience form).

        A flat keyword may set only a field that ``options`` leaves at its default.

        Raises
        ------
        TypeError
            For a keyword that is no option, or ``options`` not a :class:`MotionOptions`.
        ValueError
            For an option given both in ``options`` and as a keyword.
        """
        names = {f.name: f.default for f in dataclasses.fields(cls)}
        unknown = sorted(set(flat) - set(names))
        if unknown:
            raise TypeError(
                f"unexpected keyword argument {unknown[0]!r}; the motion options are"
                f" {', '.join(names)}"
            )
        if options is None:
            return cls(**flat)
        if not isinstance(options, cls):
            raise TypeError(f"options must be a MotionOptions, got {type(options).__name__}")
        default = cls()
        twice = [k for k in flat if getattr(options, k) != getattr(default, k)]
        if twice:
            raise ValueError(
                f"{twice[0]} is given twice: in options ({getattr(options, twice[0])!r}) and as"
                f" the keyword {twice[0]}={flat[twice[0]]!r}"
            )
        return dataclasses.replace(options, **flat) if flat else options

    def resolve(self, reach: float) -> MotionOptions:
        """These options with the defaults that depend on the arm filled in.

        ``xtol`` becomes ``1e-8 × reach`` (:data:`RELATIVE_XTOL`) and ``arrival_tol``
        ``xtol``, where not given.
        """
        xtol = RELATIVE_XTOL * reach if self.xtol is None else self.xtol
        arrival_tol = xtol if self.arrival_tol is None else self.arrival_tol
        return dataclasses.replace(self, xtol=xtol, arrival_tol=arrival_tol)


# The name of 0.1 (rcond everywhere now), for one release (CHANGELOG.md).
MotionOptions.__init__ = renamed_keywords(singular_rcond="rcond")(MotionOptions.__init__)


def _singular_rcond(self) -> float:
    warn_renamed("MotionOptions.singular_rcond", "MotionOptions.rcond")
    return self.rcond


MotionOptions.singular_rcond = property(_singular_rcond, doc="Deprecated name of :attr:`rcond`.")
