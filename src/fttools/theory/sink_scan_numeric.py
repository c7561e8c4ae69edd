"""Sink ranges of any arm with one degree of redundancy, by continuation in the lock angle (§IV-C).

The sink range of joint ``i`` is the closure of ``{θ : S(θ)}``, ``S(θ)`` saying
that some erroneous rest configuration of the slice ``qᵢ = θ`` is a sink (all
eigenvalues of ``J̄ᵢ``, eq. 17, with negative real part, by
:func:`~fttools.theory.sinks.is_sink`; configurations at ``x_d`` or singular by
:data:`~fttools.model.field.SINGULAR_RCOND` are no sinks), the rule of the 3R
scan :func:`~fttools.theory.sink_scan.scan_sink_range`. Without the closed form the
rest configurations of a slice come from Newton (:mod:`fttools.theory.rest_numeric`):

1. **Coverings.** At :data:`COVERINGS` lock angles evenly spaced over the circle,
   every rest configuration of the slice, by Newton from the covering of the slice
   (:func:`~fttools.theory.rest_numeric.erroneous_in_slice`).
2. **Continuation.** Each covering's points are continued forward and backward in
   ``θ`` over the scan grid (:data:`DEFAULT_SAMPLES` angles), Newton started from
   the neighbouring angle's points, until the next covering; a point that ceases
   (a fold of its stationary manifold, where two rest points meet and vanish) drops
   out. A sample's rest points are the union of what reaches it from both sides, so
   every point alive at a covering angle is followed for as long as it lives; a pair
   born and gone between two coverings (``2π / COVERINGS``, 15°, apart) is missed:
   the tests check that three times as many coverings, with a finer grid of starts,
   find the same range.
3. **Bisection.** Where ``S`` differs between neighbouring samples, the change is
   located by bisection in ``θ`` (each probe's rest points continued from both
   ends of the bracket) to ``tol``; the end returned is on the sink side.

For the planar 3R arm the closed-form scan is faster and this one is checked
against it (range ends within 1e-7 rad).
"""

from __future__ import annotations

import numpy as np

from fttools.model.arm import ONE_REDUNDANCY, PlanarArm
from fttools.model.checked import check_target
from fttools.model.field import SINGULAR_RCOND
from fttools.model.inverse import gram_inverse
from fttools.model.law import ControlLaw
from fttools.theory.rest_numeric import erroneous_from, slice_starts
from fttools.theory.sinks import is_sink, restricted_jacobian
from fttools.theory.stationary import require_diagonal_weight
from fttools.util.circle import AngleSet, wrap
from fttools.util.validation import as_int, as_positive_scalar, joint_indices

__all__ = ["scan_sink_range_numeric"]

#: Scan grid of lock angles (0.5° apart, offset half a step as the 3R scan's).
DEFAULT_SAMPLES = 720
#: Lock angles with a full covering of the slice (15° apart).
COVERINGS = 24
#: Starts a free joint of each covering (45° apart): coarser than a single slice's
#: :data:`~fttools.theory.rest_numeric.REST_GRID`, because a point the covering of one
#: angle misses is continued into it from the neighbouring coverings' (the tests check
#: that a finer covering finds the same range).
COVERING_GRID = 8
#: A spatial arm's covering: random starts over its six free joints (a grid of
#: :data:`COVERING_GRID` angles a joint would be 8⁶ = 262 144). Fewer than one slice's
#: :data:`~fttools.theory.rest_numeric.SLICE_SAMPLES` for the same reason as the grid:
#: the neighbouring coverings' points are continued into each angle.
COVERING_SAMPLES = 250
#: Newton steps of a continuation step (from the neighbouring angle's points: a few).
_CONTINUE_STEPS = 12
#: A sample's smallest ``σ_min/σ_max`` below this, and a local minimum, is searched for a
#: singular pass between its neighbours (the ratio falls linearly to a pass: 0.05 keeps a
#: pass within a step of the sample; far above SINGULAR_RCOND).
_DIP = 0.05
#: Golden-section search of a dip: the bracket shrinks by this factor a step, to this
#: width (radians), far below the gaps (~1e-6 rad where two links differ by 2 %).
_GOLDEN = 0.5 * (np.sqrt(5.0) - 1.0)
_GOLDEN_WIDTH = 1e-13
#: Bisection tolerance on the ends of the range (radians).
DEFAULT_TOL = 1e-9


