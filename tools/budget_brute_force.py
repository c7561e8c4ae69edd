"""The measures within a time budget against a brute force that simulates every reachable lock.

Issue 26: "the time-budget measures agree with a brute force that simulates every
reachable lock on three arms (or each disagreement is named and explained)". For each
case a truth sweep (:func:`fttools.truth_sweep` with ``time_budget``) computes, at every
point of every nominal trajectory and for every joint, both the §V procedure's flag
(``F``: within the budget, as :func:`fttools.analysis.procedure.budget_decisions`
decides from a simulation to rest) and the truth's (``T``: the lock simulated into the
arrival ball, its arrival measured). Per case and joint
this prints the workspace means of F100/T100 and Favg/Tavg and the point counts that
disagree: false claims (F but not T) and misses (T but not F).

Usage::

    PYTHONPATH=src python tools/budget_brute_force.py [--grid N] [--configs N] [--points N]
                                                      [--workers N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from fttools import PlanarArm, SweepSettings, analyse_target, truth_sweep
from fttools.analysis import process_pool

#: (links, x_d, budgets): the tapered arm the prediction was calibrated on, the issue's
#: arm with joint-3 locks near q3 = 0 that end singular, and the unit arm (l2 = l3: the
#: fold at q3 = 180° along which a failed arm creeps).
CASES = (
    ((1.0, 0.7, 0.4), (0.735, 0.735), (40.0, 300.0)),
    ((0.6, 1.0, 0.8), (1.2, 0.9), (40.0, 300.0)),
    ((1.0, 1.0, 1.0), (1.5, 1.5), (40.0, 300.0)),
)


def compare(links, xd, budget, grid, configs, points, executor=None) -> dict:
    arm = PlanarArm(links)
    settings = SweepSettings(configs=configs, n_points=points, time_budget=budget)
    target = analyse_target(arm, xd)
    start = time.perf_counter()
    truth = truth_sweep(arm, xd, grid=grid, settings=settings, target=target, executor=executor)
    elapsed = time.perf_counter() - start
    means = truth.means(("F100", "T100", "Favg", "Tavg"))
    counts = truth.counts
    row = {
        "links": list(links),
        "xd": list(xd),
        "budget": budget,
        "seconds": round(elapsed, 1),
        "simulations": truth.simulations,
        "time_checks": int(counts["time_checks"].sum()),
    }
    for case in ("any", *(str(j) for j in range(1, arm.n + 1))):
        row[case] = {name: means[case][name] for name in ("F100", "T100", "Favg", "Tavg")}
    row["false_claims"] = counts["false_claims"].sum(axis=0).tolist()
    row["missed"] = counts["missed"].sum(axis=0).tolist()
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=10)
    parser.add_argument("--configs", type=int, default=6)
    parser.add_argument("--points", type=int, default=11)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    pool = process_pool(args.workers)
    rows = []
    try:
        for links, xd, budgets in CASES:
            for budget in budgets:
                row = compare(links, xd, budget, args.grid, args.configs, args.points, pool)
                rows.append(row)
                print(
                    f"links {links} x_d {xd} T = {budget:g}: "
                    + "; ".join(
                        f"{case}: F100 {row[case]['F100']:.2f} / T100 {row[case]['T100']:.2f}, "
                        f"Favg {row[case]['Favg']:.2f} / Tavg {row[case]['Tavg']:.2f}"
                        for case in ("any", "1", "2", "3")
                    )
                    + f"; false claims {row['false_claims']}, missed {row['missed']}"
                    + f" ({row['simulations']} simulations, {row['time_checks']} time checks,"
                    f" {row['seconds']} s)",
                    flush=True,
                )
    finally:
        if pool is not None:
            pool.shutdown()
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1, default=float)
    bad = sum(sum(r["false_claims"]) + sum(r["missed"]) for r in rows)
    print(f"disagreeing points: {bad}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
