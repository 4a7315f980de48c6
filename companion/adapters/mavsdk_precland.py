"""The MAVSDK driver's precision landing (docs/mavlink.md, "Precision landing").

MAVSDK's plugins have no LANDING_TARGET and no precision-land action (Action lands, Offboard
and Telemetry neither send nor name it), so both go through MavlinkDirect, MAVSDK 4's raw
MAVLink plugin (``mavsdk.plugins.mavlink_direct``): LANDING_TARGET as a message, PX4's
AUTO.PRECLAND as a DO_SET_MODE COMMAND_LONG, whose COMMAND_ACK MavlinkDirect waits for and
resends. ArduPilot's PLND_ENABLED / PLND_TYPE are read with the Param plugin; its LAND is
Action's land (NAV_LAND), which lands in precision once they are set.
"""

from __future__ import annotations

import json
import logging
from typing import Any

from companion.adapters.landing_target import VISION_FIDUCIAL, LandingTarget
from companion.adapters.vehicle_link import CommandRefused

log = logging.getLogger(__name__)

COMPANION_COMPID = 195  # MAVSDK as a companion computer
DO_SET_MODE, CUSTOM_MODE_ENABLED, PX4_AUTO, PX4_SUB_PRECLAND = 176, 1, 4, 9
_RESULTS = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED"}


def send_landing_target(direct: Any, sysid: int, t: LandingTarget) -> None:
    """One LANDING_TARGET through MavlinkDirect (broadcast, as a sensor's message)."""
    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    fields = {"time_usec": t.time_usec, "target_num": 0, "frame": t.frame,
              "angle_x": t.angle_x_rad, "angle_y": t.angle_y_rad, "distance": t.distance_m,
              "size_x": 0.0, "size_y": 0.0, "x": t.x_m, "y": t.y_m, "z": t.z_m,
              "q": [1.0, 0.0, 0.0, 0.0], "type": VISION_FIDUCIAL,
              "position_valid": t.position_valid}
    try:
        direct.send_message(MavlinkMessage("LANDING_TARGET", sysid, COMPANION_COMPID, 0, 0,
                                           json.dumps(fields)))
    except Exception as exc:  # MAVSDK refuses while it has no system: the link check says
        log.debug("LANDING_TARGET not sent: %s", exc)


def px4_precision_land(direct: Any, sysid: int) -> None:
    """DO_SET_MODE AUTO.PRECLAND; :class:`CommandRefused` unless ACCEPTED."""
    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    fields = {"target_system": sysid, "target_component": 1, "command": DO_SET_MODE,
              "confirmation": 0, "param1": CUSTOM_MODE_ENABLED, "param2": PX4_AUTO,
              "param3": PX4_SUB_PRECLAND, "param4": 0, "param5": 0, "param6": 0, "param7": 0}
    try:
        ack = direct.send_command(MavlinkMessage("COMMAND_LONG", sysid, COMPANION_COMPID, sysid,
                                                 1, json.dumps(fields)))
    except Exception as exc:
        raise CommandRefused("DO_SET_MODE AUTO.PRECLAND", f"no COMMAND_ACK ({exc})") from None
    result = int(json.loads(ack.fields_json).get("result", -1))
    if result != 0:
        raise CommandRefused("DO_SET_MODE AUTO.PRECLAND", _RESULTS.get(result, str(result)))


def check_ardupilot_plnd(param: Any) -> None:
    """:class:`CommandRefused` unless PLND_ENABLED and PLND_TYPE are both 1."""
    for name in ("PLND_ENABLED", "PLND_TYPE"):
        value: object
        try:
            value = int(param.get_param_int(name))
        except Exception:
            try:  # a stack that reports it as a float
                value = round(float(param.get_param_float(name)))
            except Exception as exc:
                value = f"unreadable ({exc})"
        if value != 1:
            raise CommandRefused("precision landing", f"{name} is {value}, not 1 (set "
                                 "PLND_ENABLED 1 and PLND_TYPE 1, then reboot the autopilot)")
