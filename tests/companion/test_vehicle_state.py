"""The links' vehicle state: a sample with a NaN or an infinity never becomes telemetry."""

from __future__ import annotations

import math

import pytest

from companion.adapters.vehicle_state import VehicleState

GOOD = (1.0, 2.0, -1.1, 0.1, 0.0, 0.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_position_that_is_not_finite_is_dropped_and_counted(bad: float) -> None:
    state = VehicleState()
    state.set_attitude(0.0, 0.0, 0.5)
    assert not state.set_position((bad, *GOOD[1:]), 1.0)
    assert state.sample(landed=False) is None  # nothing finite yet: not ready
    assert state.set_position(GOOD, 2.0)
    assert not state.set_position((*GOOD[:4], bad, 0.0), 3.0)
    sample = state.sample(landed=False)
    assert sample is not None and sample.t_s == 2.0  # the last finite one, going stale
    assert sample.telemetry.position_ned_m == GOOD[:3]
    assert state.not_finite == 2


def test_an_attitude_that_is_not_finite_is_dropped() -> None:
    state = VehicleState()
    state.set_position(GOOD, 0.0)
    state.set_attitude(0.0, 0.0, math.inf)
    assert state.sample(landed=False) is None  # no yaw yet
    state.set_attitude(0.1, -0.1, 0.5)
    state.set_attitude(math.nan, 0.0, 0.7)
    sample = state.sample(landed=False)
    assert sample is not None
    assert (sample.telemetry.roll_rad, sample.telemetry.pitch_rad) == (0.1, -0.1)
    assert sample.telemetry.yaw_rad == 0.5
    assert state.not_finite == 2
