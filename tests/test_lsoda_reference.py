"""Both failed-arm engines against scipy's LSODA on 1 056 random locks (issue 26).

``tests/data/lsoda_locks.npz`` is **scipy's output, not the engine's**: it is written by
``tools/record_lsoda_locks.py``, which integrates each motion with
``scipy.integrate.solve_ivp(method="LSODA")`` in a velocity field written there from the
paper (eqs. 1–7, 10: ``q̇ = σ(‖e‖) W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ e`` by ``numpy.linalg.pinv``, the
locked joint's rate zeroed, the law's speed cap ``σ = min(K_e, v_max/‖e‖)``) and stops it
by event location — nothing of fttools is imported there. The inputs are drawn from the
tool's fixed seed: 4 arms (1 1 1; 1 0.7 0.4; 0.6 1 0.8; 1.5 0.5 0.5) × 12 laws (gains
0.5, 1, 3; ``W = I`` or ``diag(1, 2, 3)``; no cap or ``v_max = 0.5``) × 22 random locks
(a random joint, ``q0`` uniform on the torus, ``x_d`` uniform in angle and in radius
from 0.05 reach off the inner boundary to 0.95 reach).

Here the compiled engine runs on every recorded input (one batched call per arm and
law), the numpy engine — far slower on these motions — on one arm per law
(:data:`NUMPY_CELLS`, 263 motions), and their outcomes and times to converge are compared with the
recording; a few motions are integrated by LSODA again, live, to show that the
recording is what the tool computes now.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import load_tool

from fttools import ControlLaw, Outcome, PlanarArm, simulate_motion
from fttools.theory.timing import PREDICTION_RANGE, predicted_time_to_converge

ROOT = Path(__file__).resolve().parents[1]
rec = load_tool("record_lsoda_locks")

#: Exclusions, each a stated and counted rule (the counts are asserted below):
#: * LSODA ``OPEN`` — no stop event within its budget (``T_BUDGET`` gain-free time units,
#:   ``MAX_NFEV`` evaluations): cycling or crawling motions, not compared;
#: * the singular band — a motion LSODA did not call singular whose least ratio
#:   ``σ_min/σ_max`` came within ``SINGULAR_BAND`` (4×) of the engines' threshold
#:   ``RCOND``: the engines' verdict there hangs on where a sampled path dips;
#: * a rest point that does not attract (``growth ≥ 0``: LSODA slowed near a saddle).
#: Measured on the recording: 74 open (56 of them the engines' CYCLING, the other 18 slow
#: approaches the engines stop by their rest test, which is looser than LSODA's), 0 in
#: the band (the least ratio of a motion not singular is 2.1e-3), 0 at a saddle (the
#: largest growth at an erroneous rest is −3.6e-3). Compared: 560 CORRECT, 373
#: ERRONEOUS, 49 SINGULAR.
MAX_EXCLUDED = {"open": 80, "singular band": 5, "saddle": 5}

#: The time to converge, relative to LSODA's (first ``‖x_d − f(q)‖ = 1e-8 reach``).
#: The rest test (gain-free speed ≤ 1e-6, Newton polish) stops every one of the engines'
#: correct motions before it enters that ball; the dispatcher then follows each on to the
#: ball at tighter tolerances (``fttools.theory.motion.FOLLOW_RTOL``), measuring its entry.
#: Measured over the sample (compiled engine, 560 motions): median |error| 1.6e-6, 95th
#: percentile 2.5e-5, worst 1.0e-4 (row 689) — LSODA's own error, against LSODA at rtol
#: 1e-13, atol 1e-15 (25 motions), is median 2e-6, worst 2.4e-5. Before the motions were
#: followed on, the time was the extrapolation ``t_rest + ln(‖e‖/tol)/|λ|`` of eq. 17:
#: median 2.5e-4, 95th percentile 3.5e-3, worst +3.7 % here, all three beyond these bands.
TIME_RTOL = 1e-3  # the measured worst, 1.0e-4, with a margin of 10
TIME_MEDIAN_RTOL = 2e-5  # measured 1.6e-6
TIME_P95_RTOL = 2.5e-4  # measured 2.5e-5
#: The issue's case (+9.4 % when extrapolated): its slow mode is barely excited, so the
#: amplitude that sets the entry time comes from the path's last digits. Measured against
#: LSODA: 1.7e-3 with the followed motion at rtol 1e-11, 8.2e-4 at FOLLOW_RTOL = 1e-12,
#: 2.9e-4 at 1e-13 — converging on LSODA's 16.998 s.
ISSUE_CASE_RTOL = 2e-3
#: The time of a SINGULAR stop against LSODA's crossing of ``RCOND`` (event located):
#: measured median 8.5e-9, worst 1.9e-7 relative over the 49.
SINGULAR_TIME_RTOL = 1e-5
#: Live LSODA against the recording: the same code gives the same numbers, to round-off
#: of BLAS and libm between machines (measured: 7e-6 relative in the arrival time for a
#: field rewritten in another order of operations).
LIVE_RTOL = 1e-4
LIVE_ROWS = 10

#: The cells the numpy engine runs: one arm per law, cycling through the arms.
NUMPY_CELLS = 12
#: ... without the motions the compiled engine took more accepted steps than this for:
#: the numpy engine's batched step costs about 3 ms here, and one motion of 10 102 steps
#: (row 181) alone took it 27 s.
NUMPY_MAX_STEPS = 2000


@pytest.fixture(scope="module")
def recording():
    with np.load(ROOT / "tests/data/lsoda_locks.npz") as data:
        return dict(data)


def _cells(data):
    """Row indices of each arm × law cell, in the recording's order."""
    size = len(data["arm"])
    per = int(rec.PER_CELL)
    return [np.arange(start, start + per) for start in range(0, size, per)]


