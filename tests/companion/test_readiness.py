"""What the companion says it waits for before it arms (companion/adapters/readiness.py)."""

from __future__ import annotations

import logging

import pytest

from companion.adapters.readiness import (
    NO_HOME,
    NO_ORIGIN,
    NO_POSITION,
    ReadyReport,
    estimator_problem,
    waiting_for,
)
from companion.adapters.vehicle_state import VehicleState

_GOOD = 0x033F  # attitude, velocities, relative and absolute position, predictions
_BOOTING = 0x0081  # attitude only, constant-position mode


def _ready_state() -> VehicleState:
    state = VehicleState(position=(0.0,) * 6, yaw_rad=0.0, home=True, origin=True)
    state.estimator = ("EKF_STATUS_REPORT", _GOOD)
    return state


def test_a_vehicle_with_position_attitude_home_and_good_flags_is_ready() -> None:
    assert waiting_for(_ready_state(), origin_reported=True) == []
    assert estimator_problem(_GOOD) is None
    assert estimator_problem(0x0009) is None  # attitude and a relative position suffice
    assert estimator_problem(0x0000) == "no attitude, no horizontal position"


def test_a_booting_ardupilot_says_origin_then_flags_then_position() -> None:
    state = VehicleState(yaw_rad=0.0)
    state.estimator = ("EKF_STATUS_REPORT", _BOOTING)
    reasons = waiting_for(state, origin_reported=True)
    assert reasons[0] == NO_ORIGIN
    assert reasons[1].startswith("position not valid (EKF_STATUS_REPORT flags 0x0081: "
                                 "constant-position mode")
    assert reasons[2:] == [NO_POSITION, NO_HOME]
    state.origin = True
    assert NO_ORIGIN not in waiting_for(state, origin_reported=True)


def test_flags_that_lose_the_position_keep_a_vehicle_with_a_position_waiting() -> None:
    state = _ready_state()
    state.estimator = ("ESTIMATOR_STATUS", _GOOD & ~0x18)  # no horizontal position
    assert waiting_for(state, origin_reported=False) == [
        "position not valid (ESTIMATOR_STATUS flags 0x0327: no horizontal position)"]


def test_without_an_origin_report_no_origin_is_asked_for() -> None:
    assert waiting_for(VehicleState(yaw_rad=0.0, home=True), origin_reported=False) == [
        NO_POSITION]


def test_mavsdk_health_says_why_there_is_no_position() -> None:
    state = VehicleState(yaw_rad=0.0, home=True, local_position_ok=False)
    assert waiting_for(state, origin_reported=False)[0] == (
        "position not valid (MAVSDK health: local position not OK)")


def test_the_report_logs_each_change_once_and_the_end_of_the_wait(
        caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, "companion.adapters.readiness")
    report = ReadyReport("ArduPilot")
    for reasons, t in (([NO_ORIGIN], 0.0), ([NO_ORIGIN], 1.0), ([NO_POSITION], 2.0),
                       ([], 3.0)):
        report.update(reasons, t)
    report.ready(3.0)
    assert [r.getMessage() for r in caplog.records] == [
        f"waiting for ArduPilot (0 s so far): {NO_ORIGIN}",
        f"waiting for ArduPilot (2 s so far): {NO_POSITION}",
        "ArduPilot ready after 3.0 s"]


def test_a_vehicle_ready_at_once_says_nothing(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, "companion.adapters.readiness")
    report = ReadyReport("PX4")
    report.update([], 0.0)
    report.ready(0.0)
    assert caplog.records == []
