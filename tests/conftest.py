"""Shared fixtures and hypothesis strategies."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from fttools import PlanarArm, paper

# Numerical property tests: no per-example deadline (timings vary on CI), a
# fixed derandomised profile so a failure reproduces.
settings.register_profile(
    "fttools",
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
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
