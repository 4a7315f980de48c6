"""The default vehicle link: MAVLink 2 over a pymavlink connection, for PX4 and ArduPilot Copter.

Connection strings are pymavlink's: ``udpin:0.0.0.0:14540`` (listen; PX4 SITL's offboard API
link sends there), ``udpout:H:P`` (send first), ``tcp:H:P`` (connect; ArduPilot SITL serves
5760), ``tcpin:0.0.0.0:P``, and a serial device ``/dev/ttyUSB0,57600``.

Wire protocol (what this driver sends and expects):

* It sends HEARTBEAT at 1 Hz as an onboard controller (type 18, autopilot INVALID 8) from
  compid 191 (MAV_COMP_ID_ONBOARD_COMPUTER), with the vehicle's sysid once it is known.
* The vehicle is the first component whose HEARTBEAT names an autopilot: PX4 (12) or
  ArduPilot (3). Its ``custom_mode`` gives the flight mode (PX4: main << 16 | sub << 24;
  ArduPilot: the Copter mode number), ``base_mode`` bit 128 armed. Silence for 3 s: link lost.
* Streams asked with SET_MESSAGE_INTERVAL (511): LOCAL_POSITION_NED and ATTITUDE at 50 Hz,
  EXTENDED_SYS_STATE at 5 Hz (landed state), HEARTBEAT at 1 Hz; HOME_POSITION with
  REQUEST_MESSAGE (512) until it arrives. Refusals are logged, not fatal.
* Commands are COMMAND_LONG, resent with ``confirmation`` + 1 after 0.5 s without COMMAND_ACK,
  3 times (as MAVSDK does); IN_PROGRESS extends the wait. A refusal raises
  :class:`~companion.adapters.vehicle_link.CommandRefused` with the STATUSTEXT the autopilot
  sent meanwhile.
* PX4: ARM (400, p1 1); take-off sets MIS_TAKEOFF_ALT (PARAM_SET, REAL32, confirmed by
  PARAM_VALUE) then NAV_TAKEOFF (22) with NaN position; OFFBOARD is DO_SET_MODE (176)
  p1 1 (custom), p2 6; hold is AUTO.LOITER (4, 3); land is NAV_LAND (21), AUTO.LAND (4, 6)
  if refused.
* ArduPilot: DO_SET_MODE GUIDED (4) before ARM, NAV_TAKEOFF p7 = altitude (m); GUIDED is the
  offboard mode; hold is LOITER (5); land is mode LAND (9).
* Setpoints: SET_POSITION_TARGET_LOCAL_NED, frame LOCAL_NED (1), type_mask 0x09F8 (position +
  yaw), addressed to the vehicle's sysid/compid.
* Camera discovery: REQUEST_MESSAGE 259 (CAMERA_INFORMATION) and 269 (VIDEO_STREAM_INFORMATION)
  to compids 100..105 (those seen with a CAMERA heartbeat first), then the legacy 521 and 2504;
  the ``uri`` fields of the VIDEO_STREAM_INFORMATION replies are the answer.

The connection, its receive thread and the state it keeps are
:mod:`companion.adapters.pymavlink_connection`'s; the commands and modes are here.
"""

from __future__ import annotations

import logging
import math
import time

from companion.adapters.pymavlink_connection import MAV, PymavlinkConnection
from companion.adapters.vehicle_link import (
    AutopilotKind,
    CommandRefused,
    NotReady,
    OffboardRejected,
)
from companion.core.types import Setpoint

log = logging.getLogger(__name__)

POSITION_YAW_MASK = 0x09F8  # MAVLINK.md: position + yaw, what MAVSDK sends
CAMERA_COMPIDS = range(100, 106)  # MAV_COMP_ID_CAMERA .. CAMERA6
_PX4_OFFBOARD = 6  # PX4 main mode
_PX4_AUTO = 4
_PX4_SUB_LOITER, _PX4_SUB_LAND = 3, 6
_AP_GUIDED, _AP_LOITER, _AP_LAND = 4, 5, 9
_PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
             7: "STABILIZED", 8: "RATTITUDE"}
