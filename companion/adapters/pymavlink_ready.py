"""The pymavlink driver's wait for a vehicle ready to fly (companion/adapters/readiness.py says
what it waits for): the streams it asks for, and what it asks again every second."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from companion.adapters.pymavlink_connection import MAV, PymavlinkConnection
from companion.adapters.pymavlink_params import PymavlinkParams
from companion.adapters.readiness import NO_HOME, READY_HINT, ReadyReport, waiting_for
from companion.adapters.vehicle_link import AutopilotKind, NotReady

log = logging.getLogger(__name__)

ESTIMATOR_RATE_HZ = 2.0  # EKF_STATUS_REPORT / ESTIMATOR_STATUS (ours: the reasons change slowly)
Command = Callable[..., int | None]  # PymavlinkLink._command


def request_streams(mavlink: PymavlinkConnection, params: PymavlinkParams,
                    command: Command) -> None:
    """SET_MESSAGE_INTERVAL for every stream the link flies with (not waiting for the ACKs)."""
    estimator = (MAV.MAVLINK_MSG_ID_EKF_STATUS_REPORT if mavlink.kind is AutopilotKind.ARDUPILOT
                 else MAV.MAVLINK_MSG_ID_ESTIMATOR_STATUS)
    for msg_id, rate in ((MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, params.position_rate_hz),
                         (MAV.MAVLINK_MSG_ID_ATTITUDE, params.attitude_rate_hz),
                         (MAV.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, params.extended_state_rate_hz),
                         (MAV.MAVLINK_MSG_ID_HEARTBEAT, 1.0), (estimator, ESTIMATOR_RATE_HZ)):
        command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / rate, wait=False)


def wait_until_ready(mavlink: PymavlinkConnection, params: PymavlinkParams, command: Command,
                     ensure_alive: Callable[[], None], timeout_s: float) -> None:
    """Position, attitude and home, and the estimator's flags when it reports them, logged as
    they change; :class:`NotReady` with the reasons after ``timeout_s``. ArduPilot may set home
    only at arming, so after ``ardupilot_home_wait_s`` with everything else it flies without.
    Waits on the wall clock (the receive thread wakes it)."""
    ardupilot = mavlink.kind is AutopilotKind.ARDUPILOT
    name = mavlink.kind.value if mavlink.kind else "vehicle"
    report = ReadyReport(name)
    request_streams(mavlink, params, command)
    start = time.monotonic()
    deadline, next_ask = start + timeout_s, start
    missing: list[str] = []
    home_only_s: float | None = None  # since when only the home is missing
    while True:
        now = time.monotonic()
        before = missing
        with mavlink.cond:
            missing = waiting_for(mavlink.vehicle, origin_reported=ardupilot)
        report.update(missing, now - start)
        if not missing:
            report.ready(now - start)
            return
        if missing != before:
            next_ask = now  # the vehicle moved on: ask for what it may have now at once
        home_only_s = (home_only_s or now) if missing == [NO_HOME] else None
        if (home_only_s is not None and ardupilot
                and now - home_only_s >= params.ardupilot_home_wait_s):
            log.warning("ArduPilot sent no HOME_POSITION: flying without (it sets home when it "
                        "arms)")
            return
        ensure_alive()
        if now >= deadline:
            raise NotReady(f"{name} on {mavlink.connection!r} not ready after {timeout_s:.0f} s: "
                           f"{'; '.join(missing)}{READY_HINT}")
        if now >= next_ask:  # ask again every second: requests travel on lossy links
            vehicle = mavlink.vehicle
            if not vehicle.home:
                command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_HOME_POSITION, wait=False)
                command(MAV.MAV_CMD_GET_HOME_POSITION, wait=False)  # older stacks
            if ardupilot and not vehicle.origin and vehicle.position is None:
                command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
                        wait=False)
            if now > start and None in (vehicle.position, vehicle.yaw_rad):
                request_streams(mavlink, params, command)
            next_ask = now + 1.0
        with mavlink.cond:
            mavlink.cond.wait(timeout=0.1)
