"""Exceptions raised by fttools.

Every error a user can cause is a subclass of :class:`ValueError`, so that
``except ValueError`` catches them all; the subclasses name what went wrong
and the CLI turns any of them into one line on stderr and exit status 2.
"""

from __future__ import annotations

__all__ = [
    "JointNumberError",
    "MemoryLimitError",
    "MissingMainGuardError",
    "ResultFileNotFoundError",
    "SingularConfigurationError",
    "UnreachableTargetError",
    "UnsupportedArmError",
]


class JointNumberError(ValueError):
    """A joint number outside ``1..n`` (joints are numbered from 1, as in the paper)."""


class SingularConfigurationError(ValueError):
    """The Jacobian (or the weighted Gram matrix ``J W⁻¹ Jᵀ``) is rank deficient.

    Raised instead of returning ``inf`` or ``NaN`` from a generalized inverse.
    """


class UnreachableTargetError(ValueError):
    """A task position the arm cannot reach."""


class UnsupportedArmError(ValueError):
    """An analysis asked of an arm it is not implemented for (``PlanarArm.require``).

    The message names the analysis, what it needs and what the arm is, so that
    every such refusal reads the same wherever it comes from.
    """


class MemoryLimitError(ValueError):
    """A computation would need more memory than this machine can give it (checked first).

    Attributes
    ----------
    parameters : dict
        The arguments that ask for the memory, by name (``{"grid": 100000}``), so
        that a caller can name them its own way (the CLI as ``--grid 100000``).
    detail : str
        The estimate and the advice, without the parameters.
    """

    def __init__(self, parameters: dict, detail: str):
        self.parameters = dict(parameters)
        self.detail = detail
        named = " and ".join(f"{k}={v!r}" for k, v in self.parameters.items())
        super().__init__(f"{named}: {detail}")


class MissingMainGuardError(ValueError):
    """A script starts worker processes from its top level, outside ``if __name__ == "__main__":``.

    Spawned worker processes import the main script; unguarded, each would start
    the computation again (which Python refuses, killing the workers).
    """


class ResultFileNotFoundError(FileNotFoundError, ValueError):
    """A result file asked for does not exist (``SweepResult.load("missing.npz")``).

    A :class:`FileNotFoundError`, as Python's own for a missing file (so an
    :class:`OSError`, with ``errno.ENOENT``), and a :class:`ValueError`, as
    fttools' refusal of a file that is no result file: code that catches either
    catches it.
    """
