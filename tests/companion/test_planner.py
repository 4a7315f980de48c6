"""Redline's floor-target approach against a vehicle that stops short, as ArduPilot does."""

from __future__ import annotations

import dataclasses
import math

import pytest

from companion.core.params import TrackingParams
from companion.core.planner import FloorTargetApproach
from companion.core.types import Telemetry

MARKER = (1.0, 0.5)
SHORT_M = 0.024  # ArduPilot SITL hovered this far short of the companion's setpoint


def fly(params: TrackingParams, seconds: float = 15.0) -> float:
    """Distance to the marker at the end; the vehicle moves at up to 0.3 m/s towards the
    setpoint, but never closer than SHORT_M to it."""
    approach, pos, vel, dt = FloorTargetApproach(params), (0.6, 0.2), (0.0, 0.0), 0.005
    for i in range(round(seconds / dt)):
        tel = Telemetry((pos[0], pos[1], -1.1), (vel[0], vel[1], 0.0), 0.0, False)
        sp = approach.target_ne(i * dt, tel, MARKER)
        dn, de = sp[0] - pos[0], sp[1] - pos[1]
        gap = math.hypot(dn, de)
        speed = min(0.3, max(gap - SHORT_M, 0.0))
        vel = (speed * dn / gap, speed * de / gap) if gap > 0 else (0.0, 0.0)
        pos = (pos[0] + vel[0] * dt, pos[1] + vel[1] * dt)
    return math.dist(pos, MARKER)


def test_the_integral_brings_a_vehicle_that_stops_short_onto_the_marker() -> None:
    assert fly(TrackingParams()) < 0.01  # inside the 1.7 cm the landing needs


def test_without_the_integral_it_would_hover_short() -> None:
    off = dataclasses.replace(TrackingParams(), marker_integral_per_s=0.0)
    assert fly(off) == pytest.approx(SHORT_M, abs=0.003)


def test_the_integral_is_bounded() -> None:
    params = TrackingParams()
    approach = FloorTargetApproach(params)
    tel = Telemetry((1.03, 0.5, -1.1), (0.0, 0.0, 0.0), 0.0, False)  # 3 cm short, for ever
    for i in range(20_000):
        sp = approach.target_ne(i * 0.005, tel, MARKER)
    assert math.dist(sp, MARKER) == pytest.approx(params.marker_integral_max_m, abs=1e-9)
