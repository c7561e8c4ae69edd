"""Rough edges of the library as a user meets them (issue 26, item 19).

Each test names what a user sees: a repr that shows what an object is and stays
short, and errors that name the user's own argument, path or keyword.
"""

from __future__ import annotations

import numpy as np
import pytest

from fttools import ControlLaw, PlanarArm, paper, simulate_motion
from fttools.analysis.grid import workspace_grid
from fttools.analysis.initial import initial_sweep
from fttools.analysis.sweep import SweepResult, sweep
from fttools.analysis.truth import TruthResult, truth_sweep
from fttools.theory.stationary_manifolds import require_off_base

ARM = PlanarArm(paper.LINKS)
SMALL = {"configs": 2, "n_points": 5}


# ------------------------------------------------------------ 1. ControlLaw's repr
@pytest.mark.parametrize(
    "law, text",
    [
        (ControlLaw(), "ControlLaw(gain=1.0, max_speed=None)"),
        (ControlLaw(gain=2.0, max_speed=0.5), "ControlLaw(gain=2.0, max_speed=0.5)"),
        (
            ControlLaw(gain=2.0, weight=[1.0, 2.0, 4.0]),
            "ControlLaw(gain=2.0, max_speed=None, weight=[1.0, 2.0, 4.0])",
        ),
        (
            ControlLaw(weight=np.diag([1.0, 2.0, 4.0])),  # a diagonal matrix: its diagonal
            "ControlLaw(gain=1.0, max_speed=None, weight=[1.0, 2.0, 4.0])",
        ),
        (
            ControlLaw(weight=[[2.0, 1.0], [1.0, 2.0]]),
            "ControlLaw(gain=1.0, max_speed=None, weight=[[2.0, 1.0], [1.0, 2.0]])",
        ),
    ],
)
def test_the_repr_of_a_law_shows_its_weight_and_evaluates_to_it(law, text):
    assert repr(law) == text
    assert eval(repr(law), {"ControlLaw": ControlLaw}) == law


def test_laws_that_differ_only_in_weight_have_different_reprs():
    assert repr(ControlLaw(weight=[1.0, 1.0, 2.0])) != repr(ControlLaw(weight=[1.0, 1.0, 1.0]))
    assert repr(ControlLaw(weight=np.eye(3))) != repr(ControlLaw())


# ------------------------------------------------------- 2. short reprs of results
#: What a summary of a result may take, whatever its grid: a few lines of a terminal.
REPR_LIMIT = 600


@pytest.fixture(scope="module", params=[6, 10], ids=lambda size: f"grid{size}")
def grid_size(request):
    return request.param


@pytest.mark.parametrize("analysis", [sweep, truth_sweep], ids=["sweep", "truth"])
def test_the_repr_of_a_grid_result_is_a_short_summary(analysis, grid_size):
    result = analysis(ARM, paper.XD, grid=grid_size, **SMALL)
    assert isinstance(result, (SweepResult, TruthResult))
    text = repr(result)
    assert len(text) <= REPR_LIMIT, (len(text), text)
    assert "\n" not in text
    assert text.startswith(f"<{type(result).__name__} ")
    assert "links=[1.0, 1.0, 1.0]" in text and "x_d=[1.5, 1.5]" in text
    assert f"grid={grid_size}x{grid_size}" in text and f"{len(result)} samples" in text
    assert "configs=2" in text and "n_points=5" in text
    ravg = result.means()["any"]["Ravg"]
    assert f"Ravg={ravg:.3g}" in text


def test_the_repr_of_an_initial_sweep_names_its_initial_position():
    grid = workspace_grid(ARM, 12).subset([10, 40, 60])
    result = initial_sweep(ARM, [1.0, 0.5], grid=grid, **SMALL)
    text = repr(result)
    assert text.startswith("<InitialSweepResult ") and len(text) <= REPR_LIMIT
    assert "x_i=[1.0, 0.5]" in text and "x_d=" not in text


def test_a_repr_shows_the_settings_that_differ_from_the_defaults():
    grid = workspace_grid(ARM, 12).subset([10, 20])
    law = ControlLaw(gain=2.0, weight=[1.0, 2.0, 2.0])
    text = repr(sweep(ARM, paper.XD, grid=grid, reachability="box", law=law, **SMALL))
    assert "reachability='box'" in text and "weight=[1.0, 2.0, 2.0]" in text
    assert "length=" not in text  # a default is not repeated
    assert len(text) <= REPR_LIMIT


# --------------------------------------------------------- 3. a missing result file
@pytest.mark.parametrize("result_type", [SweepResult, TruthResult])
def test_loading_a_missing_file_says_it_does_not_exist(tmp_path, result_type):
    path = tmp_path / "nowhere" / "sweep.npz"
    with pytest.raises(FileNotFoundError, match="does not exist") as info:
        result_type.load(path)
    assert str(path) in str(info.value)
    assert "corrupt" not in str(info.value)
    # Still the ValueError it was: code that catches a bad result file catches this too.
    assert isinstance(info.value, ValueError)


def test_loading_a_directory_is_still_refused_as_no_result_file(tmp_path):
    with pytest.raises(ValueError, match="not a result file"):
        SweepResult.load(tmp_path)


# ------------------------------------------------------ 4. an unwritable destination
@pytest.fixture(scope="module")
def small_result():
    return sweep(ARM, paper.XD, grid=workspace_grid(ARM, 12).subset([10, 20]), **SMALL)