def _law(data, k):
    cap = data["max_speed"][k]
    return ControlLaw(
        gain=float(data["gain"][k]),
        max_speed=None if np.isnan(cap) else float(cap),
        weight=rec.WEIGHT if data["weighted"][k] else None,
    )


def _run(data, engine, cells):
    size = len(data["arm"])
    out = {
        "rows": np.concatenate(cells),
        "outcome": np.full(size, -9),
        "time": np.full(size, np.nan),
        "time_to_converge": np.full(size, np.nan),
        "steps": np.zeros(size, dtype=np.int64),
    }
    for rows in cells:
        k = rows[0]
        locked = np.zeros((len(rows), 3), dtype=bool)
        locked[np.arange(len(rows)), data["joint"][rows] - 1] = True
        result = simulate_motion(
            PlanarArm(data["links"][k]),
            data["q0"][rows],
            data["xd"][rows],
            failed=locked,
            law=_law(data, k),
            engine=engine,
        )
        out["outcome"][rows] = result.outcome
        out["time"][rows] = result.time
        out["time_to_converge"][rows] = result.time_to_converge
        out["steps"][rows] = result.steps
    return out


@pytest.fixture(scope="module")
def engines(recording):
    cells = _cells(recording)
    per_law = len(cells) // len(rec.ARMS)
    compiled = _run(recording, "compiled", cells)
    numpy_cells = [cells[(i % len(rec.ARMS)) * per_law + i] for i in range(NUMPY_CELLS)]
    numpy_cells = [rows[compiled["steps"][rows] <= NUMPY_MAX_STEPS] for rows in numpy_cells]
    return {"compiled": compiled, "numpy": _run(recording, "numpy", numpy_cells)}


def _excluded(data):
    lsoda = data["outcome"]
    open_ = lsoda == rec.OPEN
    band = ~open_ & (lsoda != rec.SINGULAR) & (data["min_ratio"] < rec.RCOND * rec.SINGULAR_BAND)
    saddle = (lsoda == rec.ERRONEOUS) & ~(data["growth"] < 0)
    return {"open": open_, "singular band": band, "saddle": saddle}


def test_the_recording_is_complete_and_drawn_from_the_tools_seed(recording):
    assert recording["done"].all()
    assert np.array_equal(recording["settings"], rec.SETTINGS)
    for name, value in rec.draw_inputs().items():
        assert np.array_equal(recording[name], value, equal_nan=True), name
    assert len(recording["arm"]) >= 1000
    counts = {k: int(v.sum()) for k, v in _excluded(recording).items()}
    assert all(counts[k] <= MAX_EXCLUDED[k] for k in counts), counts


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_outcomes_agree_with_lsoda(recording, engines, engine):
    run = engines[engine]
    rows = run["rows"]
    excluded = np.zeros(len(recording["arm"]), dtype=bool)
    for mask in _excluded(recording).values():
        excluded |= mask
    rows = rows[~excluded[rows]]
    lsoda, got = recording["outcome"][rows], run["outcome"][rows]
    disagree = rows[lsoda != got]
    assert not len(disagree), [
        (int(k), Outcome(int(recording["outcome"][k])).name, Outcome(int(run["outcome"][k])).name)
        for k in disagree
    ]
    # Each verdict is represented: the comparison is not won by one outcome alone.
    for outcome in (Outcome.CORRECT, Outcome.ERRONEOUS, Outcome.SINGULAR):
        assert np.count_nonzero(lsoda == outcome) >= 5


