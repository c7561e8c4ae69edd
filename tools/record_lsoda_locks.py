"""Record scipy's LSODA on random locked-joint motions: the independent reference of issue 26.

The failed-arm engines of fttools (``simulate_motion(..., engine="compiled"|"numpy")``)
share their tableau, step control and stop constants; checked against each other they
cannot show an error they make alike. This tool integrates the same motions with
``scipy.integrate.solve_ivp(method="LSODA")`` in a velocity field written here from the
paper, with nothing of fttools imported (eqs. 1–7 and 10):

* ``x = f(q) = Σ lᵢ (cos θᵢ, sin θᵢ)``, ``θᵢ = q₁ + … + qᵢ`` (the planar arm);
* ``J = ∂f/∂q``, column ``j`` ``Σ_{i ≥ j} lᵢ (−sin θᵢ, cos θᵢ)``;
* ``J_W⁺ = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ = W^{-1/2} pinv(J W^{-1/2})`` (``numpy.linalg.pinv``);
* ``q̇ = σ(‖e‖) J_W⁺ e``, ``e = x_d − f(q)``, the locked joint's rate zeroed (the
  failure is undetected: the controller still inverts the healthy arm's ``J``);
* ``σ = K_e``, or with a speed cap ``min(K_e, v_max/‖e‖)`` (the commanded task speed
  ``K_e‖e‖`` capped at ``v_max``).

Each motion is stopped by events of LSODA's dense output:

* ``‖e‖ = ARRIVAL_TOL × reach`` (the engines' default arrival radius, ``xtol``):
  ``CORRECT``, its time the time to converge;
* ``σ_min/σ_max`` of ``J W^{-1/2}`` down to ``RCOND / SINGULAR_BAND``: ``SINGULAR``
  (the time at which it crossed ``RCOND``, the engines' stop, is kept as ``t_singular``;
  ``min_ratio`` is the least ratio seen, for the test's exclusion band);
* the gain-free speed ``‖q̇‖/σ`` down to ``REST_SPEED`` while ``‖e‖ > FAR × reach``:
  ``ERRONEOUS`` (``growth``, the largest real part of the eigenvalues of the healthy
  joints' finite-difference Jacobian there, says whether that rest point attracts);
* none of them by ``t_max``: ``OPEN`` (a motion that cycles, or crawls).

The inputs are drawn from :data:`SEED` (arms × laws × :data:`PER_CELL` rows, a random
lock, start and target each); the results go to ``tests/data/lsoda_locks.npz`` together
with a ``done`` mask, saved every :data:`SAVE_EVERY` motions: a rerun with the same
inputs continues where the last one stopped, and one with the file complete does
nothing (``--force`` integrates everything again). ``tests/test_lsoda_reference.py``
compares both engines with it and re-integrates a few motions live.

Usage::

    PYTHONPATH=src python tools/record_lsoda_locks.py [--force] [--out PATH]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "data" / "lsoda_locks.npz"

SEED = 20261223
#: The arms (link lengths).
ARMS = ((1.0, 1.0, 1.0), (1.0, 0.7, 0.4), (0.6, 1.0, 0.8), (1.5, 0.5, 0.5))
GAINS = (0.5, 1.0, 3.0)
#: The speed cap of the capped laws (length units/s); NaN is no cap.
CAPS = (np.nan, 0.5)
#: The diagonal of the weighted laws' ``W``; the others use ``W = I``.
WEIGHT = (1.0, 2.0, 3.0)
PER_CELL = 22  # 4 arms × 12 laws × 22 = 1056 motions

#: The engines' singular stop (``fttools.model.field.SINGULAR_RCOND``), restated.
RCOND = 1e-4
#: LSODA calls a motion singular once its ratio is this factor below ``RCOND``; a motion
#: whose least ratio lies within this factor of ``RCOND`` on either side is ambiguous.
SINGULAR_BAND = 4.0
#: The engines' default ``xtol`` and ``arrival_tol``, relative to the reach, restated.
ARRIVAL_TOL = 1e-8
#: Gain-free joint speed (rad per unit time at ``K_e = 1``) taken as rest away from ``x_d``.
REST_SPEED = 1e-8
#: "Away from ``x_d``": a task error above this fraction of the reach.
FAR = 1e-4
#: LSODA's tolerances on the joint angles: ``‖e‖`` is followed down to 1e-8 × reach, so
#: the angles must be kept to far below that (the time to ``‖e‖ = tol`` then moves by
#: about ``atol / tol / |λ|``, 1e-4 time constants).
RTOL, ATOL = 1e-11, 1e-13
#: Time budget, in gain-free time units (``1/σ`` at the least ``σ`` the law can give).
T_BUDGET = 1000.0
#: At most this many field evaluations per motion (a motion that cycles or crawls would
#: otherwise run to the end of its budget); a motion stopped by it is ``OPEN``.
MAX_NFEV = 10_000
SAVE_EVERY = 50

#: The settings a recording was made with (kept in the file: a rerun with others starts over).
SETTINGS = np.array(
    [
        SEED,
        PER_CELL,
        RCOND,
        SINGULAR_BAND,
        ARRIVAL_TOL,
        REST_SPEED,
        FAR,
        RTOL,
        ATOL,
        T_BUDGET,
        MAX_NFEV,
    ]
)

#: Outcome codes, as ``fttools.theory.outcomes.Outcome`` numbers them; OPEN is LSODA's own.
CORRECT, ERRONEOUS, SINGULAR, OPEN = 0, 1, 3, -1


# ------------------------------------------------------------------ the field, from the paper
class _Budget(Exception):
    """Raised from the field once a motion has used its :data:`MAX_NFEV` evaluations."""


class Motion:
    """One failed arm under one law toward one target: its field, stop tests and events.

    One configuration at a time, in plain floats (LSODA calls the field one state at a
    time, and numpy's overhead on 3-vectors would dominate).
    """

    def __init__(self, links, gain, max_speed, weight, xd, joint):
        self.links = tuple(float(v) for v in links)
        self.reach = sum(self.links)
        self.gain = float(gain)
        self.max_speed = None if max_speed is None or np.isnan(max_speed) else float(max_speed)
        w = (1.0, 1.0, 1.0) if weight is None else tuple(float(v) for v in weight)
        self.w_inv = tuple(1.0 / v for v in w)
        self.w_half_inv = np.array([1.0 / math.sqrt(v) for v in w])  # W^{-1/2}, diagonal W
        self.xd = (float(xd[0]), float(xd[1]))
        self.joint = int(joint)
        self.healthy = np.ones(3)
        self.healthy[self.joint - 1] = 0.0
        self.arrival = ARRIVAL_TOL * self.reach
        self.nfev = 0
        self.last = (0.0, None)

    def kinematics(self, q):
        """``e = x_d − f(q)`` and the columns of ``J`` (two tuples of three)."""
        l1, l2, l3 = self.links
        t1 = q[0]
        t2 = t1 + q[1]
        t3 = t2 + q[2]
        c1, s1 = l1 * math.cos(t1), l1 * math.sin(t1)
        c2, s2 = l2 * math.cos(t2), l2 * math.sin(t2)
        c3, s3 = l3 * math.cos(t3), l3 * math.sin(t3)
        jx = (-(s1 + s2 + s3), -(s2 + s3), -s3)
        jy = (c1 + c2 + c3, c2 + c3, c3)
        return (self.xd[0] - jy[0], self.xd[1] + jx[0]), jx, jy

    def error(self, q):
        e = self.kinematics(q)[0]
        return np.array(e)

    def distance(self, q):
        e = self.kinematics(q)[0]
        return math.hypot(e[0], e[1])

    def ratio(self, q):
        """``σ_min/σ_max`` of ``J W^{-1/2}``, from the eigenvalues of ``J W⁻¹ Jᵀ``."""
        _, jx, jy = self.kinematics(q)
        wi = self.w_inv
        a = sum(w * x * x for w, x in zip(wi, jx, strict=True))
        b = sum(w * x * y for w, x, y in zip(wi, jx, jy, strict=True))
        c = sum(w * y * y for w, y in zip(wi, jy, strict=True))
        mean, dev = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
        low = (a * c - b * b) / (mean + dev)  # λ_min = det / λ_max, without cancellation
        return math.sqrt(max(low, 0.0) / (mean + dev))

    def unit_gain(self, q):
        """The gain-free field ``P J_W⁺ e`` (σ = 1), ``J_W⁺ = W^{-1/2} pinv(J W^{-1/2})``."""
        e, jx, jy = self.kinematics(q)
        jw = np.array([jx, jy]) * self.w_half_inv
        g = self.w_half_inv[:, None] * np.linalg.pinv(jw)  # W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹
        return self.healthy * (g @ np.array(e)), np.array(e)

    def rest_speed(self, q):
        """``‖P J_W⁺ e‖`` written out as ``W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ e`` (the event's, no SVD)."""
        e, jx, jy = self.kinematics(q)
        wi = self.w_inv
        a = sum(w * x * x for w, x in zip(wi, jx, strict=True))
        b = sum(w * x * y for w, x, y in zip(wi, jx, jy, strict=True))
        c = sum(w * y * y for w, y in zip(wi, jy, strict=True))
        det = a * c - b * b
        u = (c * e[0] - b * e[1]) / det
        v = (a * e[1] - b * e[0]) / det
        h = [w * (x * u + y * v) for w, x, y in zip(wi, jx, jy, strict=True)]
        h[self.joint - 1] = 0.0
        return math.hypot(*h)

    def sigma(self, distance):
        if self.max_speed is None or distance == 0.0:
            return self.gain
        return min(self.gain, self.max_speed / distance)

    def rhs(self, t, q):
        self.nfev += 1
        if self.nfev > MAX_NFEV:
            raise _Budget
        self.last = (t, q)
        h, e = self.unit_gain(q)
        return self.sigma(math.hypot(e[0], e[1])) * h

    def growth(self, q, step=1e-7):
        """Largest real part of the eigenvalues of ∂(P J_W⁺ e)/∂q on the healthy joints."""
        free = np.flatnonzero(self.healthy)
        cols = []
        for k in free:
            dq = np.zeros(3)
            dq[k] = step
            cols.append((self.unit_gain(q + dq)[0] - self.unit_gain(q - dq)[0])[free] / (2 * step))
        return float(np.linalg.eigvals(np.array(cols).T).real.max())

    def t_max(self):
        """:data:`T_BUDGET` gain-free time units at the slowest ``σ`` the motion can have."""
        slowest = self.gain
        if self.max_speed is not None:  # ‖e‖ ≤ ‖x_d‖ + reach < 2 reach
            slowest = min(slowest, self.max_speed / (2.0 * self.reach))
        return T_BUDGET / slowest


def integrate(motion, q0):
    """LSODA from ``q0`` to the first stop event; a dict of what the recording keeps."""

    def arrived(t, q):
        return motion.distance(q) - motion.arrival

    def singular(t, q):
        return motion.ratio(q) - RCOND / SINGULAR_BAND

    def crossed_rcond(t, q):
        return motion.ratio(q) - RCOND

    def at_rest(t, q):
        if motion.distance(q) <= FAR * motion.reach:
            return 1.0
        return motion.rest_speed(q) - REST_SPEED

    for event in (arrived, singular, at_rest):
        event.terminal = True
        event.direction = -1
    crossed_rcond.direction = -1
    motion.nfev = 0
    try:
        sol = solve_ivp(
            motion.rhs,
            (0.0, motion.t_max()),
            np.asarray(q0, dtype=float),
            method="LSODA",
            rtol=RTOL,
            atol=ATOL,
            events=(arrived, singular, crossed_rcond, at_rest),
        )
    except _Budget:
        t_end, q_end = motion.last
        return {
            "outcome": OPEN,
            "t_arrival": np.nan,
            "t_singular": np.nan,
            "t_end": float(t_end),
            "min_ratio": np.nan,
            "e_end": float(np.linalg.norm(motion.error(q_end))),
            "q_end": q_end,
            "growth": np.nan,
            "nfev": MAX_NFEV,
            "status": 2,
        }
    q_end = sol.y[:, -1]
    points = [sol.y.T] + [y for y in sol.y_events if len(y)]
    min_ratio = min(motion.ratio(q) for q in np.vstack(points))
    t_arrival = sol.t_events[0][0] if len(sol.t_events[0]) else np.nan
    t_singular = sol.t_events[2][0] if len(sol.t_events[2]) else np.nan
    if len(sol.t_events[0]):
        outcome = CORRECT
    elif len(sol.t_events[1]):
        outcome = SINGULAR
    elif len(sol.t_events[3]):
        outcome = ERRONEOUS
    else:
        outcome = OPEN
    growth = motion.growth(q_end) if outcome == ERRONEOUS else np.nan
    return {
        "outcome": outcome,
        "t_arrival": t_arrival,
        "t_singular": t_singular,
        "t_end": float(sol.t[-1]),
        "min_ratio": min_ratio,
        "e_end": float(np.linalg.norm(motion.error(q_end))),
        "q_end": q_end,
        "growth": growth,
        "nfev": int(sol.nfev),
        "status": int(sol.status),
    }


# ------------------------------------------------------------------ the inputs
def draw_inputs(seed=SEED):
    """The recorded motions' inputs: one row per motion, from ``seed``."""
    rng = np.random.default_rng(seed)
    rows = []
    for a, links in enumerate(ARMS):
        links = np.array(links)
        reach = links.sum()
        inner = max(0.0, 2 * links.max() - reach)
        for gain in GAINS:
            for weighted in (False, True):
                for cap in CAPS:
                    for _ in range(PER_CELL):
                        r = rng.uniform(max(inner, 0.0) + 0.05 * reach, 0.95 * reach)
                        phi = rng.uniform(-np.pi, np.pi)
                        rows.append(
                            (
                                a,
                                gain,
                                cap,
                                weighted,
                                rng.uniform(-np.pi, np.pi, 3),
                                r * np.array([np.cos(phi), np.sin(phi)]),
                                rng.integers(1, 4),
                            )
                        )
    return {
        "arm": np.array([r[0] for r in rows]),
        "links": np.array([ARMS[r[0]] for r in rows]),
        "gain": np.array([r[1] for r in rows]),
        "max_speed": np.array([r[2] for r in rows]),
        "weighted": np.array([r[3] for r in rows]),
        "q0": np.array([r[4] for r in rows]),
        "xd": np.array([r[5] for r in rows]),
        "joint": np.array([r[6] for r in rows]),
    }


def motion_of(inputs, k):
    weight = WEIGHT if inputs["weighted"][k] else None
    return Motion(
        inputs["links"][k],
        inputs["gain"][k],
        inputs["max_speed"][k],
        weight,
        inputs["xd"][k],
        int(inputs["joint"][k]),
    )


_RESULTS = {
    "outcome": (np.int64, -9),
    "t_arrival": (np.float64, np.nan),
    "t_singular": (np.float64, np.nan),
    "t_end": (np.float64, np.nan),
    "min_ratio": (np.float64, np.nan),
    "e_end": (np.float64, np.nan),
    "growth": (np.float64, np.nan),
    "nfev": (np.int64, 0),
    "status": (np.int64, -9),
}


def _same_inputs(old, inputs):
    return all(k in old and np.array_equal(old[k], v, equal_nan=True) for k, v in inputs.items())


def record(out=OUT, force=False, log=print):
    inputs = draw_inputs()
    size = len(inputs["arm"])
    data = None
    if out.exists() and not force:
        with np.load(out) as old:
            old = dict(old)
        same = "settings" in old and np.array_equal(old["settings"], SETTINGS)
        if same and _same_inputs(old, inputs):
            data = old
    if data is None:
        data = dict(inputs)
        for name, (dtype, fill) in _RESULTS.items():
            data[name] = np.full(size, fill, dtype=dtype)
        data["q_end"] = np.full((size, 3), np.nan)
        data["done"] = np.zeros(size, dtype=bool)
        data["settings"] = SETTINGS
    todo = np.flatnonzero(~data["done"])
    log(f"{size} motions, {len(todo)} to integrate")
    start = time.perf_counter()
    for count, k in enumerate(todo, 1):
        result = integrate(motion_of(inputs, k), inputs["q0"][k])
        for name, value in result.items():
            data[name][k] = value
        data["done"][k] = True
        if count % SAVE_EVERY == 0 or count == len(todo):
            _save(out, data)
            log(f"  {count}/{len(todo)} in {time.perf_counter() - start:.0f} s")
    if not len(todo):
        log("complete; nothing to do")
    return data


def _save(out, data):
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **data)
    tmp.replace(out)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    parser.add_argument("--force", action="store_true", help="integrate every motion again")
    args = parser.parse_args(argv)
    record(args.out, args.force)
    return 0


if __name__ == "__main__":
    sys.exit(main())
