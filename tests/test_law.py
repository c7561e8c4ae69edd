"""The control law as a value (fttools.model.law) and settings that compare by value."""

import numpy as np
import pytest

from fttools import ControlLaw
from fttools.analysis.settings import SweepSettings
from fttools.model.law import as_control_law


def test_laws_compare_and_hash_by_value():
    assert ControlLaw() == ControlLaw() and hash(ControlLaw()) == hash(ControlLaw())
    a = ControlLaw(gain=2.0, max_speed=0.5, weight=[1.0, 2.0, 3.0])
    b = ControlLaw(gain=2, max_speed=0.5, weight=np.diag([1.0, 2.0, 3.0]))
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1


@pytest.mark.parametrize(
    "other",
    [
        ControlLaw(gain=2.0),
        ControlLaw(max_speed=1.0),
        ControlLaw(weight=[1.0, 1.0, 2.0]),
        ControlLaw(weight=np.eye(3)),  # W = I is the pseudoinverse, but not the same law object
    ],
)
def test_laws_that_differ(other):
    assert ControlLaw() != other
    assert ControlLaw(weight=[1.0, 1.0, 1.0]) != ControlLaw(weight=[1.0, 1.0, 2.0])


def test_law_round_trip_and_coercion():
    law = ControlLaw(gain=3.0, max_speed=0.2, weight=[1.0, 5.0, 5.0])
    assert ControlLaw.from_dict(law.to_dict()) == law
    assert as_control_law(None) == ControlLaw() and as_control_law(law) is law
    assert ControlLaw() != "ControlLaw()"
    with pytest.raises(TypeError, match="law must be a ControlLaw"):
        as_control_law({"gain": 1.0})


def test_settings_compare_by_value():
    assert SweepSettings() == SweepSettings()  # NaN empty values included
    assert hash(SweepSettings()) == hash(SweepSettings())
    assert SweepSettings(configs=8) != SweepSettings()
    assert SweepSettings(law=ControlLaw(gain=2.0)) != SweepSettings()
    assert SweepSettings(empty_value=0.0) != SweepSettings()
    s = SweepSettings(configs=5, law=ControlLaw(weight=[1.0, 2.0, 3.0]), empty_value=-1.0)
    assert SweepSettings.from_dict(s.to_dict()) == s


@pytest.mark.parametrize("field", ["gain", "max_speed"])
@pytest.mark.parametrize("value", [1e300, 1e101, 1e-101, 1e-300])
def test_rates_beyond_what_the_integration_can_hold_are_refused(field, value):
    # The gain and the cap only rescale time; beyond 1e±100 the integration overflows.
    with pytest.raises(ValueError, match=r"between 1e-100 and 1e\+100"):
        ControlLaw(**{field: value})


@pytest.mark.parametrize("value", [1e100, 1e-100])
def test_the_bounds_of_the_rates_are_accepted(value):
    import fttools as ft

    law = ControlLaw(gain=value, max_speed=value)
    assert law.gain == law.max_speed == value
    result = ft.simulate_motion(ft.PlanarArm(), np.radians([0.0, 90.0, 45.0]), [1.5, 1.5],
                                failed=3, law=law)  # fmt: skip
    assert result.outcome == ft.Outcome.CORRECT and np.isfinite(result.time)