@pytest.mark.parametrize("where", ["/proc/x.npz", "/proc/fttools-nowhere/x.npz"])
def test_saving_to_an_unwritable_place_names_the_destination(small_result, where):
    with pytest.raises(OSError) as info:
        small_result.save(where)
    message = str(info.value)
    assert where in message, message
    assert ".tmp" not in message, message


def test_saving_into_a_read_only_directory_names_the_destination(small_result, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if (locked / "probe").exists() or _writable(locked):
            pytest.skip("running as a user who may write anywhere")
        with pytest.raises(PermissionError) as info:
            small_result.save(locked / "x.npz")
    finally:
        locked.chmod(0o700)
    assert str(locked / "x.npz") in str(info.value) and ".tmp" not in str(info.value)
    assert list(locked.iterdir()) == []


def _writable(directory) -> bool:
    try:
        (directory / "probe").touch()
    except OSError:
        return False
    (directory / "probe").unlink()
    return True


# ------------------------------------------------------------ 5. a misspelt keyword
@pytest.mark.parametrize(
    "call, name",
    [
        (lambda **kw: sweep(ARM, paper.XD, grid=6, **kw), "sweep"),
        (lambda **kw: truth_sweep(ARM, paper.XD, grid=6, **kw), "truth_sweep"),
        (lambda **kw: initial_sweep(ARM, [1.0, 0.5], grid=6, **kw), "initial_sweep"),
    ],
)
def test_a_misspelt_keyword_names_the_function_and_the_valid_keywords(call, name):
    with pytest.raises(TypeError) as info:
        call(confgs=4)
    message = str(info.value)
    assert message.startswith(f"{name}() got an unexpected keyword argument 'confgs'"), message
    assert "SweepSettings" not in message and "__init__" not in message
    assert "did you mean 'configs'?" in message
    # The valid keywords: the function's own, the settings' fields and the run options'.
    for keyword in ("grid", "settings", "run", "configs", "n_points", "law", "workers", "cache"):
        assert keyword in message, (keyword, message)


def test_a_misspelt_keyword_offers_only_what_the_function_takes():
    """analyse_sequence refuses a time budget: its keyword list must not offer one."""
    from fttools.analysis.sequence import analyse_sequence

    with pytest.raises(TypeError) as info:
        analyse_sequence(ARM, [[1.5, 1.5], [-0.5, 1.8]], confgs=4)
    message = str(info.value)
    assert message.startswith("analyse_sequence() got an unexpected keyword argument 'confgs'")
    assert "configs" in message and "arrival_tol" in message
    assert "time_budget" not in message, message


def test_a_misspelt_keyword_beside_settings_is_still_a_misspelt_keyword():
    from fttools.analysis.settings import SweepSettings

    with pytest.raises(TypeError, match=r"^sweep\(\) got an unexpected keyword argument 'confgs'"):
        sweep(ARM, paper.XD, grid=6, settings=SweepSettings(), confgs=4)
    # A real field beside settings is the clash it always was.
    with pytest.raises(ValueError, match=r"not both \(configs\)"):
        sweep(ARM, paper.XD, grid=6, settings=SweepSettings(), configs=4)


def test_the_deprecated_points_keyword_is_still_accepted():
    grid = workspace_grid(ARM, 12).subset([10])
    with pytest.warns(DeprecationWarning, match="n_points"):
        result = sweep(ARM, paper.XD, grid=grid, configs=2, points=5)
    assert result.settings.n_points == 5


# -------------------------------------------------------------- 6. links of no arm
@pytest.mark.parametrize("links", [None, "abc", [1.0, "a", 1.0], {"a": 1.0}, object()])
def test_links_that_are_no_numbers_say_what_links_must_be(links):
    with pytest.raises(ValueError, match="links must be a sequence of positive finite numbers"):
        PlanarArm(links)
    with pytest.raises(ValueError) as info:
        PlanarArm(links)
    assert "NaN" not in str(info.value) and repr(links) in str(info.value)


def test_links_with_nan_still_say_nan():
    with pytest.raises(ValueError, match=r"^links contains NaN"):
        PlanarArm([1.0, np.nan, 1.0])


# ---------------------------------------------------------- 7. x_d at the arm's base
def _base_message(arm, xd) -> str:
    with pytest.raises(ValueError) as info:
        require_off_base(arm, xd)
    return str(info.value)


@pytest.mark.parametrize("failed", [(), 1, 2, 3])
def test_simulate_motion_refuses_a_target_at_the_base_as_the_cli_does(failed):
    arm = PlanarArm()
    with pytest.raises(ValueError) as info:
        simulate_motion(arm, [0.3, 1.0, 0.5], [0.0, 0.0], failed=failed)
    assert str(info.value) == _base_message(arm, [0.0, 0.0])
    assert "base of the arm" in str(info.value)


def test_simulate_motion_refuses_a_batch_with_one_target_at_the_base():
    arm = PlanarArm()
    xd = [[1.5, 1.5], [1e-6, 0.0], [0.5, 0.2]]
    with pytest.raises(ValueError, match=r"x_d = \[1e-06, 0.0\] is at the base of the arm"):
        simulate_motion(arm, [0.3, 1.0, 0.5], xd, failed=2)
    with pytest.raises(ValueError, match="base of the arm"):
        require_off_base(arm, xd)  # the helper checks every row of a batch


def test_simulate_motion_still_takes_targets_off_the_base():
    arm = PlanarArm()
    res = simulate_motion(arm, [0.3, 1.0, 0.5], [[1.5, 1.5], [0.5, 0.2]], failed=())
    assert res.outcome.shape == (2,)
