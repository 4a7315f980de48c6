"""Choosing a vehicle link: ``make_link("pymavlink", "udpin:0.0.0.0:14540")`` builds the
driver's :class:`~companion.adapters.vehicle_link.VehicleLink` without opening anything;
:meth:`~companion.adapters.vehicle_link.VehicleLink.connect` opens it. The MAVSDK driver imports
``mavsdk`` only when chosen.
"""

from __future__ import annotations

from companion.adapters.vehicle_link import LinkError, VehicleLink
from companion.clock import Clock

DRIVERS = ("pymavlink", "mavsdk")


def make_link(driver: str, connection: str, clock: Clock | None = None) -> VehicleLink:
    """The link for ``driver`` ("pymavlink" or "mavsdk") on ``connection``; opens nothing yet."""
    if driver == "pymavlink":
        from companion.adapters.pymavlink_link import PymavlinkLink

        return PymavlinkLink(connection, clock=clock)
    if driver == "mavsdk":
        from companion.adapters.mavsdk_link import MavsdkLink

        return MavsdkLink(connection, clock=clock)
    raise LinkError(f"unknown driver {driver!r}; choose one of {', '.join(DRIVERS)}")
