"""Vehicle links: one interface (:class:`VehicleLink`), a pymavlink driver and a MAVSDK driver.

``make_link("pymavlink", "udpin:0.0.0.0:14540")`` builds a link without opening anything;
:meth:`VehicleLink.connect` opens it. The MAVSDK driver imports ``mavsdk`` only when chosen.
"""

from __future__ import annotations

import time

from companion.adapters.vehicle_link import (
    AutopilotKind,
    Clock,
    CommandRefused,
    LinkError,
    LinkLost,
    NoHeartbeat,
    NotReady,
    OffboardRejected,
    TelemetrySample,
    VehicleInfo,
    VehicleLink,
)

DRIVERS = ("pymavlink", "mavsdk")

__all__ = [
    "DRIVERS",
    "AutopilotKind",
    "Clock",
    "CommandRefused",
    "LinkError",
    "LinkLost",
    "NoHeartbeat",
    "NotReady",
    "OffboardRejected",
    "TelemetrySample",
    "VehicleInfo",
    "VehicleLink",
    "make_link",
]


def make_link(driver: str, connection: str, clock: Clock = time.monotonic) -> VehicleLink:
    """The link for ``driver`` ("pymavlink" or "mavsdk") on ``connection``; opens nothing yet."""
    if driver == "pymavlink":
        from companion.adapters.pymavlink_link import PymavlinkLink

        return PymavlinkLink(connection, clock=clock)
    if driver == "mavsdk":
        from companion.adapters.mavsdk_link import MavsdkLink

        return MavsdkLink(connection, clock=clock)
    raise LinkError(f"unknown driver {driver!r}; choose one of {', '.join(DRIVERS)}")
