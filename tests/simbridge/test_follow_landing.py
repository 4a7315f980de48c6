"""The bridge's touch-down and landing error (simbridge/follow/landing.py)."""

from __future__ import annotations

import pytest

from simbridge.follow.landing import TouchdownWatch


def test_the_first_touch_down_after_a_flight_gives_the_landing_error() -> None:
    watch = TouchdownWatch((0.6, 0.75))
    assert watch.add((0.0, 0.0, -0.02), "SIM_STATE") is None  # on the floor before take-off
    assert watch.add((0.3, 0.0, -1.1), "SIM_STATE") is None
    error = watch.add((0.63, 0.71, -0.05), "SIM_STATE")
    assert error == pytest.approx(0.05)
    assert watch.add((0.63, 0.71, -0.0), "SIM_STATE") is None  # said once
    assert watch.as_dict() == {"landing_error_m": pytest.approx(0.05),
                               "touchdown_ne_m": (0.63, 0.71), "judged_on": "SIM_STATE",
                               "airborne": True}


def test_a_vehicle_that_never_flew_has_no_landing() -> None:
    watch = TouchdownWatch((0.6, 0.75))
    for down in (0.0, -0.2, -0.01):
        assert watch.add((0.0, 0.0, down), "LOCAL_POSITION_NED") is None
    assert watch.landing_error_m is None and watch.as_dict()["airborne"] is False
