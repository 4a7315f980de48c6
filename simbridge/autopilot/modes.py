"""The autopilot's flight modes, and the MAVLink numberings it answers and reports in (landed
state, command result, STATUSTEXT severity)."""

from __future__ import annotations

import enum


class FlightMode(enum.Enum):
    """What the autopilot flies. OFFBOARD follows external position targets (PX4 OFFBOARD,
    ArduPilot GUIDED)."""

    HOLD = "hold"
    TAKEOFF = "takeoff"
    OFFBOARD = "offboard"
    LAND = "land"


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE numbering."""

    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class CommandResult(enum.IntEnum):
    """MAV_RESULT numbering."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class Severity(enum.IntEnum):
    """MAV_SEVERITY numbering (STATUSTEXT)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7
