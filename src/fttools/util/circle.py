"""Angles on the circle.

Joint angles live on the circle: ``q`` and ``q + 2π`` are the same
configuration. Inside fttools angles are radians and paths keep them
continuous (unwrapped); they are wrapped to ``(-π, π]`` only where a person
reads them, and converted to degrees in one place, :func:`to_degrees`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["AngleSet", "to_degrees", "to_radians", "unique_on_torus", "wrap"]


def wrap(angle):
    """Wrap angles (radians) to the half-open interval ``(-π, π]``.

    Parameters
    ----------
    angle : array_like
        Angles in radians, any shape.

    Returns
    -------
    numpy.ndarray
        The same angles in ``(-π, π]``; ``π`` stays ``π`` and ``-π`` becomes ``π``.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.util.circle import wrap
    >>> wrap(np.array([3 * np.pi / 2, -np.pi, np.pi, 0.25]))
    array([-1.57079633,  3.14159265,  3.14159265,  0.25      ])
    """
    angle = np.asarray(angle, dtype=np.float64)
    out = np.pi - np.mod(np.pi - angle, 2.0 * np.pi)
    # np.mod can return 2π itself for arguments just below a multiple of 2π.
    return np.where(out <= -np.pi, np.pi, out)


def unique_on_torus(q, tol: float = 1e-9) -> np.ndarray:
    """Distinct configurations ``(k, n)``: rows closer than ``tol`` on the torus are merged.

    The first of each group is kept, in the input order.

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.util.circle import unique_on_torus
    >>> unique_on_torus(np.array([[0.1, np.pi], [0.1, -np.pi], [0.2, 0.0]])).shape
    (2, 2)
    """
    q = np.asarray(q, dtype=np.float64)
    keep: list[np.ndarray] = []
    for row in q.reshape(-1, q.shape[-1]) if q.size else []:
        if all(np.linalg.norm(wrap(row - k)) > tol for k in keep):
            keep.append(row)
    return np.array(keep).reshape(-1, q.shape[-1])


def to_degrees(angle, *, wrapped: bool = True):
    """Radians to degrees, wrapped to ``(-180, 180]`` unless ``wrapped=False``.

    Examples
    --------
    >>> from fttools.util.circle import to_degrees
    >>> import numpy as np
    >>> to_degrees(np.array([np.pi / 4, 2 * np.pi]))
    array([45.,  0.])
    """
    angle = np.asarray(angle, dtype=np.float64)
    return np.degrees(wrap(angle) if wrapped else angle)


def to_radians(angle_deg):
    """Degrees to radians (no wrapping).

    Examples
    --------
    >>> from fttools.util.circle import to_radians
    >>> float(to_radians(180.0))
    3.141592653589793
    """
    return np.radians(np.asarray(angle_deg, dtype=np.float64))


_TWO_PI = 2.0 * np.pi


def _merge(intervals: list[tuple[float, float]], tol: float) -> list[tuple[float, float]]:
    """Merge closed linear intervals within [-π, π] that overlap or touch (within tol)."""
    out: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1] + tol:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return [(lo, hi) for lo, hi in out]


class AngleSet:
    """A closed subset of the circle: a finite union of arcs.

    The set of joint angles a manifold attains, a sink range, or the
    reachable range of a locked joint is such a union. Arcs may wrap through
    ±π; an arc of length ``2π`` is the whole circle ("unconstrained").
    Internally the set is a sorted list of disjoint closed intervals of
    ``[-π, π]``; an arc through ±π is stored as two pieces that meet there.

    Build sets with :meth:`arc`, :meth:`full`, :meth:`empty` or
    :meth:`from_arcs`; combine them with ``|`` (union), ``&``
    (intersection) and ``~`` (complement, as a closed set).

    Examples
    --------
    >>> import numpy as np
    >>> from fttools.util.circle import AngleSet
    >>> a = AngleSet.arc(np.radians(150), np.radians(-150))   # 60° through 180°
    >>> a.contains(np.radians([180.0, 0.0, -160.0]))
    array([ True, False,  True])
    >>> round(float(np.degrees(a.measure)), 9)
    60.0
    >>> a.to_degrees()
    [(150.0, -150.0)]
    >>> (a | AngleSet.arc(np.radians(-160), np.radians(-90))).to_degrees()
    [(150.0, -90.0)]
    >>> AngleSet.full().to_degrees()
    [(-180.0, 180.0)]
    """

    __slots__ = ("_intervals",)

    #: Gaps or overlaps smaller than this (radians) are closed when merging.
    TOLERANCE = 1e-12

    def __init__(self, intervals=()):
        pieces = []
        for lo, hi in intervals:
            lo, hi = float(lo), float(hi)
            if not (-np.pi - 1e-12 <= lo <= hi <= np.pi + 1e-12):
                raise ValueError(f"interval ({lo}, {hi}) is not within [-pi, pi]")
            pieces.append((max(lo, -np.pi), min(hi, np.pi)))
        self._intervals = tuple(_merge(pieces, self.TOLERANCE))

    # ------------------------------------------------------------------ builders
    @classmethod
    def empty(cls) -> AngleSet:
        return cls(())

    @classmethod
    def full(cls) -> AngleSet:
        return cls([(-np.pi, np.pi)])

    @classmethod
    def arc(cls, start: float, end: float) -> AngleSet:
        """The arc from ``start`` counter-clockwise to ``end`` (radians, any values).

        ``start == end`` (mod 2π) gives a single point; use :meth:`full` for
        the whole circle.
        """
        lo = float(wrap(start))
        length = float(np.mod(float(end) - float(start), _TWO_PI))
        hi = lo + length
        if hi <= np.pi:
            return cls([(lo, hi)])
        return cls([(lo, np.pi), (-np.pi, hi - _TWO_PI)])

    @classmethod
    def from_arcs(cls, arcs) -> AngleSet:
        """Union of arcs given as ``(start, end)`` pairs (counter-clockwise)."""
        out = cls.empty()
        for start, end in arcs:
            out = out | cls.arc(start, end)
        return out

    # ------------------------------------------------------------------ queries
    @property
    def intervals(self) -> tuple[tuple[float, float], ...]:
        """The disjoint pieces within ``[-π, π]`` (an arc through ±π is two pieces)."""
        return self._intervals

    @property
    def is_empty(self) -> bool:
        return not self._intervals

    @property
    def is_full(self) -> bool:
        return self.measure >= _TWO_PI - 1e-9

    @property
    def measure(self) -> float:
        """Total angle covered (radians)."""
        return float(sum(hi - lo for lo, hi in self._intervals))

    def arcs(self) -> list[tuple[float, float]]:
        """The set as counter-clockwise arcs ``(start, end)`` in ``(-π, π]``.

        Pieces that meet at ±π are joined into one arc that wraps (``start > end``).
        The whole circle is ``[(-π, π)]``.
        """
        if self.is_full:
            return [(-np.pi, np.pi)]
        pieces = list(self._intervals)
        if (
            len(pieces) >= 2
            and pieces[0][0] <= -np.pi + self.TOLERANCE
            and pieces[-1][1] >= np.pi - self.TOLERANCE
        ):
            first, last = pieces.pop(0), pieces.pop()
            pieces.append((last[0], first[1]))
        return pieces

    def to_degrees(self) -> list[tuple[float, float]]:
        """:meth:`arcs` in degrees, starts in ``(-180, 180]`` where possible."""
        return [(float(np.degrees(lo)), float(np.degrees(hi))) for lo, hi in self.arcs()]

    def contains(self, angle, tol: float = 0.0, *, wrapped: bool = False):
        """Whether angles (radians, any value, any shape) lie in the set, within ``tol``.

        Distances are measured on the circle, so ``tol`` reaches across ±π too.
        ``wrapped=True`` says the angles are already in ``(-π, π]`` (:func:`wrap`),
        which saves the reduction when several sets test the same angles.
        """
        a = np.asarray(angle, dtype=np.float64)
        out = np.zeros(np.shape(a), dtype=bool)
        if not self._intervals:
            return out
        w = a if wrapped else wrap(a)
        for lo, hi in self._intervals:
            # The piece widened by tol (and a hair for round-off), then its images
            # one turn down and up where it reaches past ±π.
            start, stop = lo - tol, hi + tol + 1e-15
            out |= (w >= start) & (w <= stop)
            if start < -np.pi:
                out |= w >= start + 2.0 * np.pi
            if stop > np.pi:
                out |= w <= stop - 2.0 * np.pi
        return out

    def rotated(self, angle: float) -> AngleSet:
        """The set turned by ``angle`` (radians) counter-clockwise.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools.util.circle import AngleSet
        >>> AngleSet.arc(np.radians(150), np.radians(170)).rotated(np.radians(20)).to_degrees()
        [(170.0, -170.0)]
        """
        if self.is_full or self.is_empty:
            return self
        return AngleSet.from_arcs([(lo + angle, hi + angle) for lo, hi in self.arcs()])

    def to_dict(self) -> dict:
        """JSON-ready: the pieces of :attr:`intervals` in radians (exact)."""
        return {"intervals": [[lo, hi] for lo, hi in self._intervals]}

    @classmethod
    def from_dict(cls, data: dict) -> AngleSet:
        """The set of :meth:`to_dict`.

        Examples
        --------
        >>> import numpy as np
        >>> from fttools.util.circle import AngleSet
        >>> a = AngleSet.arc(np.radians(150), np.radians(-150))
        >>> AngleSet.from_dict(a.to_dict()).intervals == a.intervals
        True
        """
        # Pieces that passed the merge once pass it unchanged: the same floats come back.
        return cls(data["intervals"])

    # ------------------------------------------------------------------ algebra
    def __or__(self, other: AngleSet) -> AngleSet:
        return AngleSet(self._intervals + other._intervals)

    def __and__(self, other: AngleSet) -> AngleSet:
        out = []
        for a_lo, a_hi in self._intervals:
            for b_lo, b_hi in other._intervals:
                lo, hi = max(a_lo, b_lo), min(a_hi, b_hi)
                if lo <= hi:
                    out.append((lo, hi))
        return AngleSet(out)

    def __invert__(self) -> AngleSet:
        """The closure of the complement."""
        out, cursor = [], -np.pi
        for lo, hi in self._intervals:
            if lo > cursor:
                out.append((cursor, lo))
            cursor = max(cursor, hi)
        if cursor < np.pi:
            out.append((cursor, np.pi))
        return AngleSet(out)

    def __eq__(self, other) -> bool:
        if not isinstance(other, AngleSet) or len(self._intervals) != len(other._intervals):
            return False
        return all(
            abs(a - c) <= 1e-9 and abs(b - d) <= 1e-9
            for (a, b), (c, d) in zip(self._intervals, other._intervals, strict=True)
        )

    def __hash__(self):  # pragma: no cover - sets are compared by value, not hashed
        raise TypeError("AngleSet is not hashable")

    def __repr__(self) -> str:
        if self.is_empty:
            return "AngleSet.empty()"
        if self.is_full:
            return "AngleSet.full()"
        body = ", ".join(f"[{lo:.4g}°, {hi:.4g}°]" for lo, hi in self.to_degrees())
        return f"AngleSet({body})"
