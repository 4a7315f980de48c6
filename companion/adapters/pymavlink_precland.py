"""The pymavlink driver's precision landing (docs/mavlink.md, "Precision landing"): LANDING_TARGET
on the wire, and ArduPilot's PLND_ENABLED / PLND_TYPE read before LAND is asked to use it.

PX4 needs nothing set: AUTO.PRECLAND (DO_SET_MODE main 4, sub 9) is its precision landing.
ArduPilot lands in precision only with PLND_ENABLED = 1 and PLND_TYPE = 1 (MAVLink), and
PLND_TYPE takes effect at boot; so the companion reads them (PARAM_REQUEST_READ) and, when they
are not set, refuses the hand-over rather than changing the vehicle's parameters.
"""

from __future__ import annotations

import time

from companion.adapters.landing_target import VISION_FIDUCIAL, landing_target
from companion.adapters.pymavlink_connection import PymavlinkConnection
from companion.adapters.vehicle_link import AutopilotKind, CommandRefused
from companion.core.types import Telemetry

PX4_SUB_PRECLAND = 9  # AUTO.PRECLAND
PLND_NEEDED = {"PLND_ENABLED": 1.0, "PLND_TYPE": 1.0}  # ArduPilot: precision landing on MAVLink


def send_landing_target(mavlink: PymavlinkConnection, marker_ne: tuple[float, float],
                        telemetry: Telemetry, time_usec: int) -> None:
    """The marker on the floor as one LANDING_TARGET in the vehicle's form (it carries no
    target address: a sensor's message)."""
    t = landing_target(mavlink.kind or AutopilotKind.PX4, marker_ne, telemetry, time_usec)
    if not t.is_finite():
        return
    mavlink.send(mavlink.mav.landing_target_encode(
        t.time_usec, 0, t.frame, t.angle_x_rad, t.angle_y_rad, t.distance_m, 0.0, 0.0,
        t.x_m, t.y_m, t.z_m, [1.0, 0.0, 0.0, 0.0], VISION_FIDUCIAL, t.position_valid))


def read_param(mavlink: PymavlinkConnection, name: str, tries: int,
               timeout_s: float) -> float | None:
    """A parameter's value (PARAM_REQUEST_READ by name), or None if never answered."""
    for _ in range(tries):
        with mavlink.cond:
            mavlink.params_seen.pop(name, None)
        mavlink.send(mavlink.mav.param_request_read_encode(
            mavlink.sysid, mavlink.compid, name.encode(), -1))
        deadline = time.monotonic() + timeout_s
        with mavlink.cond:
            if mavlink.cond.wait_for(lambda: name in mavlink.params_seen,
                                     timeout=max(0.0, deadline - time.monotonic())):
                return mavlink.params_seen[name]
    return None


def check_ardupilot_plnd(mavlink: PymavlinkConnection, tries: int, timeout_s: float) -> None:
    """:class:`CommandRefused` unless PLND_ENABLED and PLND_TYPE are both 1."""
    for name, wanted in PLND_NEEDED.items():
        value = read_param(mavlink, name, tries, timeout_s)
        if value != wanted:
            got = "no answer" if value is None else f"{value:g}"
            raise CommandRefused("precision landing", f"{name} is {got}, not {wanted:g} (set "
                                 "PLND_ENABLED 1 and PLND_TYPE 1, then reboot the autopilot)")