_PX4_AUTO_SUB = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND",
                 8: "FOLLOW_TARGET", 9: "PRECLAND"}
_AP_COPTER = {0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER",
              6: "RTL", 7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 15: "AUTOTUNE",
              16: "POSHOLD", 17: "BRAKE", 18: "THROW", 20: "GUIDED_NOGPS", 21: "SMART_RTL"}
_NO_HOME = "no HOME_POSITION (home not set)"


def mode_name(kind: AutopilotKind, custom_mode: int) -> str:
    """Human name of a HEARTBEAT ``custom_mode`` (e.g. "AUTO.LOITER", "GUIDED")."""
    if kind is AutopilotKind.ARDUPILOT:
        return _AP_COPTER.get(custom_mode, f"MODE{custom_mode}")
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    name = _PX4_MAIN.get(main, f"MAIN{main}")
    if main == _PX4_AUTO:
        name += "." + _PX4_AUTO_SUB.get(sub, f"SUB{sub}")
    return name


def result_name(result: int) -> str:
    """MAV_RESULT name (e.g. "TEMPORARILY_REJECTED")."""
    entry = MAV.enums["MAV_RESULT"].get(result)
    return entry.name.removeprefix("MAV_RESULT_") if entry else f"RESULT {result}"


def command_name(command: int) -> str:
    entry = MAV.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry else f"COMMAND {command}"