def _relative_time_errors(recording, run):
    rows = run["rows"]
    both = rows[
        (recording["outcome"][rows] == rec.CORRECT) & (run["outcome"][rows] == Outcome.CORRECT)
    ]
    reference = recording["t_arrival"][both]
    return both, (run["time_to_converge"][both] - reference) / reference


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_time_to_converge_within_the_measured_band(recording, engines, engine):
    rows, rel = _relative_time_errors(recording, engines[engine])
    assert len(rows) >= (200 if engine == "compiled" else 50)
    worst = rows[np.argmax(np.abs(rel))]
    assert np.abs(rel).max() <= TIME_RTOL, (int(worst), float(np.abs(rel).max()))
    assert np.median(np.abs(rel)) <= TIME_MEDIAN_RTOL
    assert np.percentile(np.abs(rel), 95) <= TIME_P95_RTOL


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_time_to_converge_of_the_issue_case(engine):
    """Issue 26: extrapolated past the rest stop, this motion's time was 9.4 % too long."""
    links, xd, joint = (0.6, 1.0, 0.8), (-0.5, 1.5), 3
    q0 = np.radians([34.643653, 75.594755, -75.195032])
    reference = rec.integrate(rec.Motion(links, 1.0, np.nan, rec.WEIGHT, xd, joint), q0)
    assert reference["outcome"] == rec.CORRECT
    result = simulate_motion(
        PlanarArm(links),
        q0,
        np.array(xd),
        failed=joint,
        law=ControlLaw(weight=rec.WEIGHT),
        engine=engine,
    )
    assert result.outcome == Outcome.CORRECT and not result.time_extrapolated
    rel = (result.time_to_converge - reference["t_arrival"]) / reference["t_arrival"]
    assert abs(rel) <= ISSUE_CASE_RTOL


@pytest.mark.parametrize("engine", ["compiled", "numpy"])
def test_singular_stops_when_lsoda_crosses_the_threshold(recording, engines, engine):
    run = engines[engine]
    rows = run["rows"]
    both = rows[
        (recording["outcome"][rows] == rec.SINGULAR) & (run["outcome"][rows] == Outcome.SINGULAR)
    ]
    assert len(both) >= 3
    np.testing.assert_allclose(
        run["time"][both], recording["t_singular"][both], rtol=SINGULAR_TIME_RTOL
    )


def test_a_few_motions_integrated_live_match_the_recording(recording):
    rng = np.random.default_rng(26)
    rows = rng.choice(np.flatnonzero(recording["outcome"] != rec.OPEN), LIVE_ROWS, replace=False)
    for k in rows:
        live = rec.integrate(rec.motion_of(recording, k), recording["q0"][k])
        assert live["outcome"] == recording["outcome"][k], k
        for name in ("t_arrival", "t_singular", "t_end"):
            np.testing.assert_allclose(live[name], recording[name][k], rtol=LIVE_RTOL, err_msg=name)


#: The least LSODA time over the faster predicted time, over the sample's correct motions
#: (four arms, twelve laws): measured 0.536 (arm 1 0.7 0.4 under the speed cap); the
#: largest over the slower predicted time 1.557 (the unit arm under the cap): random locks
#: rarely find the fold along which a failed unit arm creeps 87 times longer than
#: predicted (tests/test_timing.py), so the upper factor decides nothing.
LEAST_MEASURED_RATIO, LARGEST_MEASURED_RATIO = 0.536, 1.557


def test_the_prediction_range_describes_random_locks_of_every_arm(recording):
    """PREDICTION_RANGE, calibrated on one arm, on four arms and twelve laws integrated
    independently (a description of typical locks: single locks fall outside it, see
    tests/test_timing.py, and no decision rests on it)."""
    ratios, highs, arms = [], [], set()
    for rows in _cells(recording):
        k = rows[0]
        done = rows[recording["outcome"][rows] == rec.CORRECT]
        if done.size == 0:
            continue
        locked = np.zeros((len(done), 3), dtype=bool)
        locked[np.arange(len(done)), recording["joint"][done] - 1] = True
        low, high = predicted_time_to_converge(
            PlanarArm(recording["links"][k]), recording["q0"][done], recording["xd"][done],
            locked, law=_law(recording, k),
        )  # fmt: skip
        ratios.append(recording["t_arrival"][done] / low)
        highs.append(recording["t_arrival"][done] / high)
        arms.add(tuple(recording["links"][k]))
    ratios, highs = np.concatenate(ratios), np.concatenate(highs)
    assert len(arms) == len(rec.ARMS) and len(ratios) >= 500
    assert np.all(np.isfinite(ratios))
    assert ratios.min() >= PREDICTION_RANGE[0] and highs.max() <= PREDICTION_RANGE[1]
    assert ratios.min() == pytest.approx(LEAST_MEASURED_RATIO, abs=1e-3)
    assert highs.max() == pytest.approx(LARGEST_MEASURED_RATIO, abs=1e-3)