def _distinct(keys: np.ndarray, q: np.ndarray):
    """Rows of ``q`` distinct within each key (rounded to 1e-7 rad): ``(keys, q)``."""
    if not len(q):
        return keys, q
    table = np.concatenate([keys[:, None].astype(np.float64), np.round(wrap(q), 7)], axis=-1)
    _, first = np.unique(table, axis=0, return_index=True)
    first = np.sort(first)
    return keys[first], q[first]


class _Slices:
    """Rest points of lock angles, batched over rows with an angle each, and the sink test."""

    def __init__(self, arm, xd, i, law, grid=COVERING_GRID, samples=COVERING_SAMPLES):
        self.arm, self.xd, self.i, self.law = arm, xd, i, law
        self.grid, self.samples = grid, samples

    def continue_to(self, theta: np.ndarray, q: np.ndarray):
        """Newton from each row of ``q`` at its angle ``theta``: ``(q, converged)``."""
        if not len(q):
            return q.reshape(0, self.arm.n), np.zeros(0, dtype=bool)
        return erroneous_from(self.arm, self.xd, self.i, theta, q, steps=_CONTINUE_STEPS)

    def covering(self, theta: np.ndarray):
        """Every rest point of each slice ``theta[k]`` from its covering: ``(k of each, q)``."""
        starts = slice_starts(self.arm, self.i, 0.0, self.grid, samples=self.samples)
        keys = np.repeat(np.arange(len(theta)), len(starts))
        q0 = np.tile(starts, (len(theta), 1))
        q, ok = erroneous_from(self.arm, self.xd, self.i, theta[keys], q0)
        return _distinct(keys[ok], q[ok])

    def ratios(self, q: np.ndarray) -> np.ndarray:
        """``σ_min/σ_max`` of ``J`` per row (the singular rule's measure)."""
        if not len(q):
            return np.zeros(0)
        return gram_inverse(self.arm.jacob(q), None)[1]

    def sinks(self, q: np.ndarray) -> np.ndarray:
        """Per row: a nonsingular sink (the rule of the 3R scan)."""
        out = np.zeros(len(q), dtype=bool)
        if not len(q):
            return out
        ok = self.ratios(q) >= SINGULAR_RCOND
        if np.any(ok):
            J = restricted_jacobian(self.arm, q[ok], self.xd, self.i + 1, law=self.law)
            out[ok] = is_sink(np.linalg.eigvals(J))
        return out


def _scan(slices: _Slices, theta: np.ndarray, coverings: int):
    """Every sample's rest points (the coverings' points continued both ways, see the notes).

    Returns ``(sample, q)``: the sample index of each point and the points. All tracks
    (a covering and a direction each) advance in lockstep, both directions in one batch
    per step: each row's Newton is its own, so the batch changes no result, only how
    many numpy calls the scan makes.
    """
    samples = len(theta)
    anchors = np.unique(np.round(np.linspace(0, samples, coverings, endpoint=False)).astype(int))
    keys, found = slices.covering(theta[anchors])
    gaps = np.diff(np.append(anchors, anchors[0] + samples))  # to the next anchor
    out_keys, out_q = [anchors[keys]], [found]
    # A track: its anchor (index into anchors), its direction and its points; it steps up
    # to the next anchor forward, to the previous one backward. Key 2·track + (forward).
    direction = np.concatenate([np.ones(len(keys), int), -np.ones(len(keys), int)])
    track = np.concatenate([keys, keys])
    q = np.concatenate([found, found])
    length = np.where(direction == 1, gaps[track], np.roll(gaps, 1)[track])
    for step in range(1, int(max(gaps.max(), np.roll(gaps, 1).max()))):
        alive = step < length
        track, direction, length, q = track[alive], direction[alive], length[alive], q[alive]
        if not len(q):
            break
        sample = (anchors[track] + direction * step) % samples
        q, ok = slices.continue_to(theta[sample], q)
        key, q = _distinct((2 * track + (direction == 1))[ok], q[ok])
        track, direction = key // 2, np.where(key % 2 == 1, 1, -1)
        length = np.where(direction == 1, gaps[track], np.roll(gaps, 1)[track])
        out_keys.append((anchors[track] + direction * step) % samples)
        out_q.append(q)
    return _distinct(np.concatenate(out_keys), np.concatenate(out_q))


