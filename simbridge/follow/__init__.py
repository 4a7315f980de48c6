"""``simbridge camera --follow CONN``: simbridge's downward camera for someone else's vehicle.

* :mod:`.pose` -- telemetry samples, interpolation at capture times, staleness (pure);
* :mod:`.telemetry` -- the MAVLink messages read and the stream requests sent (pure);
* :mod:`.bridge` -- the loop: telemetry in, frames out, camera protocol answered.

The command line is :mod:`simbridge.cli.camera`.
"""

from simbridge.follow.bridge import (
    CameraConflictError,
    FollowBridge,
    FollowParams,
    NoVehicleError,
    VehicleLinkLostError,
)
from simbridge.follow.pose import (
    FollowError,
    TelemetryStaleError,
    TelemetryTooSlowError,
    TelemetryUnavailableError,
    TimingParams,
    TrackPlacement,
)

__all__ = [
    "CameraConflictError",
    "FollowBridge",
    "FollowError",
    "FollowParams",
    "NoVehicleError",
    "TelemetryStaleError",
    "TelemetryTooSlowError",
    "TelemetryUnavailableError",
    "TimingParams",
    "TrackPlacement",
    "VehicleLinkLostError",
]
