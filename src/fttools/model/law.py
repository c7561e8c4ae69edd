"""The point-to-point control law of the paper (eqs. 5–6 and 10).

The controller commands straight-line motion of the end effector towards
``x_d`` (eq. 6), ``ẋ_c = K_e (x_d − x_a)``, optionally capped at a maximum
speed, and maps it to joint rates with a generalized inverse (eq. 5) — the
pseudoinverse, or the ``W``-weighted inverse of Theorem 1. A
:class:`ControlLaw` holds these three choices; it is a value: two laws with the
same gain, cap and weight are equal and hash alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fttools.util.validation import as_float_array, as_positive_scalar, validate_weight

__all__ = ["ControlLaw", "as_control_law"]

#: The range of the gain ``K_e`` (1/s) and of the speed cap (length units/s). Both only
#: rescale time (eq. 6: paths and outcomes do not depend on them), but the integrator
#: works with rates of about ``K_e · reach / σ_min`` and times of about ``1 / K_e`` and
#: squares them in its error norms. Inside ``[1e-100, 1e100]`` these stay a factor
#: 1e100 inside float64's range (about 1e±308) for any arm whose link lengths and
#: conditioning are within 1e±50; ``K_e = 1e300`` overflows to infinite rates and
#: NaN configurations.
RATE_LIMITS = (1e-100, 1e100)


def _rate(value, name: str) -> float:
    """A positive rate inside :data:`RATE_LIMITS`, else a ``ValueError`` that says why."""
    rate = as_positive_scalar(value, name)
    low, high = RATE_LIMITS
    if not low <= rate <= high:
        raise ValueError(
            f"{name} must be between {low:g} and {high:g}, got {value!r}: it only rescales "
            "time, and beyond these bounds the integration overflows"
        )
    return rate


@dataclass(frozen=True, eq=False)
class ControlLaw:
    """The point-to-point control law of eqs. (5)–(6) and (10).

    Parameters
    ----------
    gain : float, optional
        The position error gain ``K_e > 0`` in 1/s (default 1), at most
        :data:`RATE_LIMITS`.
    max_speed : float or None, optional
        If given, the commanded end-effector speed is capped at this value
        (length units/s, inside :data:`RATE_LIMITS`):
        ``ẋ_c = K_e e`` while ``K_e‖e‖ ≤ v_max``, else ``v_max e/‖e‖`` (the
        paper adjusts ``K_e`` "to limit the commanded end-effector velocity").
    weight : array_like or None, optional
        Symmetric positive definite ``W`` of Theorem 1 (or its diagonal);
        ``None`` is the pseudoinverse (``W = I``).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import ControlLaw
    >>> law = ControlLaw(gain=2.0, max_speed=1.0)
    >>> law.task_velocity(np.array([0.0, 0.0]), np.array([3.0, 4.0]))
    array([0.6, 0.8])
    >>> ControlLaw(gain=2.0).task_velocity(np.array([0.0, 0.0]), np.array([3.0, 4.0]))
    array([6., 8.])
    >>> ControlLaw(gain=2.0, weight=[1.0, 2.0, 2.0])  # a diagonal W shown as its diagonal
    ControlLaw(gain=2.0, max_speed=None, weight=[1.0, 2.0, 2.0])
    """

    gain: float = 1.0
    max_speed: float | None = None
    weight: np.ndarray | None = None
    # Value equality: two laws are equal when their gain, cap and weight are equal
    # (gain, cap and weight entries), so settings that hold one compare by value.

    def __post_init__(self):
        object.__setattr__(self, "gain", _rate(self.gain, "gain K_e"))
        if self.max_speed is not None:
            object.__setattr__(self, "max_speed", _rate(self.max_speed, "max_speed"))
        if self.weight is not None:
            w = as_float_array(self.weight, "W")
            if w.ndim not in (1, 2):
                raise ValueError(
                    "W must be an (n, n) symmetric positive definite matrix or the vector of "
                    f"its n diagonal entries, got shape {w.shape}"
                )
            object.__setattr__(self, "weight", validate_weight(w, w.shape[0]))

    def weight_inverse(self, n: int) -> np.ndarray | None:
        """``W⁻¹`` for an ``n``-joint arm, or None for the pseudoinverse."""
        if self.weight is None:
            return None
        if self.weight.shape != (n, n):
            raise ValueError(f"W must be {n} x {n} for a {n}-joint arm, got {self.weight.shape}")
        return np.linalg.inv(self.weight)

    def speed_factor(self, distance) -> np.ndarray:
        """The positive scalar ``σ`` with ``ẋ_c = σ (x_d − x)``, given ``‖x_d − x‖``."""
        distance = np.asarray(distance, dtype=np.float64)
        if self.max_speed is None:
            return np.full(distance.shape, self.gain)
        with np.errstate(divide="ignore"):
            return np.minimum(self.gain, self.max_speed / distance)

    def task_velocity(self, x, xd) -> np.ndarray:
        """Commanded end-effector velocity ``ẋ_c`` (eq. 6), shape ``(..., m)``."""
        x = as_float_array(x, "x")
        xd = as_float_array(xd, "x_d")
        if x.ndim == 0 or xd.ndim == 0 or x.shape[-1] != xd.shape[-1]:
            raise ValueError(
                f"x and x_d must be task positions of the same dimension, got shapes "
                f"{x.shape} and {xd.shape}"
            )
        error = xd - x
        sigma = self.speed_factor(np.linalg.norm(error, axis=-1))
        return sigma[..., None] * error

    def __repr__(self) -> str:
        # One line that evaluates to an equal law: a diagonal W as its diagonal (what the
        # constructor takes and what a weighted law usually is), any other W in full.
        text = f"ControlLaw(gain={self.gain!r}, max_speed={self.max_speed!r}"
        if self.weight is not None:
            diagonal = np.diag(self.weight)
            diagonal_only = np.array_equal(self.weight, np.diag(diagonal))
            text += f", weight={(diagonal if diagonal_only else self.weight).tolist()!r}"
        return text + ")"

    def __eq__(self, other) -> bool:
        if not isinstance(other, ControlLaw):
            return NotImplemented
        if (self.weight is None) != (other.weight is None):
            return False
        same_weight = self.weight is None or np.array_equal(self.weight, other.weight)
        return self.gain == other.gain and self.max_speed == other.max_speed and same_weight

    def __hash__(self) -> int:
        weight = None if self.weight is None else (self.weight.shape, self.weight.tobytes())
        return hash((self.gain, self.max_speed, weight))

    def to_dict(self) -> dict:
        """JSON-ready fields; ``ControlLaw.from_dict(law.to_dict()) == law``."""
        return {
            "gain": self.gain,
            "max_speed": self.max_speed,
            "weight": None if self.weight is None else self.weight.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> ControlLaw:
        """The law of :meth:`to_dict`."""
        return cls(gain=data["gain"], max_speed=data["max_speed"], weight=data["weight"])


def as_control_law(law: ControlLaw | None) -> ControlLaw:
    """``law``, or the default law for ``None``; ``TypeError`` for anything else.

    Examples
    --------
    >>> from fttools.model.law import ControlLaw, as_control_law
    >>> as_control_law(None) == ControlLaw()
    True
    """
    if law is None:
        return ControlLaw()
    if not isinstance(law, ControlLaw):
        raise TypeError(f"law must be a ControlLaw, got {type(law).__name__}")
    return law
