"""Shared fixtures and hypothesis strategies."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fttools import Outcome, PlanarArm, paper, simulate_motion
from fttools.theory.healthy import healthy_motion
from fttools.theory.reachable import target_reachable

#: mutmut (``make mutation``) runs the suite in its main process, then each mutant's
#: tests in a fork of it: a class's property test then runs from a second instance of
#: the class, which hypothesis reports as differing executors. Harmless there (the
#: examples are derandomised), and the fork is what makes the mutation run fast.
UNDER_MUTMUT = "MUTANT_UNDER_TEST" in os.environ
# Numerical property tests: no per-example deadline (timings vary on CI), a
# fixed derandomised profile so a failure reproduces.
settings.register_profile(
    "fttools",
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow]
    + ([HealthCheck.differing_executors] if UNDER_MUTMUT else []),
)
settings.load_profile("fttools")

#: The paper's workspace example (§V), re-exported for modules that import it from here;
#: new code takes :data:`fttools.paper.XD` directly.
PAPER_XD = paper.XD
#: An arm and target whose sink range of joint 1 overlaps its reachable range,
#: so that the brute-force step of §V has work to do (Chapter 6's arm).
UNEQUAL_LINKS = [1.0, 0.7, 0.4]
UNEQUAL_XD = np.array([0.735, 0.735])


def random_spd(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random symmetric positive definite n × n matrix (eigenvalues ≥ 0.5)."""
    A = rng.normal(size=(n, n))
    return A @ A.T + 0.5 * np.eye(n)


@pytest.fixture
def unit_arm() -> PlanarArm:
    """The paper's 3-DOF planar arm with unit links."""
    return PlanarArm()


@pytest.fixture(scope="session")
def paper_target():
    """The analysis of the paper's x_d (boxes and sink ranges), computed once."""
    from fttools.analysis.target import analyse_target

    return analyse_target(PlanarArm(), paper.XD)


@pytest.fixture(scope="session")
def unequal_target():
    """The analysis of :data:`UNEQUAL_XD` for the arm with :data:`UNEQUAL_LINKS`."""
    from fttools.analysis.target import analyse_target

    return analyse_target(PlanarArm(UNEQUAL_LINKS), UNEQUAL_XD)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


def link_lengths(min_joints: int = 2, max_joints: int = 5):
    """Link lengths between 0.2 and 2: ratios up to 10, enough to exercise unequal arms."""
    return st.integers(min_joints, max_joints).flatmap(
        lambda n: arrays(np.float64, n, elements=st.floats(0.2, 2.0))
    )


def angles(n: int):
    return arrays(np.float64, n, elements=st.floats(-np.pi, np.pi))


@st.composite
def arms_and_configurations(draw, min_joints: int = 2, max_joints: int = 5, task="position"):
    """A random arm and a random configuration of it."""
    links = draw(link_lengths(max(min_joints, 3 if task == "pose" else 2), max_joints))
    arm = PlanarArm(links, task=task)
    return arm, draw(angles(arm.n))


@st.composite
def well_conditioned(draw, min_joints: int = 3, max_joints: int = 5, min_ratio: float = 1e-3):
    """A redundant arm and a configuration whose Jacobian has σ_min/σ_max ≥ min_ratio."""
    from hypothesis import assume

    from fttools.model.inverse import singular_value_ratio

    arm, q = draw(arms_and_configurations(min_joints, max_joints))
    assume(float(singular_value_ratio(arm.jacob(q))) >= min_ratio)
    return arm, q


# ------------------------------------------------------- tasks of moves, written out plainly
# The pieces of a task of point-to-point moves (§V, :mod:`fttools.analysis.sequence`)
# from the public API only, for tests that recompute a task's measures by hand.


def trapezoid_weights(P):
    """The weights of P evenly spaced points of one move: (½, 1, …, 1, ½) / (P − 1)."""
    return np.r_[0.5, np.ones(P - 2), 0.5] / (P - 1)


def plain_healthy_task(arm, path, starts, P, require_regular=True, law=None):
    """The nominal moves, each from where the healthy arm arrived at the previous target.

    A move through a singularity fails the test, or with ``require_regular=False``
    makes the result ``None``.
    """
    moves, q = [], np.atleast_2d(starts)
    for x in path[1:]:
        nominal = healthy_motion(arm, q, np.broadcast_to(x, (len(q), 2)), n_points=P, law=law)
        if not require_regular and nominal.singular.any():
            return None
        assert not nominal.singular.any()
        moves.append(nominal.q)
        q = nominal.q[:, -1]
    return moves


def plain_reach(arm, path, moves):
    """Per move, point and joint: every remaining target in the failed arm's annulus (§III)."""
    out = []
    for j, qm in enumerate(moves, start=1):
        r = np.ones(qm.shape, dtype=bool)
        for i in range(arm.n):
            for x in path[j:]:
                r[..., i] &= target_reachable(arm, qm, x, i + 1)
        out.append(r)
    return out