class PymavlinkLink(PymavlinkConnection):
    """A :class:`VehicleLink` over pymavlink; opens nothing until :meth:`connect`."""

    # -- commands ---------------------------------------------------------------------------

    def _command(self, command: int, *params: float, compid: int | None = None,
                 wait: bool = True, check: bool = True) -> int | None:
        """COMMAND_LONG with ACK wait and resends; the MAV_RESULT, or None without an ACK."""
        p = [*params, *([0.0] * (7 - len(params)))]
        target = self._compid if compid is None else compid
        with self._cond:
            first_n = self._ack_n
        sent_s = self._clock()
        for attempt in range(self.params.command_retries + 1 if wait else 1):
            self._send(self._conn.mav.command_long_encode(
                self._sysid, target, command, attempt, *p))
            if not wait:
                return None
            deadline = time.monotonic() + self.params.ack_timeout_s
            while True:
                with self._cond:
                    ack = next((a for a in self._acks if a.n > first_n and a.command == command
                                and (target == 0 or a.compid == target)), None)
                    if ack is None or ack.result == MAV.MAV_RESULT_IN_PROGRESS:
                        if ack is not None:
                            first_n = ack.n
                            deadline = time.monotonic() + self.params.in_progress_timeout_s
                        left = deadline - time.monotonic()
                        if left <= 0:
                            break
                        self._cond.wait(timeout=left)
                        continue
                if ack.result == MAV.MAV_RESULT_ACCEPTED or not check:
                    return ack.result
                time.sleep(0.1)  # the STATUSTEXT explaining a refusal may trail the ACK
                raise CommandRefused(command_name(command), result_name(ack.result),
                                     self._text_since(sent_s))
        if check:
            raise CommandRefused(command_name(command),
                                 f"no COMMAND_ACK after {self.params.command_retries + 1} tries",
                                 self._text_since(sent_s))
        return None

    def _text_since(self, t_s: float) -> str | None:
        texts = self.recent_statustexts(since_s=t_s - 0.05)
        return texts[-1] if texts else None

    def _set_mode(self, main_or_mode: int, sub: int = 0, *, what: str,
                  error: type[CommandRefused] = CommandRefused) -> None:
        """DO_SET_MODE (custom mode) and wait for the heartbeat to show it."""
        try:
            self._command(MAV.MAV_CMD_DO_SET_MODE, MAV.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                          main_or_mode, sub)
        except CommandRefused as exc:
            raise error(f"DO_SET_MODE {what}", exc.result, exc.statustext) from None
        px4 = self._kind is AutopilotKind.PX4

        def shown() -> bool:
            cm = self._custom_mode
            if px4:
                return (cm >> 16) & 0xFF == main_or_mode and (sub == 0 or cm >> 24 == sub)
            return cm == main_or_mode

        with self._cond:
            ok = self._cond.wait_for(shown, timeout=self.params.mode_confirm_s)
            now_mode = self.flight_mode
        if not ok:
            raise error(f"DO_SET_MODE {what}", f"accepted, but the heartbeat still shows "
                        f"{now_mode} after {self.params.mode_confirm_s:.0f} s")
        log.info("mode %s", what)

    def _request_streams(self) -> None:
        p = self.params
        for msg_id, rate in ((MAV.MAVLINK_MSG_ID_LOCAL_POSITION_NED, p.position_rate_hz),
                             (MAV.MAVLINK_MSG_ID_ATTITUDE, p.attitude_rate_hz),
                             (MAV.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, p.extended_state_rate_hz),
                             (MAV.MAVLINK_MSG_ID_HEARTBEAT, 1.0)):
            self._command(MAV.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / rate, wait=False)

    def wait_ready(self, timeout_s: float) -> None:
        """Position, attitude and home; ArduPilot may set home only at arming, so after
        ``ardupilot_home_wait_s`` with everything else it flies without having seen it."""
        self._request_streams()
        start = time.monotonic()
        deadline, next_ask = start + timeout_s, start
        while True:
            with self._cond:
                missing = self._missing()
            if not missing:
                return
            now = time.monotonic()
            if (missing == [_NO_HOME] and self._kind is AutopilotKind.ARDUPILOT
                    and now - start >= self.params.ardupilot_home_wait_s):
                log.warning("ArduPilot sent no HOME_POSITION: flying without (it sets home "
                            "when it arms)")
                return
            self.ensure_alive()
            if now >= deadline:
                raise NotReady(f"{self._kind_name()} on {self.connection!r} not ready after "
                               f"{timeout_s:.0f} s: {'; '.join(missing)}")
            if now >= next_ask:  # ask again every second: requests travel on lossy links
                if not self._home:
                    self._command(MAV.MAV_CMD_REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_HOME_POSITION,
                                  wait=False)
                    self._command(MAV.MAV_CMD_GET_HOME_POSITION, wait=False)  # older stacks
                if now > start and (self._position is None or self._yaw_rad is None):
                    self._request_streams()
                next_ask = now + 1.0
            with self._cond:
                self._cond.wait(timeout=0.1)

    def _missing(self) -> list[str]:
        missing = []
        if self._position is None:
            missing.append("no LOCAL_POSITION_NED (no local position estimate, or not streamed)")
        if self._yaw_rad is None:
            missing.append("no ATTITUDE")
        if not self._home:
            missing.append(_NO_HOME)
        return missing

    def _kind_name(self) -> str:
        return self._kind.value if self._kind else "vehicle"

    def arm(self) -> None:
        if self._kind is AutopilotKind.ARDUPILOT and self._custom_mode != _AP_GUIDED:
            self._set_mode(_AP_GUIDED, what="GUIDED")  # ArduPilot takes off only in GUIDED
        self._command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        with self._cond:
            ok = self._cond.wait_for(lambda: self.armed, timeout=self.params.mode_confirm_s)
        if not ok:
            raise CommandRefused("COMPONENT_ARM_DISARM", "accepted, but the heartbeat never "
                                 "showed the vehicle armed", self._text_since(self._clock() - 3))
        log.info("armed")

    def takeoff(self, altitude_m: float) -> None:
        if self._kind is AutopilotKind.PX4:
            self._set_param("MIS_TAKEOFF_ALT", altitude_m)
            nan = math.nan
            self._command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, nan)
        else:
            self._command(MAV.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude_m)
        log.info("taking off to %.2f m", altitude_m)

    def _set_param(self, name: str, value: float) -> None:
        """PARAM_SET, confirmed by the PARAM_VALUE echo; a warning (not an error) if unanswered."""
        for _ in range(self.params.command_retries + 1):
            with self._cond:
                self._params_seen.pop(name, None)
            self._send(self._conn.mav.param_set_encode(
                self._sysid, self._compid, name.encode(), value, MAV.MAV_PARAM_TYPE_REAL32))
            with self._cond:
                if self._cond.wait_for(lambda: name in self._params_seen,
                                       timeout=self.params.ack_timeout_s):
                    got = self._params_seen[name]
                    if abs(got - value) > 1e-3:
                        log.warning("%s is %.3f, not %.3f: the vehicle kept its value",
                                    name, got, value)
                    return
        log.warning("no PARAM_VALUE for %s: the take-off altitude is the vehicle's own", name)

    def start_offboard(self) -> None:
        if self._kind is AutopilotKind.PX4:
            self._set_mode(_PX4_OFFBOARD, what="OFFBOARD", error=OffboardRejected)
        elif self._custom_mode != _AP_GUIDED:
            self._set_mode(_AP_GUIDED, what="GUIDED", error=OffboardRejected)

    def send_setpoint(self, setpoint: Setpoint) -> None:
        boot_ms = int((self._clock() - self._t0) * 1000) & 0xFFFFFFFF
        self._send(self._conn.mav.set_position_target_local_ned_encode(
            boot_ms, self._sysid, self._compid, MAV.MAV_FRAME_LOCAL_NED, POSITION_YAW_MASK,
            setpoint.north_m, setpoint.east_m, setpoint.down_m, 0, 0, 0, 0, 0, 0,
            setpoint.yaw_rad, 0))

    def land(self) -> None:
        if self._kind is AutopilotKind.ARDUPILOT:
            self._set_mode(_AP_LAND, what="LAND")
            return
        try:
            nan = math.nan
            self._command(MAV.MAV_CMD_NAV_LAND, 0, 0, 0, nan, nan, nan, nan)
        except CommandRefused as exc:
            log.warning("%s; trying mode AUTO.LAND", exc)
            self._set_mode(_PX4_AUTO, _PX4_SUB_LAND, what="AUTO.LAND")
        log.info("landing")

    def hold(self) -> None:
        if self._kind is AutopilotKind.ARDUPILOT:
            self._set_mode(_AP_LOITER, what="LOITER")
        else:
            self._set_mode(_PX4_AUTO, _PX4_SUB_LOITER, what="AUTO.LOITER")

    def disarm(self) -> None:
        self._command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0)

    # -- state ------------------------------------------------------------------------------

    def in_offboard(self) -> bool:
        if self._kind is AutopilotKind.ARDUPILOT:
            return self._custom_mode == _AP_GUIDED
        return (self._custom_mode >> 16) & 0xFF == _PX4_OFFBOARD

    @property
    def flight_mode(self) -> str:
        if self._kind is None:
            return "UNKNOWN"
        return mode_name(self._kind, self._custom_mode)

    def video_stream_uris(self, timeout_s: float) -> list[str]:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            seen = sorted(self._camera_compids)
        order = seen + [c for c in CAMERA_COMPIDS if c not in seen]
        legacy = False
        next_ask = 0.0
        while True:
            with self._cond:
                found = [u for c in order for u in self._streams.get(c, [])]
            if found:
                return found
            now = time.monotonic()
            if now >= deadline:
                return []
            if now >= next_ask:
                for compid in order:
                    if legacy:
                        self._command(MAV.MAV_CMD_REQUEST_CAMERA_INFORMATION, 1,
                                      compid=compid, wait=False)
                        self._command(MAV.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION, 0,
                                      compid=compid, wait=False)
                    else:
                        self._command(MAV.MAV_CMD_REQUEST_MESSAGE,
                                      MAV.MAVLINK_MSG_ID_CAMERA_INFORMATION,
                                      compid=compid, wait=False)
                        self._command(MAV.MAV_CMD_REQUEST_MESSAGE,
                                      MAV.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, 0,
                                      compid=compid, wait=False)
                legacy = not legacy
                next_ask = now + 0.5
            with self._cond:
                self._cond.wait(timeout=0.1)