def _with_singular_dips(slices: _Slices, theta, keys, points):
    """The scan with one more sample wherever a rest point passes through a singularity.

    A rest point's ``σ_min/σ_max`` can dip below :data:`~fttools.model.field.SINGULAR_RCOND`
    between two samples (a sink curve through a configuration with all links collinear,
    where it is not classified): a gap in the range far narrower than the step. Where
    the smallest ratio of a sample's points is a local minimum below :data:`_DIP`, the
    ratio of the points continued from there is minimised by golden-section search over
    the two neighbouring steps; a singular minimiser becomes a sample (the 3R scan's rule).
    """
    samples = len(theta)
    ratio = np.full(samples, np.inf)
    np.minimum.at(ratio, keys, slices.ratios(points))
    dips = np.flatnonzero(
        (ratio < _DIP) & (ratio <= np.roll(ratio, 1)) & (ratio <= np.roll(ratio, -1))
    )
    if not len(dips):
        return theta, keys, points
    step = 2 * np.pi / samples
    lo, hi = theta[dips] - step, theta[dips] + step
    rows = np.flatnonzero(np.isin(keys, dips))
    owner = np.searchsorted(dips, keys[rows])
    start = points[rows]

    def smallest(at):
        q, ok = slices.continue_to(at[owner], start)
        r = np.full(len(q), np.inf)
        r[ok] = slices.ratios(q[ok])
        out = np.full(len(dips), np.inf)
        np.minimum.at(out, owner, r)
        return out

    c, d = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
    fc, fd = smallest(c), smallest(d)
    while np.max(hi - lo) > _GOLDEN_WIDTH:
        left = fc < fd  # the minimum lies in [lo, d]
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
        c, d = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
        fc, fd = smallest(c), smallest(d)
    best = 0.5 * (lo + hi)
    singular = smallest(best) < SINGULAR_RCOND
    if not np.any(singular):
        return theta, keys, points
    extra = wrap(best[singular])
    keep = singular[owner]  # the rows of the singular dips
    index = np.cumsum(singular)[owner[keep]] - 1  # each row's entry of extra
    q, ok = slices.continue_to(extra[index], start[keep])
    new_theta = np.concatenate([theta, extra])
    order = np.argsort(new_theta)
    position = np.empty_like(order)
    position[order] = np.arange(len(order))
    new_keys = np.concatenate([keys, samples + index[ok]])
    new_points = np.concatenate([points, q[ok]])
    return new_theta[order], position[new_keys], new_points


def _bisect(slices: _Slices, a, b, qa, ka, qb, kb, a_is_sink, tol):
    """The changes of ``S`` in the brackets ``[a, b]``, each on its sink side, to ``tol``.

    ``qa``/``qb`` are the rest points at the ends, ``ka``/``kb`` the bracket of each row.
    Every probe continues both ends' points to the midpoint, all brackets in one batch.
    """
    a, b = a.copy(), b.copy()
    while np.any(b - a > tol):
        mid = 0.5 * (a + b)
        rows = np.concatenate([ka, kb])
        q, ok = slices.continue_to(mid[rows], np.concatenate([qa, qb]))
        rows, q = _distinct(rows[ok], q[ok])
        sink_at = np.bincount(rows, weights=slices.sinks(q), minlength=len(a)) > 0
        to_a = sink_at == a_is_sink  # the midpoint is like the start: the change is beyond it
        a = np.where(to_a, mid, a)
        b = np.where(to_a, b, mid)
        moved_a, moved_b = to_a[rows], ~to_a[rows]
        has = np.bincount(rows, minlength=len(a)) > 0
        # Keep the old end's points where the midpoint has none (the points vanished there).
        keep_a = ~to_a[ka] | ~has[ka]
        keep_b = to_a[kb] | ~has[kb]
        qa, ka = (
            np.concatenate([qa[keep_a], q[moved_a]]),
            np.concatenate([ka[keep_a], rows[moved_a]]),
        )
        qb, kb = (
            np.concatenate([qb[keep_b], q[moved_b]]),
            np.concatenate([kb[keep_b], rows[moved_b]]),
        )
    return np.where(a_is_sink, a, b)


