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
    loaded = set(eval(done.stdout))
    assert not loaded & {"numba", "matplotlib", "scipy", "control", "numpy"}, loaded & {
        "numba", "matplotlib", "scipy", "control"}  # fmt: skip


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
