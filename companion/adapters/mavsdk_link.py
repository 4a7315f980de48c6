"""The MAVSDK vehicle link (``--driver mavsdk``): MAVSDK 4's Action, Offboard and Telemetry plugins.

MAVSDK 4 (the ``mavsdk`` package) is a ctypes binding over the bundled ``libcmavsdk.so``; no
``mavsdk_server`` runs. MAVSDK owns the wire protocol; what it does, as used here:

* Connection URLs are MAVSDK's: pymavlink-style strings are converted
  (``udpin:0.0.0.0:14540`` -> ``udpin://0.0.0.0:14540``, ``udpout:H:P`` -> ``udpout://H:P``,
  ``tcp:H:P`` -> ``tcpout://H:P``, ``tcpin:H:P`` -> ``tcpin://H:P``,
  ``/dev/ttyUSB0,57600`` -> ``serial:///dev/ttyUSB0:57600``); MAVSDK URLs pass unchanged.
* It identifies as a companion computer (ComponentType.COMPANION_COMPUTER: the vehicle's sysid,
  compid 195), sends HEARTBEAT at 1 Hz, asks AUTOPILOT_VERSION, HOME_POSITION and the message
  intervals set below (SET_MESSAGE_INTERVAL), and drops a system after 3 s without heartbeat.
* Action: arm (ARM 400), set_takeoff_altitude (PX4: MIS_TAKEOFF_ALT) + takeoff (NAV_TAKEOFF;
  on ArduPilot GUIDED first and p7 = altitude), land (NAV_LAND), hold (PX4 AUTO.LOITER),
  disarm. Commands are resent after 0.5 s without COMMAND_ACK, 3 times.
* Offboard: set_position_ned sends SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED, position + yaw,
  0x09F8), set_position_velocity_ned for a setpoint with a feed-forward velocity (position +
  velocity + yaw, 0x09C0; docs/mavlink.md); once started MAVSDK also repeats the last setpoint
  at 20 Hz itself. start() is DO_SET_MODE OFFBOARD (ArduPilot: GUIDED), refused without a prior
  setpoint.
* Telemetry: position_velocity_ned (LOCAL_POSITION_NED), attitude_euler (ATTITUDE), landed
  state (EXTENDED_SYS_STATE), armed and flight mode (HEARTBEAT), home (HOME_POSITION),
  status_text (STATUSTEXT), health (is_local_position_ok: said while no position comes), each
  stored with its arrival time by MAVSDK's callback thread.
* Precision landing (``--precision-landing``): LANDING_TARGET, and PX4's AUTO.PRECLAND, through
  MavlinkDirect, as no plugin sends them (:mod:`companion.adapters.mavsdk_precland`).
* Camera discovery: MavlinkDirect sends REQUEST_MESSAGE 269 (then legacy 2504) to compids
  100..105 and reads the ``uri`` of the VIDEO_STREAM_INFORMATION replies.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from typing import Any

from companion.adapters import mavsdk_precland as precland
from companion.adapters.connection import (
    ConnectionStringError,
    openable_connection,
    parse_connection,
)
from companion.adapters.landing_target import landing_target
from companion.adapters.readiness import READY_HINT, ReadyReport, waiting_for
from companion.adapters.vehicle_link import (
    CAMERA_COMPIDS,
    AutopilotKind,
    CommandRefused,
    LinkError,
    LinkLost,
    NoHeartbeat,
    NotReady,
    OffboardRejected,
    TelemetrySample,
    VehicleInfo,
    VehicleLink,
    yaw_deg,
)
from companion.adapters.vehicle_state import LANDED_ON_GROUND, VehicleState
from companion.clock import Clock, WallClock
from companion.core.types import Setpoint, Telemetry

log = logging.getLogger(__name__)

TELEMETRY_RATE_HZ = 50.0  # position and attitude; as the pymavlink driver asks
_LANDED_RATE_HZ = 5.0  # PX4's default EXTENDED_SYS_STATE rate
_MODE_SHOWN_S = 3.0  # MAVSDK stops its setpoints if OFFBOARD does not show within 3 s


def mavsdk_url(connection: str) -> str:
    """A MAVSDK connection URL from a pymavlink connection string (or a MAVSDK URL)."""
    try:
        return parse_connection(connection).mavsdk_url
    except ConnectionStringError as exc:
        raise LinkError(str(exc)) from None


def _mavsdk_log(level: Any, message: str, file: str | None, line: int) -> bool:
    log.log({0: logging.DEBUG, 1: logging.DEBUG, 2: logging.WARNING}.get(int(level),
            logging.ERROR), "mavsdk: %s", message)
    return True  # suppress MAVSDK's own printing


class MavsdkLink(VehicleLink):
    """A :class:`VehicleLink` over MAVSDK; opens nothing until :meth:`connect`."""

    def __init__(self, connection: str, clock: Clock | None = None) -> None:
        self.connection = connection
        self.url = mavsdk_url(connection)
        self._clock = clock or WallClock()
        self._lock = threading.Lock()  # guards the state below; MAVSDK's callbacks write it
        self._sdk: Any = None
        self._system: Any = None
        self._action: Any = None
        self._offboard: Any = None
        self._telemetry: Any = None
        self._direct: Any = None  # MavlinkDirect, for what no plugin sends (LANDING_TARGET)
        self._kind: AutopilotKind | None = None
        self._vehicle = VehicleState()
        self._armed = False
        self._mode = "UNKNOWN"

    def connect(self, timeout_s: float) -> VehicleInfo:
        from mavsdk import Autopilot, ComponentType, Configuration, ConnectionResult, Mavsdk
        from mavsdk.logging import log_subscribe

        try:
            openable_connection(self.connection)
        except ConnectionStringError as exc:
            raise LinkError(str(exc)) from None

        log_subscribe(_mavsdk_log)
        self._sdk = Mavsdk(Configuration.create_with_component_type(
            ComponentType.COMPANION_COMPUTER))
        result = self._sdk.add_any_connection(self.url)
        if result != ConnectionResult.SUCCESS:
            raise LinkError(f"MAVSDK cannot open {self.url!r}: {ConnectionResult(result).name}")
        system = self._sdk.first_autopilot(timeout_s)
        if system is None:
            self.close()
            raise NoHeartbeat(self.connection, timeout_s, f"MAVSDK listened on {self.url}; is "
                              "the autopilot sending there (PX4 SITL: udpin://0.0.0.0:14540)?")
        self._system = system
        kind = system.autopilot_type()
        self._kind = AutopilotKind.ARDUPILOT if kind == Autopilot.ARDUPILOT else AutopilotKind.PX4
        self._subscribe()
        sysid = int(system.get_system_id())
        log.info("MAVSDK connected to %s on %s (sysid %d)", self._kind.value, self.url, sysid)
        return VehicleInfo(self._kind, sysid, 1, self.connection, "mavsdk")

    def _subscribe(self) -> None:
        from mavsdk.plugins.action import Action
        from mavsdk.plugins.offboard import Offboard
        from mavsdk.plugins.telemetry import Telemetry as TelemetryPlugin

        self._action = Action(self._system)
        self._offboard = Offboard(self._system)
        tel = self._telemetry = TelemetryPlugin(self._system)
        tel.subscribe_position_velocity_ned(self._on_position)
        tel.subscribe_attitude_euler(self._on_attitude)
        tel.subscribe_landed_state(self._on_landed)
        tel.subscribe_armed(self._on_armed)
        tel.subscribe_flight_mode(self._on_mode)
        tel.subscribe_home(self._on_home)
        tel.subscribe_status_text(self._on_text)
        tel.subscribe_health(self._on_health)

    # MAVSDK's callback thread: store and return.
    def _on_position(self, reading: Any, _: Any) -> None:
        position, velocity = reading.position, reading.velocity
        with self._lock:
            self._vehicle.set_position((position.north_m, position.east_m, position.down_m,
                                        velocity.north_m_s, velocity.east_m_s,
                                        velocity.down_m_s), self._clock.now())

    def _on_attitude(self, euler: Any, _: Any) -> None:
        with self._lock:
            self._vehicle.set_attitude(math.radians(float(euler.roll_deg)),
                                       math.radians(float(euler.pitch_deg)),
                                       math.radians(float(euler.yaw_deg)))

    def _on_landed(self, state: Any, _: Any) -> None:
        with self._lock:
            self._vehicle.landed_state = int(state)

    def _on_armed(self, armed: Any, _: Any) -> None:
        with self._lock:
            self._armed = bool(armed)

    def _on_mode(self, mode: Any, _: Any) -> None:
        name = getattr(mode, "name", str(mode))
        with self._lock:
            changed, self._mode = self._mode != name, name
        if changed:
            log.info("flight mode %s", name)

    def _on_home(self, _home: Any, __: Any) -> None:
        with self._lock:
            self._vehicle.home = True

    def _on_health(self, health: Any, _: Any) -> None:
        with self._lock:
            self._vehicle.local_position_ok = bool(health.is_local_position_ok)

    def _on_text(self, text: Any, _: Any) -> None:
        with self._lock:
            self._vehicle.texts.append((self._clock.now(), str(text.text)))
        log.info("autopilot says: %s", text.text)

    def wait_ready(self, timeout_s: float) -> None:
        tel = self._telemetry
        for setter, rate in ((tel.set_rate_position_velocity_ned, TELEMETRY_RATE_HZ),
                             (tel.set_rate_attitude_euler, TELEMETRY_RATE_HZ),
                             (tel.set_rate_landed_state, _LANDED_RATE_HZ)):
            try:
                setter(rate)
            except Exception as exc:  # the vehicle's default rates may do
                log.warning("MAVSDK could not set a telemetry rate: %s", exc)
        start = self._clock.now()
        name = self._kind.value if self._kind else "vehicle"
        report = ReadyReport(name)
        while True:
            waited = self._clock.now() - start
            with self._lock:
                missing = waiting_for(self._vehicle, origin_reported=False)
            report.update(missing, waited)
            if not missing:
                report.ready(waited)
                return
            self.ensure_alive()
            if waited >= timeout_s:
                raise NotReady(f"{name} on {self.url} not ready after {timeout_s:.0f} s: "
                               + "; ".join(missing) + READY_HINT)
            self._clock.sleep(0.05)

    def _refused(self, what: str, exc: Exception, since_s: float,
                 error: type[CommandRefused] = CommandRefused) -> CommandRefused:
        self._clock.sleep(0.1)  # the STATUSTEXT explaining a refusal may trail the ACK
        with self._lock:
            text = self._vehicle.text_since(since_s)
        result = getattr(getattr(exc, "result", None), "name", str(exc))
        return error(what, result, text)

    def _do(self, what: str, call: Any, *args: Any,
            error: type[CommandRefused] = CommandRefused) -> None:
        from mavsdk import MavsdkError

        since = self._clock.now()
        try:
            call(*args)
        except MavsdkError as exc:
            raise self._refused(what, exc, since, error) from None

    def arm(self) -> None:
        self._do("arm", self._action.arm)
        log.info("armed")

    def takeoff(self, altitude_m: float) -> None:
        try:
            self._action.set_takeoff_altitude(altitude_m)
        except Exception as exc:
            log.warning("MAVSDK could not set the take-off altitude (%s): the vehicle's own "
                        "applies", exc)
        self._do("takeoff", self._action.takeoff)
        log.info("taking off to %.2f m", altitude_m)

    def start_offboard(self) -> None:
        """Start offboard and wait for the heartbeat to show it (PX4's 1 Hz heartbeat shows a
        switch up to a second after its ACK, docs/mavlink.md)."""
        self._do("offboard start", self._offboard.start, error=OffboardRejected)
        deadline = self._clock.now() + _MODE_SHOWN_S
        while not self.in_offboard():
            if self._clock.now() >= deadline:
                raise OffboardRejected("offboard start", "accepted, but the heartbeat still "
                                       f"shows {self._mode} after {_MODE_SHOWN_S:.0f} s")
            self._clock.sleep(0.02)
        log.info("offboard started")

    def send_setpoint(self, setpoint: Setpoint) -> None:
        from mavsdk.plugins.offboard import PositionNedYaw, VelocityNedYaw

        yaw = yaw_deg(setpoint.yaw_rad)
        position = PositionNedYaw(setpoint.north_m, setpoint.east_m, setpoint.down_m, yaw)
        velocity = setpoint.velocity_ned_m_s
        try:
            if velocity is None:
                self._offboard.set_position_ned(position)
            else:
                self._offboard.set_position_velocity_ned(position, VelocityNedYaw(*velocity, yaw))
        except Exception as exc:  # MAVSDK refuses while it has no system: the link check says
            log.debug("setpoint not sent: %s", exc)

    def land(self) -> None:
        self._do("land", self._action.land)
        log.info("landing")

    def precision_land(self) -> None:
        if self._kind is AutopilotKind.ARDUPILOT:
            from mavsdk.plugins.param import Param

            precland.check_ardupilot_plnd(Param(self._system))
            self._do("land (precision landing)", self._action.land)
        else:
            precland.px4_precision_land(self._mavlink_direct(), self._sysid())
        log.info("precision landing")

    def send_landing_target(self, marker_ne: tuple[float, float], telemetry: Telemetry) -> None:
        target = landing_target(self._kind or AutopilotKind.PX4, marker_ne, telemetry,
                                int(self._clock.now() * 1e6))
        if target.is_finite() and self._system is not None:
            precland.send_landing_target(self._mavlink_direct(), self._sysid(), target)

    def _mavlink_direct(self) -> Any:
        if self._direct is None:
            from mavsdk.plugins.mavlink_direct import MavlinkDirect

            self._direct = MavlinkDirect(self._system)
        return self._direct

    def _sysid(self) -> int:
        return int(self._system.get_system_id())

    def hold(self) -> None:
        self._do("hold", self._action.hold)

    def disarm(self) -> None:
        self._do("disarm", self._action.disarm)

    def telemetry(self) -> TelemetrySample | None:
        with self._lock:
            return self._vehicle.sample(self.landed)

    def in_offboard(self) -> bool:
        return self._mode == "OFFBOARD"  # MAVSDK shows ArduPilot GUIDED as OFFBOARD too

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def landed(self) -> bool:
        return self._vehicle.landed_state == LANDED_ON_GROUND

    @property
    def flight_mode(self) -> str:
        return self._mode

    def ensure_alive(self) -> None:
        if self._system is None:
            raise LinkLost(f"MAVSDK link {self.url} is closed")
        if not self._system.is_connected():
            raise LinkLost(f"MAVSDK lost the vehicle on {self.url} (no heartbeat for 3 s)")

    def recent_statustexts(self, since_s: float | None = None) -> list[str]:
        with self._lock:
            return self._vehicle.statustexts(since_s)

    def video_stream_uris(self, timeout_s: float) -> list[str]:
        """The MAVLink camera protocol through MavlinkDirect (MAVSDK 4's Camera plugin does
        not ask for VIDEO_STREAM_INFORMATION until it has a camera definition file). Waits on
        the wall clock for MAVSDK's callback thread."""
        from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage

        direct = MavlinkDirect(self._system)
        uris: list[str] = []
        found = threading.Event()

        def on_info(msg: Any, _: Any) -> None:
            try:
                uri = str(json.loads(msg.fields_json).get("uri", ""))
            except ValueError:
                return
            if uri and uri not in uris:
                uris.append(uri)
                log.info("camera %d advertises stream %s", msg.component_id, uri)
                found.set()

        direct.subscribe_message("VIDEO_STREAM_INFORMATION", on_info)
        sysid = int(self._system.get_system_id())
        known = [c for c in self._system.component_ids() if c in CAMERA_COMPIDS]
        order = known + [c for c in CAMERA_COMPIDS if c not in known]
        deadline, legacy = time.monotonic() + timeout_s, False
        while not found.is_set() and time.monotonic() < deadline:
            for compid in order:
                command, p1 = (2504, 0) if legacy else (512, 269)  # legacy, or REQUEST_MESSAGE
                fields = {"target_system": sysid, "target_component": compid,
                          "command": command, "confirmation": 0, "param1": p1,
                          **{f"param{i}": 0 for i in range(2, 8)}}
                try:
                    direct.send_message(MavlinkMessage("COMMAND_LONG", sysid, 195, sysid,
                                                       compid, json.dumps(fields)))
                except Exception as exc:
                    log.debug("camera request not sent: %s", exc)
            legacy = not legacy
            found.wait(0.5)
        return list(uris)

    def close(self) -> None:
        sdk, self._sdk, self._system = self._sdk, None, None
        self._action = self._offboard = self._telemetry = self._direct = None
        if sdk is not None:
            try:
                sdk.destroy()
            except Exception as exc:  # closing must not raise
                log.debug("MAVSDK destroy: %s", exc)