def scan_sink_range_numeric(
    arm: PlanarArm,
    xd,
    joint: int,
    *,
    law: ControlLaw | None = None,
    samples: int = DEFAULT_SAMPLES,
    coverings: int = COVERINGS,
    grid: int = COVERING_GRID,
    covering_samples: int = COVERING_SAMPLES,
    tol: float = DEFAULT_TOL,
) -> AngleSet:
    """The sink range of ``joint`` (numbered from 1) by continuation in the lock angle (§IV-C).

    Parameters
    ----------
    arm : PlanarArm
        An arm with one degree of redundancy.
    xd : array_like, shape (m,)
    joint : int
    law : ControlLaw, optional
        Gain, cap and a diagonal ``W`` (a full ``W`` moves the rest points: refused).
    samples, coverings, grid : int, optional
        The scan grid, the number of full coverings over the circle and the starts a
        free joint of each covering (see the notes).
    covering_samples : int, optional
        A spatial arm's starts a covering (random on the slice; ``grid`` is a planar
        chain's, whose covering is a grid).
    tol : float, optional
        Bisection tolerance on the ends of the range, radians.

    Returns
    -------
    AngleSet

    Examples
    --------
    >>> import numpy as np
    >>> from fttools import PlanarArm, paper
    >>> from fttools.theory.sink_scan_numeric import scan_sink_range_numeric
    >>> r = scan_sink_range_numeric(PlanarArm(), paper.XD, 1, samples=180)
    >>> [(round(lo, 2), round(hi, 2)) for lo, hi in r.to_degrees()]  # doctest: +SKIP
    """
    arm.require(ONE_REDUNDANCY, "the sink scan")
    (i,) = joint_indices(joint, arm.n)
    require_diagonal_weight(law)
    xd = np.asarray(check_target(arm, xd))
    samples = as_int(samples, "samples", minimum=8)
    coverings = as_int(coverings, "coverings", minimum=1)
    tol = as_positive_scalar(tol, "tol")
    grid = as_int(grid, "grid", minimum=2)
    covering_samples = as_int(covering_samples, "covering_samples", minimum=1)
    slices = _Slices(arm, xd, i, law, grid, covering_samples)
    step = 2 * np.pi / samples
    theta = -np.pi + step * (np.arange(samples) + 0.5)
    keys, points = _scan(slices, theta, coverings)
    theta, keys, points = _with_singular_dips(slices, theta, keys, points)
    samples = len(theta)
    flags = np.bincount(keys, weights=slices.sinks(points), minlength=samples) > 0
    if flags.all():
        return AngleSet.full()
    if not flags.any():
        return AngleSet.empty()
    # The changes of S between neighbouring samples (the last sample's neighbour is the
    # first, a turn on).
    left = np.flatnonzero(flags != np.roll(flags, -1))
    right = (left + 1) % samples
    a = theta[left]
    b = theta[right] + np.where(right < left, 2 * np.pi, 0.0)
    at_left, at_right = np.isin(keys, left), np.isin(keys, right)
    bracket_of = {int(k): n for n, k in enumerate(left)}
    bracket_right = {int(k): n for n, k in enumerate(right)}
    ka = np.array([bracket_of[int(k)] for k in keys[at_left]], dtype=int)
    kb = np.array([bracket_right[int(k)] for k in keys[at_right]], dtype=int)
    ends = _bisect(slices, a, b, points[at_left], ka, points[at_right], kb, flags[left], tol)
    # Walk the changes in order: a rise (non-sink to sink) opens an arc, a fall closes it.
    rises = flags[right]
    order = np.argsort(ends)
    ends, rises = ends[order], rises[order]
    if not rises[0]:
        ends, rises = np.roll(ends, -1), np.roll(rises, -1)
    arcs = [(float(lo), float(hi)) for lo, hi in zip(ends[0::2], ends[1::2], strict=True)]
    return AngleSet.from_arcs([(wrap(lo), wrap(hi)) for lo, hi in arcs])
