"""Input checks (fttools.util.validation): one meaning of "an integer" and "a choice" everywhere."""

import numpy as np
import pytest

from fttools import PlanarArm, healthy_motion, paper, simulate_motion
from fttools.analysis.chunked import RunOptions, process_pool
from fttools.analysis.grid import workspace_grid
from fttools.analysis.settings import SweepSettings
from fttools.theory.manifolds import self_motion_manifolds
from fttools.theory.sampling import self_motion_samples
from fttools.theory.sinks import analyse_sinks
from fttools.util.validation import as_choice, as_int, as_real, as_unit_fraction

Q0 = np.radians([10.0, 70.0, 40.0])


@pytest.mark.parametrize("value", [3, np.int64(3), np.int32(3)])
def test_as_int_accepts_integers(value):
    assert as_int(value, "n", minimum=1) == 3 and type(as_int(value, "n")) is int


@pytest.mark.parametrize("value", [3.0, 2.5, True, np.bool_(True), "3", None, np.float64(3.0)])
def test_as_int_refuses_everything_else(value):
    with pytest.raises(ValueError, match="n must be an integer"):
        as_int(value, "n")


def test_as_int_names_the_bound():
    with pytest.raises(ValueError, match=r"points must be an integer >= 2, got 1"):
        as_int(1, "points", minimum=2)


def test_as_choice():
    assert as_choice("box", "reachability", ("joint", "box")) == "box"
    for bad in ("Box", 1, None):
        with pytest.raises(ValueError, match="reachability must be one of 'joint', 'box'"):
            as_choice(bad, "reachability", ("joint", "box"))


def test_as_real_and_unit_fraction():
    assert np.isnan(as_real(float("nan"), "v")) and as_real(np.float32(0.5), "v") == 0.5
    for bad in (True, "1", None, 1j):
        with pytest.raises(ValueError, match="v must be"):
            as_real(bad, "v")
    assert as_unit_fraction(0, "b") == 0.0
    for bad in (-0.1, 1.0, float("nan"), True, "0.1"):
        with pytest.raises(ValueError, match=r"b must be a number in \[0, 1\)"):
            as_unit_fraction(bad, "b")


# Every site that takes a count refuses 3.0 and True alike (they used to differ).
SITES = {
    "healthy_motion n_points": lambda v: healthy_motion(PlanarArm(), Q0, paper.XD, n_points=v),
    "simulate_motion max_steps": lambda v: simulate_motion(PlanarArm(), Q0, paper.XD, max_steps=v),
    "self_motion_manifolds n_points": lambda v: self_motion_manifolds(
        PlanarArm(), paper.XD, n_points=v
    ),
    "self_motion_samples": lambda v: self_motion_samples(PlanarArm(), paper.XD, v),
    "workspace_grid size": lambda v: workspace_grid(PlanarArm(), v),
    "SweepSettings configs": lambda v: SweepSettings(configs=v),
    "SweepSettings points": lambda v: SweepSettings(n_points=v),
    "workers": lambda v: RunOptions(workers=v),
    "chunk_size": lambda v: RunOptions(chunk_size=v),
    "process_pool": process_pool,
}


@pytest.mark.parametrize("site", sorted(SITES))
@pytest.mark.parametrize("value", [3.0, True])
def test_every_count_has_one_meaning(site, value):
    with pytest.raises(ValueError, match="must be an integer"):
        SITES[site](value)


@pytest.mark.parametrize("band", [1.5, True, "0.1"])
def test_zero_band_has_one_meaning(band):
    for make in (lambda: SweepSettings(zero_band=band), lambda: analyse_sinks(
        PlanarArm(), paper.XD, 1, zero_band=band
    )):  # fmt: skip
        with pytest.raises(ValueError, match=r"zero_band must be a number in \[0, 1\)"):
            make()


def test_as_angles_refuses_angles_beyond_ten_thousand_turns():
    from fttools.util.validation import MAX_ANGLE, as_angles

    np.testing.assert_array_equal(as_angles([MAX_ANGLE, -MAX_ANGLE], "q"), [MAX_ANGLE, -MAX_ANGLE])
    with pytest.raises(ValueError, match=r"q: -1e\+20 rad is beyond ±6.3e\+04 rad"):
        as_angles([[0.0, -1e20]], "q")
    with pytest.raises(ValueError, match=r"--q0: 1e\+07 degrees .*ten thousand turns"):
        as_angles([1e7, 0.0], "--q0", degrees=True)
    assert as_angles(3.6e6, "q0", degrees=True) == 3.6e6
    with pytest.raises(ValueError, match="NaN"):
        as_angles([np.nan], "q")
