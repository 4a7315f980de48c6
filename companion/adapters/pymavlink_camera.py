"""MAVLink camera discovery for the pymavlink link (the protocol is in
:mod:`companion.adapters.pymavlink_link`'s docstring): ask each camera component, those seen
with a CAMERA heartbeat first, for its video streams, alternating the current REQUEST_MESSAGE
form with the legacy commands, until one advertises a URI."""

from __future__ import annotations

import time
from typing import Protocol

from companion.adapters.pymavlink_connection import MAV, PymavlinkConnection
from companion.adapters.vehicle_link import CAMERA_COMPIDS


class Command(Protocol):
    """The link's COMMAND_LONG sender (:meth:`PymavlinkLink._command`)."""

    def __call__(self, command: int, *params: float, compid: int | None = None,
                 wait: bool = True) -> int | None: ...


def stream_uris(mavlink: PymavlinkConnection, command: Command, timeout_s: float) -> list[str]:
    """The stream URIs the vehicle's cameras advertise, asked for until ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    with mavlink.cond:
        seen = sorted(mavlink.camera_compids)
    order = seen + [c for c in CAMERA_COMPIDS if c not in seen]
    legacy = False
    next_ask = 0.0
    while True:
        with mavlink.cond:
            found = [uri for c in order for uri in mavlink.streams.get(c, [])]
        if found:
            return found
        now = time.monotonic()
        if now >= deadline:
            return []
        if now >= next_ask:
            for compid in order:
                if legacy:
                    command(MAV.MAV_CMD_REQUEST_CAMERA_INFORMATION, 1, compid=compid, wait=False)
                    command(MAV.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION, 0, compid=compid,
                            wait=False)
                else:
                    command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_CAMERA_INFORMATION,
                            compid=compid, wait=False)
                    command(MAV.MAV_CMD_REQUEST_MESSAGE,
                            MAV.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, 0, compid=compid,
                            wait=False)
            legacy = not legacy
            next_ask = now + 0.5
        with mavlink.cond:
            mavlink.cond.wait(timeout=0.1)
