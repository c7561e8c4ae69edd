"""The public API: the package's curated names and each layer's facade (issue 25)."""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import fttools as ft

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import write_facades

LAYERS = sorted(write_facades.LAYERS)


def test_the_layer_facades_are_up_to_date():
    assert write_facades.main(check=True) == 0


@pytest.mark.parametrize("layer", LAYERS)
def test_every_name_of_a_facade_resolves(layer):
    package = importlib.import_module(f"fttools.{layer}")
    for name in package.__all__:
        assert getattr(package, name) is not None, name


def test_every_top_level_name_resolves_and_is_defined_where_the_table_says():
    for name in ft.__all__:
        value = getattr(ft, name)
        module = getattr(value, "__module__", None)
        if module is not None and not isinstance(value, type(ft)):
            assert module.startswith("fttools"), (name, module)


def test_no_tolerance_constant_is_public_api():
    """Tolerances stay attributes of their modules, out of every ``__all__``."""
    for layer in LAYERS:
        for name in importlib.import_module(f"fttools.{layer}").__all__:
            assert not name.isupper(), f"fttools.{layer}.{name}"
    assert not [n for n in ft.__all__ if n.isupper()]


def test_the_section_v_entry_points_are_top_level():
    for name in (
        "sweep",
        "SweepSettings",
        "analyse_target",
        "initial_sweep",
        "truth_sweep",
        "analyse_sequence",
        "RunOptions",
        "Outcome",
        "paper",
        "UnreachableTargetError",
    ):
        assert name in ft.__all__, name  # fmt: skip


def test_import_fttools_is_light():
    """``import fttools`` loads no numba, matplotlib, scipy or python-control."""
    done = subprocess.run(
        [sys.executable, "-c", "import sys, fttools; print(sorted(sys.modules))"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    heavy = {"numba", "matplotlib", "scipy", "control", "numpy"} & set(eval(done.stdout))
    assert not heavy, heavy


@pytest.mark.parametrize(
    ("old", "new"),
    [("fttools.workspace", "sweep"), ("fttools.motion", "simulate_motion"),
     ("fttools.selfmotion", "bounding_boxes"), ("fttools.compiled", None)],
)  # fmt: skip
def test_old_module_paths_import_with_a_warning(old, new):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=rf"{old} is deprecated and goes away"):
        module = importlib.import_module(old)
    if new is not None:
        assert getattr(module, new) is getattr(ft, new)


def test_old_submodule_attributes_warn():
    with pytest.warns(DeprecationWarning, match="fttools.stationary is deprecated"):
        assert ft.stationary is ft.theory.stationary


def test_new_paths_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        assert ft.theory.stationary.rest_configurations is ft.rest_configurations


def test_renamed_functions_warn_and_work():
    with pytest.warns(DeprecationWarning, match="use fttools.theory.sinks.analyse_sinks"):
        assert ft.sink_analysis is ft.analyse_sinks
    with pytest.warns(DeprecationWarning, match="use fttools.analysis.sequence.analyse_sequence"):
        assert ft.sequence_analysis is ft.analyse_sequence
    from fttools.theory.sinks import sink_analysis  # the module's old name: warns when called

    with pytest.warns(DeprecationWarning, match="sink_analysis is deprecated"):
        old = sink_analysis(ft.PlanarArm(), ft.paper.XD, joint=1)
    assert old.sink_range == ft.analyse_sinks(ft.PlanarArm(), ft.paper.XD, joint=1).sink_range


def test_points_is_n_points_for_one_release():
    with pytest.warns(DeprecationWarning, match=r"SweepSettings\(points=...\) is deprecated"):
        old = ft.SweepSettings(configs=4, points=7)
    assert old == ft.SweepSettings(configs=4, n_points=7)
    with pytest.warns(DeprecationWarning, match="SweepSettings.points is deprecated"):
        assert old.points == 7
    with pytest.raises(TypeError, match="both 'points' and its new name 'n_points'"):
        ft.SweepSettings(points=7, n_points=7)
    # The files and the command line keep the name points.
    assert old.to_dict()["points"] == 7
    assert ft.SweepSettings.from_dict(old.to_dict()) == old


def test_the_law_by_position_warns_and_works():
    from fttools.theory import velocity_field

    law = ft.ControlLaw(gain=2.0)
    q = [0.1, 0.8, 0.3]
    with pytest.warns(DeprecationWarning, match="passing law to velocity_field by position"):
        old = velocity_field(ft.PlanarArm(), q, ft.paper.XD, 1, law)
    new = velocity_field(ft.PlanarArm(), q, ft.paper.XD, 1, law=law)
    assert (old == new).all()
    with pytest.raises(TypeError, match="positional arguments"):
        velocity_field(ft.PlanarArm(), q, ft.paper.XD, 1, law, "extra")


def test_singular_rcond_is_rcond_for_one_release():
    with pytest.warns(DeprecationWarning, match="the keyword 'singular_rcond'"):
        old = ft.MotionOptions(singular_rcond=1e-3)
    assert old == ft.MotionOptions(rcond=1e-3)
    with pytest.warns(DeprecationWarning, match="MotionOptions.singular_rcond is deprecated"):
        assert old.singular_rcond == 1e-3
    with pytest.warns(DeprecationWarning, match="'singular_rcond' of healthy_motion"):
        ft.healthy_motion(ft.PlanarArm(), [0.3, 0.6, -0.4], ft.paper.XD, singular_rcond=1e-4)