def plain_chains(arm, path, moves, reach, law=None):
    """Per move, point and joint: the lock reaches every remaining target in turn.

    One plain simulation per lock and move, each move started where the failed arm came
    to rest at the previous target. Also returns the rest points, ``rest[j][m]`` the
    configurations (one per reachable lock of move ``j``, NaN after a miss) at ``x_m``.
    """
    ok, rest = [], []
    for j, (qm, r) in enumerate(zip(moves, reach, strict=True), start=1):
        c = np.zeros(qm.shape, dtype=bool)
        at = {}
        for i in range(arm.n):
            where = np.nonzero(r[..., i])
            q = qm[where].copy()
            good = np.ones(len(q), dtype=bool)
            for m in range(j, len(path)):
                rows = np.flatnonzero(good)
                res = simulate_motion(
                    arm, q[rows], path[m], failed=i + 1, law=law, unreachable="stop"
                )
                hit = res.outcome == Outcome.CORRECT
                good[rows[~hit]] = False
                q[rows[hit]] = res.q_final[hit]
                q[rows[~hit]] = np.nan
                at[i, m] = (where, q.copy())
            c[where[0], where[1], i] = good
        ok.append(c)
        rest.append(at)
    return ok, rest


def task_fractions(flags, shares, weights):
    """Per configuration and case (any joint, 1 … n): the weighted fraction, and all along."""
    cases = [np.concatenate([f.all(axis=-1, keepdims=True), f], axis=-1) for f in flags]
    fraction = sum(
        s[:, None] * np.einsum("mp,mpc->mc", w, f)
        for s, w, f in zip(shares.T, weights, cases, strict=True)
    )
    full = np.all([f.all(axis=1) for f in cases], axis=0)
    return fraction, full


def reachable_based(r_frac, r_full, c_frac, c_full):
    """Favg (or Tavg) and F100 relative to the reachable portion, §V, percent per case."""
    some = r_frac > 0
    ratio = np.where(some, c_frac / np.where(some, r_frac, 1.0), 0.0)
    with np.errstate(invalid="ignore"):  # no configuration reachable all along: NaN
        avg = 100 * (ratio * some).sum(axis=0) / some.sum(axis=0)
        full = 100 * (c_full & r_full).sum(axis=0) / r_full.sum(axis=0)
    return avg, full


def task_weights(path, moves, length):
    """The move shares (configurations, moves) and the point weights of each move, by hand."""
    C, P = moves[0].shape[:2]
    if length == "task":
        L = np.broadcast_to(np.linalg.norm(np.diff(path, axis=0), axis=-1), (C, len(moves)))
        point_weights = [np.tile(trapezoid_weights(P), (C, 1))] * len(moves)
        return L / L.sum(axis=-1, keepdims=True), point_weights
    shares, weights = [], []
    for qm in moves:
        seg = np.linalg.norm(np.diff(qm, axis=1), axis=-1)  # joint-space arc per step
        w = np.zeros((C, P))
        w[:, :-1] += seg / 2
        w[:, 1:] += seg / 2
        shares.append(seg.sum(axis=-1))
        weights.append(w / w.sum(axis=-1, keepdims=True))
    L = np.stack(shares, axis=-1)
    return L / L.sum(axis=-1, keepdims=True), weights


def plain_task_measures(arm, path, starts, P, length="task", law=None):
    """R and the truth T of a task (convergence relative to the reachable portion), by hand.

    Returns ``(measures, reach, ok)``: ``measures[name]`` per case (any joint, 1 … n) for
    ``Ravg``, ``R100``, ``Tavg``, ``T100`` in percent; the per-move reachability and
    chain flags of :func:`plain_reach` and :func:`plain_chains`.
    """
    moves = plain_healthy_task(arm, path, starts, P, law=law)
    reach = plain_reach(arm, path, moves)
    ok, _ = plain_chains(arm, path, moves, reach, law=law)
    shares, weights = task_weights(path, moves, length)
    r_frac, r_full = task_fractions(reach, shares, weights)
    truth = [r & c for r, c in zip(reach, ok, strict=True)]
    t_frac, t_full = task_fractions(truth, shares, weights)
    t_avg, t_100 = reachable_based(r_frac, r_full, t_frac, t_full)
    measures = {
        "Ravg": 100 * r_frac.mean(axis=0),
        "R100": 100 * r_full.mean(axis=0),
        "Tavg": t_avg,
        "T100": t_100,
    }
    return measures, reach, ok


def run_cli(capsys, *argv):
    """The command line in this process: ``(exit status, stdout, stderr)``.

    A usage error of the parser (``SystemExit``) counts as its exit status.
    """
    from fttools.cli import main

    try:
        status = main(list(argv))
    except SystemExit as exc:
        status = exc.code
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(status, out, err, *fragments):
    """Exit status 2, nothing on stdout, one line on stderr (no traceback, no warning)."""
    assert status == 2 and out == "", (status, out, err)
    assert err.count("\n") == 1 and "Traceback" not in err and "Warning" not in err, err
    for fragment in fragments:
        assert fragment in err, err


@pytest.fixture(scope="module")
def own_paper_target():
    """The reference's own analysis of the paper's x_d (fttools.reference)."""
    from fttools.reference import reference_target

    return reference_target(paper.LINKS, paper.XD)


@pytest.fixture(scope="module")
def own_unequal_target():
    """The reference's own analysis of the unequal arm's x_d."""
    from fttools.reference import reference_target

    return reference_target(UNEQUAL_LINKS, UNEQUAL_XD)


def load_tool(name: str):
    """The script ``tools/<name>.py`` as a module (the tools are scripts, not a package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
