"""The six failure-tolerance measures of §V from per-point guarantees.

For every configuration ``j`` considered for an initial position ``x_i`` the
sweep decides, at every sample point of the nominal (healthy) trajectory and
for every joint, whether a lock of that joint there leaves ``x_d`` reachable
(a *reachability guarantee*) and whether the failed arm also converges to it
(a *convergence guarantee*). An arbitrary (unknown) joint is covered at a
point when every joint is. The paper's measures, in percent:

``R100``
    configurations whose whole trajectory carries the reachability guarantee;
``Ravg``
    the fraction of the trajectory's length with the guarantee, averaged over
    the configurations;
``Rsens``
    the largest minus the smallest of those fractions;
``F100``, ``Favg``, ``Fsens``
    the same for the convergence guarantee, "over trajectory segments
    guaranteeing reachability".

Two choices the paper leaves open are parameters here:

* ``length`` — how "percentage length" is measured: ``"task"`` (default),
  the fraction of the straight task-space line (the nominal trajectory is a
  straight line, sampled evenly in it), or ``"joint"``, arc length in joint
  space. Point flags are integrated with the trapezoidal rule.
* ``convergence_base`` — what the F measures are a percentage *of*:
  ``"reachable"`` (default), the portion of the trajectory that guarantees
  reachability — ``F100`` counts the configurations with full convergence
  among those with full reachability, ``Favg`` and ``Fsens`` use the
  per-configuration ratio of convergent to reachable length, over the
  configurations with some reachable length (undefined, NaN, where there is
  none); or ``"trajectory"``, the whole trajectory, so that a convergence
  guarantee (which implies reachability) gives ``F ≤ R`` everywhere. The
  default follows the paper's wording ("over trajectory segments
  guaranteeing reachability") and is the reading under which its remarks on
  Fig. 4 hold (regions with nonzero R have high F; Fsens is low).

A sample with no valid configuration (every nominal trajectory meets a
singularity) gets ``empty_value`` (default NaN; ``null`` in JSON).

References
----------
Goel, Maciejewski & Balakrishnan, §V (the measures and their definitions).
"""

from __future__ import annotations

import numpy as np

from fttools.util.validation import as_choice

__all__ = [
    "CONVERGENCE_BASES",
    "LENGTHS",
    "MEASURES",
    "configuration_fractions",
    "joint_labels",
    "measures_from_fractions",
    "trajectory_weights",
]

#: The measures, in the paper's order.
MEASURES = ("R100", "Ravg", "Rsens", "F100", "Favg", "Fsens")
LENGTHS = ("task", "joint")
CONVERGENCE_BASES = ("trajectory", "reachable")


def joint_labels(n: int) -> tuple[str, ...]:
    """Labels of the failure cases: ``"any"`` (an arbitrary joint), then ``"1"`` … ``"n"``."""
    return ("any", *(str(j) for j in range(1, n + 1)))


def trajectory_weights(q, length: str = "task") -> np.ndarray:
    """Trapezoidal weights of the sample points of trajectories, summing to 1.

    Parameters
    ----------
    q : numpy.ndarray, shape (..., k, n)
        Configurations at the samples, evenly spaced along the task-space line.
    length : {"task", "joint"}
        ``"task"``: the samples are evenly spaced in task-space length, so the
        weights are ``(½, 1, …, 1, ½)/(k − 1)``. ``"joint"``: weights by
        joint-space arc length (even weights for a trajectory of zero length).

    Returns
    -------
    numpy.ndarray, shape (..., k)

    Examples
    --------
    >>> import numpy as np
    >>> trajectory_weights(np.zeros((5, 3))).tolist()
    [0.125, 0.25, 0.25, 0.25, 0.125]
    """
    as_choice(length, "length", LENGTHS)
    q = np.asarray(q, dtype=np.float64)
    k = q.shape[-2]
    if k < 2:
        raise ValueError(f"a trajectory needs at least 2 samples, got {k}")
    if length == "task":
        seg = np.ones((*q.shape[:-2], k - 1))
    else:
        seg = np.linalg.norm(np.diff(q, axis=-2), axis=-1)
        flat = seg.sum(axis=-1, keepdims=True) == 0.0
        seg = np.where(flat, 1.0, seg)
    w = np.zeros((*q.shape[:-2], k))
    w[..., :-1] += 0.5 * seg
    w[..., 1:] += 0.5 * seg
    return w / w.sum(axis=-1, keepdims=True)


