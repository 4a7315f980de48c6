"""Human names of MAVLink numbers, for logs and errors: flight modes (PX4, ArduPilot Copter),
MAV_RESULT and MAV_CMD."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from companion.adapters.vehicle_link import AutopilotKind

PX4_AUTO = 4  # PX4 main mode AUTO, whose sub-modes name it further
_PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
             7: "STABILIZED", 8: "RATTITUDE"}
_PX4_AUTO_SUB = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND",
                 8: "FOLLOW_TARGET", 9: "PRECLAND"}
_AP_COPTER = {0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER",
              6: "RTL", 7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 15: "AUTOTUNE",
              16: "POSHOLD", 17: "BRAKE", 18: "THROW", 20: "GUIDED_NOGPS", 21: "SMART_RTL"}


def mode_name(kind: AutopilotKind, custom_mode: int) -> str:
    """Human name of a HEARTBEAT ``custom_mode`` (e.g. "AUTO.LOITER", "GUIDED")."""
    if kind is AutopilotKind.ARDUPILOT:
        return _AP_COPTER.get(custom_mode, f"MODE{custom_mode}")
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    name = _PX4_MAIN.get(main, f"MAIN{main}")
    if main == PX4_AUTO:
        name += "." + _PX4_AUTO_SUB.get(sub, f"SUB{sub}")
    return name


def result_name(result: int) -> str:
    """MAV_RESULT name (e.g. "TEMPORARILY_REJECTED")."""
    entry = mavlink2.enums["MAV_RESULT"].get(result)
    return entry.name.removeprefix("MAV_RESULT_") if entry else f"RESULT {result}"


def command_name(command: int) -> str:
    """MAV_CMD name (e.g. "NAV_TAKEOFF")."""
    entry = mavlink2.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry else f"COMMAND {command}"
