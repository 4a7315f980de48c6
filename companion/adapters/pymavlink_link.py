"""The default vehicle link: MAVLink 2 over a pymavlink connection, for PX4 and ArduPilot Copter.

Connection strings are pymavlink's, read by :mod:`companion.adapters.connection`.

Wire protocol (what this driver sends and expects):

* It sends HEARTBEAT at 1 Hz as an onboard controller (type 18, autopilot INVALID 8) from
  compid 191 (MAV_COMP_ID_ONBOARD_COMPUTER), with the vehicle's sysid once it is known.
* The vehicle is the first component whose HEARTBEAT names an autopilot: PX4 (12) or
  ArduPilot (3). Its ``custom_mode`` gives the flight mode (PX4: main << 16 | sub << 24;
  ArduPilot: the Copter mode number), ``base_mode`` bit 128 armed. Silence for 3 s: link lost.
* Streams asked with SET_MESSAGE_INTERVAL (511): LOCAL_POSITION_NED and ATTITUDE at 50 Hz,
  EXTENDED_SYS_STATE at 5 Hz (landed state), HEARTBEAT at 1 Hz, the estimator's status at 2 Hz
  (ArduPilot EKF_STATUS_REPORT, PX4 ESTIMATOR_STATUS); HOME_POSITION (and on ArduPilot
  GPS_GLOBAL_ORIGIN) with REQUEST_MESSAGE (512) until it arrives (:mod:`.pymavlink_ready`).
* Commands are COMMAND_LONG, resent with ``confirmation`` + 1 after 0.5 s without COMMAND_ACK,
  3 times (as MAVSDK does); IN_PROGRESS extends the wait. A mode or arming counts once a
  heartbeat shows it; 3 heartbeats without it refuse it. A refusal raises
  :class:`~companion.adapters.vehicle_link.CommandRefused` with the STATUSTEXT the autopilot
  sent meanwhile.
* PX4: ARM (400, p1 1); take-off sets MIS_TAKEOFF_ALT (PARAM_SET, REAL32, confirmed by
  PARAM_VALUE) then NAV_TAKEOFF (22) with NaN position; OFFBOARD is DO_SET_MODE (176)
  p1 1 (custom), p2 6; hold is AUTO.LOITER (4, 3); land is NAV_LAND (21), AUTO.LAND (4, 6)
  if refused.
* ArduPilot: DO_SET_MODE GUIDED (4) before ARM, NAV_TAKEOFF p7 = altitude (m); GUIDED is the
  offboard mode; hold is LOITER (5); land is mode LAND (9).
* Setpoints: SET_POSITION_TARGET_LOCAL_NED, frame LOCAL_NED (1), addressed to the vehicle's
  sysid/compid: type_mask 0x09F8 (position + yaw), or 0x09C0 (position + velocity + yaw) for a
  setpoint with a feed-forward velocity (docs/mavlink.md, 'SET_POSITION_TARGET_LOCAL_NED').
* Signing (``signing_key``, docs/mavlink.md): every packet sent is signed; unsigned or wrongly
  signed packets from the vehicle are ignored, counted and logged.
* Camera discovery: REQUEST_MESSAGE 259 (CAMERA_INFORMATION) and 269 (VIDEO_STREAM_INFORMATION)
  to compids 100..105 (those seen with a CAMERA heartbeat first), then the legacy 521 and 2504;
  the ``uri`` fields of the VIDEO_STREAM_INFORMATION replies are the answer.

A :class:`PymavlinkLink` owns a
:class:`~companion.adapters.pymavlink_connection.PymavlinkConnection` (the connection, its
receive thread and the state it keeps); the commands and modes are here. Waits for the
vehicle's answers are on the wall clock (the receive thread wakes them).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

from companion.adapters import pymavlink_precland as precland
from companion.adapters.mavlink_names import PX4_AUTO, command_name, result_name
from companion.adapters.pymavlink_camera import stream_uris
from companion.adapters.pymavlink_connection import MAV, PymavlinkConnection
from companion.adapters.pymavlink_params import PymavlinkParams
from companion.adapters.pymavlink_ready import wait_until_ready
from companion.adapters.vehicle_link import (
    AutopilotKind,
    CommandRefused,
    LinkLost,
    OffboardRejected,
    TelemetrySample,
    VehicleInfo,
    VehicleLink,
)
from companion.clock import Clock, WallClock
from companion.core.types import Setpoint, Telemetry

log = logging.getLogger(__name__)

POSITION_YAW_MASK = 0x09F8  # docs/mavlink.md: position + yaw, what MAVSDK sends
POSITION_VELOCITY_YAW_MASK = 0x09C0  # docs/mavlink.md: position + velocity + yaw, likewise
_PX4_OFFBOARD = 6  # PX4 main mode
_PX4_SUB_LOITER, _PX4_SUB_LAND = 3, 6
_AP_GUIDED, _AP_LOITER, _AP_LAND = 4, 5, 9
_LANDED_IN_AIR, _LANDED_TAKEOFF = 2, 3  # MAV_LANDED_STATE (docs/mavlink.md)
_ROSE_M = 0.1  # ours: risen this far since the take-off command, the vehicle is taking off
_ACCEPTED: int = MAV.MAV_RESULT_ACCEPTED


class PymavlinkLink(VehicleLink):
    """A :class:`VehicleLink` over pymavlink; opens nothing until :meth:`connect`."""

    def __init__(self, connection: str, params: PymavlinkParams | None = None,
                 clock: Clock | None = None,
                 packet_sink: Callable[[bytes], None] | None = None,
                 signing_key: bytes | None = None) -> None:
        self.connection = connection
        self.params = params or PymavlinkParams()
        self._clock = clock or WallClock()
        self._mavlink = PymavlinkConnection(connection, self.params, self._clock, packet_sink,
                                            signing_key)
        self._t0 = self._clock.now()  # the companion's boot, for time_boot_ms

    def connect(self, timeout_s: float) -> VehicleInfo:
        return self._mavlink.connect(timeout_s)

    def close(self) -> None:
        self._mavlink.close()

    # -- commands ---------------------------------------------------------------------------

    def _command(self, command: int, *params: float, compid: int | None = None,
                 wait: bool = True, check: bool = True,
                 done: Callable[[], bool] | None = None) -> int | None:
        """COMMAND_LONG with ACK wait and resends; the MAV_RESULT, or None without an ACK.

        ``done`` (called under the connection's lock) says whether the vehicle's state already
        shows the command carried out. On a lossy link the first ACK can be lost: then a
        vehicle showing it done counts as ACCEPTED, even when a resend is refused for it (a
        second NAV_TAKEOFF: "already flying"; its heartbeat is given time to show it)."""
        mavlink = self._mavlink
        padded = [*params, *([0.0] * (7 - len(params)))]
        target = mavlink.compid if compid is None else compid
        with mavlink.cond:
            first_n = mavlink.ack_count
        sent_s = self._clock.now()
        for attempt in range(self.params.command_retries + 1 if wait else 1):
            mavlink.send(mavlink.mav.command_long_encode(
                mavlink.sysid, target, command, attempt, *padded))
            if not wait:
                return None
            deadline = time.monotonic() + self.params.ack_timeout_s
            while True:
                with mavlink.cond:
                    ack = mavlink.ack_after(first_n, command, target)
                    if ack is None or ack.result == MAV.MAV_RESULT_IN_PROGRESS:
                        if ack is not None:
                            first_n = ack.n
                            deadline = time.monotonic() + self.params.in_progress_timeout_s
                        left = deadline - time.monotonic()
                        if left <= 0:
                            break
                        mavlink.cond.wait(timeout=left)
                        continue
                if ack.result == MAV.MAV_RESULT_ACCEPTED or not check:
                    return ack.result
                if attempt > 0 and self._shows_done(command, done, wait=True):
                    return _ACCEPTED
                self._clock.sleep(0.1)  # the STATUSTEXT explaining a refusal may trail the ACK
                raise CommandRefused(command_name(command), result_name(ack.result),
                                     self._text_since(sent_s))
        if self._shows_done(command, done, wait=True):
            return _ACCEPTED
        if check:
            raise CommandRefused(command_name(command),
                                 f"no COMMAND_ACK after {self.params.command_retries + 1} tries"
                                 + mavlink.signing_hint, self._text_since(sent_s))
        return None

    def _shows_done(self, command: int, done: Callable[[], bool] | None,
                    wait: bool = False) -> bool:
        """Whether the vehicle shows ``command`` done; ``wait``: give its heartbeat time to."""
        if done is None:
            return False
        if wait:
            shown = self._heartbeat_shows(done)
        else:
            with self._mavlink.cond:
                shown = done()
        if not shown:
            return False
        log.info("%s: its ACK was lost, but the vehicle shows it carried out",
                 command_name(command))
        return True

    def _text_since(self, t_s: float) -> str | None:
        with self._mavlink.cond:
            return self._mavlink.vehicle.text_since(t_s)

    def _set_mode(self, main_or_mode: int, sub: int = 0, *, what: str,
                  error: type[CommandRefused] = CommandRefused) -> None:
        """DO_SET_MODE (custom mode) and wait for the heartbeat to show it."""
        mavlink = self._mavlink
        px4 = mavlink.kind is AutopilotKind.PX4

        def shown() -> bool:
            mode = mavlink.custom_mode
            if px4:
                return (mode >> 16) & 0xFF == main_or_mode and (sub == 0 or mode >> 24 == sub)
            return mode == main_or_mode

        try:
            self._command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                          main_or_mode, sub, done=shown)
        except CommandRefused as exc:
            raise error(f"DO_SET_MODE {what}", exc.result, exc.statustext) from None

        if not self._heartbeat_shows(shown):
            raise error(f"DO_SET_MODE {what}",
                        f"accepted, but the heartbeat still shows {self.flight_mode}")
        log.info("mode %s", what)

    def _heartbeat_shows(self, shown: Callable[[], bool]) -> bool:
        """Wait for the vehicle's heartbeat to show what ``shown`` tests; False once
        ``mode_confirm_heartbeats`` heartbeats have come without it, or after
        ``mode_confirm_max_s`` (a lossy link may carry none for seconds)."""
        mavlink, params = self._mavlink, self.params
        with mavlink.cond:
            first = mavlink.heartbeats
            mavlink.cond.wait_for(
                lambda: shown() or mavlink.heartbeats - first >= params.mode_confirm_heartbeats,
                timeout=params.mode_confirm_max_s)
            return shown()

    def wait_ready(self, timeout_s: float) -> None:
        wait_until_ready(self._mavlink, self.params, self._command, self.ensure_alive, timeout_s)

    def arm(self) -> None:
        mavlink = self._mavlink
        if mavlink.kind is AutopilotKind.ARDUPILOT and mavlink.custom_mode != _AP_GUIDED:
            self._set_mode(_AP_GUIDED, what="GUIDED")  # ArduPilot takes off only in GUIDED
        self._command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1, done=lambda: mavlink.armed)
        if not self._heartbeat_shows(lambda: mavlink.armed):
            raise CommandRefused("COMPONENT_ARM_DISARM", "accepted, but the heartbeat never "
                                 "showed the vehicle armed",
                                 self._text_since(self._clock.now() - 3))
        log.info("armed")

    def takeoff(self, altitude_m: float) -> None:
        vehicle = self._mavlink.vehicle
        start_down = vehicle.position[2] if vehicle.position else 0.0

        def climbing() -> bool:  # the land detector says taking off or up, or it has risen
            rose = vehicle.position is not None and vehicle.position[2] < start_down - _ROSE_M
            return rose or vehicle.landed_state in (_LANDED_IN_AIR, _LANDED_TAKEOFF)

        if self._mavlink.kind is AutopilotKind.PX4:
            self._set_param("MIS_TAKEOFF_ALT", altitude_m)
            nan = math.nan
            self._command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, nan, done=climbing)
        else:
            self._command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude_m, done=climbing)
        log.info("taking off to %.2f m", altitude_m)

    def _set_param(self, name: str, value: float) -> None:
        """PARAM_SET, confirmed by the PARAM_VALUE echo; a warning (not an error) if unanswered."""
        mavlink = self._mavlink
        for _ in range(self.params.command_retries + 1):
            with mavlink.cond:
                mavlink.params_seen.pop(name, None)
            mavlink.send(mavlink.mav.param_set_encode(
                mavlink.sysid, mavlink.compid, name.encode(), value, MAV.MAV_PARAM_TYPE_REAL32))
            with mavlink.cond:
                if mavlink.cond.wait_for(lambda: name in mavlink.params_seen,
                                         timeout=self.params.ack_timeout_s):
                    got = mavlink.params_seen[name]
                    if abs(got - value) > 1e-3:
                        log.warning("%s is %.3f, not %.3f: the vehicle kept its value",
                                    name, got, value)
                    return
        log.warning("no PARAM_VALUE for %s: the take-off altitude is the vehicle's own", name)

    def start_offboard(self) -> None:
        if self._mavlink.kind is AutopilotKind.PX4:
            self._set_mode(_PX4_OFFBOARD, what="OFFBOARD", error=OffboardRejected)
        elif self._mavlink.custom_mode != _AP_GUIDED:
            self._set_mode(_AP_GUIDED, what="GUIDED", error=OffboardRejected)

    def send_setpoint(self, setpoint: Setpoint) -> None:
        mavlink = self._mavlink
        boot_ms = int((self._clock.now() - self._t0) * 1000) & 0xFFFFFFFF
        velocity = setpoint.velocity_ned_m_s
        mask, (vn, ve, vd) = ((POSITION_YAW_MASK, (0, 0, 0)) if velocity is None
                              else (POSITION_VELOCITY_YAW_MASK, velocity))
        mavlink.send(mavlink.mav.set_position_target_local_ned_encode(
            boot_ms, mavlink.sysid, mavlink.compid, MAV.MAV_FRAME_LOCAL_NED, mask,
            setpoint.north_m, setpoint.east_m, setpoint.down_m, vn, ve, vd, 0, 0, 0,
            setpoint.yaw_rad, 0))

    def land(self) -> None:
        if self._mavlink.kind is AutopilotKind.ARDUPILOT:
            self._set_mode(_AP_LAND, what="LAND")
            return
        try:
            nan = math.nan
            self._command(MAV.MAV_CMD_NAV_LAND, 0, 0, 0, nan, nan, nan, nan)
        except CommandRefused as exc:
            log.warning("%s; trying mode AUTO.LAND", exc)
            self._set_mode(PX4_AUTO, _PX4_SUB_LAND, what="AUTO.LAND")
        log.info("landing")

    def precision_land(self) -> None:
        mavlink, params = self._mavlink, self.params
        if mavlink.kind is AutopilotKind.ARDUPILOT:
            precland.check_ardupilot_plnd(mavlink, params.command_retries + 1,
                                          params.ack_timeout_s)
            self._set_mode(_AP_LAND, what="LAND (precision landing)")
        else:
            self._set_mode(PX4_AUTO, precland.PX4_SUB_PRECLAND, what="AUTO.PRECLAND")

    def send_landing_target(self, marker_ne: tuple[float, float], telemetry: Telemetry) -> None:
        usec = int((self._clock.now() - self._t0) * 1e6)
        precland.send_landing_target(self._mavlink, marker_ne, telemetry, usec)

    def hold(self) -> None:
        if self._mavlink.kind is AutopilotKind.ARDUPILOT:
            self._set_mode(_AP_LOITER, what="LOITER")
        else:
            self._set_mode(PX4_AUTO, _PX4_SUB_LOITER, what="AUTO.LOITER")

    def disarm(self) -> None:
        self._command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0)

    # -- state ------------------------------------------------------------------------------

    def telemetry(self) -> TelemetrySample | None:
        mavlink = self._mavlink
        with mavlink.cond:
            return mavlink.vehicle.sample(mavlink.landed)

    def in_offboard(self) -> bool:
        mode = self._mavlink.custom_mode
        if self._mavlink.kind is AutopilotKind.ARDUPILOT:
            return mode == _AP_GUIDED
        return (mode >> 16) & 0xFF == _PX4_OFFBOARD

    @property
    def armed(self) -> bool:
        return self._mavlink.armed

    @property
    def landed(self) -> bool:
        return self._mavlink.landed

    @property
    def flight_mode(self) -> str:
        return self._mavlink.flight_mode

    def ensure_alive(self) -> None:
        mavlink = self._mavlink
        with mavlink.cond:
            reason, last = mavlink.lost_reason, mavlink.heard_s
        if reason is not None:
            raise LinkLost(f"MAVLink link {self.connection!r} lost: {reason}")
        # any message from the autopilot proves the link: on a lossy radio two 1 Hz
        # heartbeats in a row go missing while its telemetry, tens of Hz, still arrives
        if last is not None and self._clock.now() - last > self.params.heartbeat_timeout_s:
            raise LinkLost(f"nothing from the vehicle on {self.connection!r} for "
                           f"{self._clock.now() - last:.1f} s (no heartbeat, no telemetry)")

    def dropped_input(self) -> dict[str, int]:
        """What the receive thread dropped so far, by why."""
        mavlink = self._mavlink
        return {"corrupt packets (garbage bytes, bad CRC)": mavlink.vehicle.corrupt,
                "packets refused for their signature": mavlink.refused,
                "position or attitude samples not finite": mavlink.vehicle.not_finite}

    def recent_statustexts(self, since_s: float | None = None) -> list[str]:
        with self._mavlink.cond:
            return self._mavlink.vehicle.statustexts(since_s)

    def video_stream_uris(self, timeout_s: float) -> list[str]:
        return stream_uris(self._mavlink, self._command, timeout_s)