def configuration_fractions(flags, weights) -> tuple[np.ndarray, np.ndarray]:
    """Fraction of each trajectory with a guarantee, and whether it holds all along.

    Parameters
    ----------
    flags : numpy.ndarray of bool, shape (..., k, c)
        Guarantee at each sample point for each failure case.
    weights : numpy.ndarray, shape (..., k)
        From :func:`trajectory_weights`.

    Returns
    -------
    fraction : numpy.ndarray, shape (..., c)
    full : numpy.ndarray of bool, shape (..., c)
    """
    flags = np.asarray(flags, dtype=bool)
    fraction = np.einsum("...k,...kc->...c", weights, flags.astype(np.float64))
    # "All along" with the samples last: numpy reduces a contiguous axis many times
    # faster than a strided one.
    full = np.ascontiguousarray(np.moveaxis(flags, -2, -1)).all(axis=-1)
    return np.clip(fraction, 0.0, 1.0), full


def measures_from_fractions(
    sample,
    n_samples: int,
    reach_fraction,
    reach_full,
    conv_fraction,
    conv_full,
    *,
    convergence_base: str = "reachable",
    empty_value: float = np.nan,
) -> dict[str, np.ndarray]:
    """The six measures per sample from per-configuration fractions (§V).

    Parameters
    ----------
    sample : numpy.ndarray of int, shape (M,)
        The sample (initial position) each valid configuration belongs to.
    n_samples : int
    reach_fraction, conv_fraction : numpy.ndarray, shape (M, c)
        Fraction of each trajectory with the reachability (convergence)
        guarantee, per failure case.
    reach_full, conv_full : numpy.ndarray of bool, shape (M, c)
        Whether the guarantee holds along the whole trajectory.
    convergence_base : {"reachable", "trajectory"}
        See the module notes (default ``"reachable"``).
    empty_value : float
        Value of every measure at a sample without configurations.

    Returns
    -------
    dict
        Measure name → array of shape ``(n_samples, c)``, in percent; NaN
        where a measure is undefined.

    Examples
    --------
    Two configurations of one sample, one failure case: the first is
    reachable all along and convergent on half; the second reachable on a
    quarter and nowhere convergent.

    >>> import numpy as np
    >>> args = (np.array([0, 0]), 1,
    ...         np.array([[1.0], [0.25]]), np.array([[True], [False]]),
    ...         np.array([[0.5], [0.0]]), np.array([[False], [False]]))
    >>> m = measures_from_fractions(*args, convergence_base="trajectory")
    >>> [round(float(m[k][0, 0]), 3) for k in ("R100", "Ravg", "Rsens", "F100", "Favg", "Fsens")]
    [50.0, 62.5, 75.0, 0.0, 25.0, 50.0]

    Relative to the reachable portion, the convergent shares are ½ and 0:

    >>> m = measures_from_fractions(*args)
    >>> [round(float(m[k][0, 0]), 3) for k in ("F100", "Favg", "Fsens")]
    [0.0, 25.0, 50.0]
    """
    as_choice(convergence_base, "convergence_base", CONVERGENCE_BASES)
    sample = np.asarray(sample, dtype=np.int64)
    rf = np.asarray(reach_fraction, dtype=np.float64)
    cf = np.asarray(conv_fraction, dtype=np.float64)
    rfull = np.asarray(reach_full, dtype=bool)
    cfull = np.asarray(conv_full, dtype=bool)
    c = rf.shape[-1]
    count = np.bincount(sample, minlength=n_samples).astype(np.float64)[:, None]
    has = count > 0

    def mean(values, weight=None):
        w = np.ones_like(values) if weight is None else weight
        total = np.zeros((n_samples, c))
        norm = np.zeros((n_samples, c))
        np.add.at(total, sample, np.where(w > 0, values, 0.0))
        np.add.at(norm, sample, w)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norm > 0, total / np.where(norm > 0, norm, 1.0), np.nan)

    def spread(values, mask=None):
        use = np.ones_like(values, dtype=bool) if mask is None else mask
        hi = np.full((n_samples, c), -np.inf)
        lo = np.full((n_samples, c), np.inf)
        np.maximum.at(hi, sample, np.where(use, values, -np.inf))
        np.minimum.at(lo, sample, np.where(use, values, np.inf))
        return np.where(np.isfinite(hi), hi - lo, np.nan)

    out = {
        "R100": mean(rfull.astype(np.float64)),
        "Ravg": mean(rf),
        "Rsens": spread(rf),
    }
    if convergence_base == "trajectory":
        out["F100"] = mean(cfull.astype(np.float64))
        out["Favg"] = mean(cf)
        out["Fsens"] = spread(cf)
    else:
        out["F100"] = mean(cfull.astype(np.float64), rfull.astype(np.float64))
        reachable = rf > 0
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(reachable, cf / np.where(reachable, rf, 1.0), 0.0)
        out["Favg"] = mean(np.clip(ratio, 0.0, 1.0), reachable.astype(np.float64))
        out["Fsens"] = spread(np.clip(ratio, 0.0, 1.0), reachable)
    for name in MEASURES:
        out[name] = np.where(has, 100.0 * out[name], empty_value)
    return {name: out[name] for name in MEASURES}
