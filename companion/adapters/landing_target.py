"""LANDING_TARGET (149) as each autopilot takes it (docs/mavlink.md, "Precision landing").

The marker lies on the floor (local down = 0) at the floor position the tracker measured. PX4
takes an absolute position in LOCAL_NED with position_valid = 1; ArduPilot takes the line of
sight in BODY_FRD, as angle_x (to the right) and angle_y (to the rear) with the distance,
position_valid = 0, and drops any other frame. Both messages carry the angles and the distance;
PX4 ignores them when the position is valid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion.adapters.vehicle_link import AutopilotKind
from companion.core.tracking import rotation_body_to_ned
from companion.core.types import Telemetry

FRAME_LOCAL_NED, FRAME_BODY_FRD = 1, 12  # MAV_FRAME
VISION_FIDUCIAL = 2  # LANDING_TARGET_TYPE


@dataclass(frozen=True)
class LandingTarget:
    """One LANDING_TARGET's fields (angles rad, lengths m)."""

    time_usec: int  # the sender's clock, microseconds
    frame: int
    angle_x_rad: float
    angle_y_rad: float
    distance_m: float
    x_m: float
    y_m: float
    z_m: float
    position_valid: int

    def is_finite(self) -> bool:
        return all(map(math.isfinite, (self.angle_x_rad, self.angle_y_rad, self.distance_m,
                                       self.x_m, self.y_m, self.z_m)))


def landing_target(kind: AutopilotKind, marker_ne: tuple[float, float], telemetry: Telemetry,
                   time_usec: int) -> LandingTarget:
    """The marker at ``marker_ne`` on the floor, seen from the vehicle at ``telemetry``."""
    north, east, down = telemetry.position_ned_m
    rel = (marker_ne[0] - north, marker_ne[1] - east, -down)
    rot = rotation_body_to_ned(telemetry.roll_rad, telemetry.pitch_rad, telemetry.yaw_rad)
    fwd, right, below = (float(sum(rot[i][j] * rel[i] for i in range(3))) for j in range(3))
    angle_x, angle_y = math.atan2(right, below), math.atan2(-fwd, below)
    distance = math.sqrt(fwd * fwd + right * right + below * below)
    if kind is AutopilotKind.PX4:
        return LandingTarget(time_usec, FRAME_LOCAL_NED, angle_x, angle_y, distance,
                             marker_ne[0], marker_ne[1], 0.0, 1)
    return LandingTarget(time_usec, FRAME_BODY_FRD, angle_x, angle_y, distance,
                         fwd, right, below, 0)
