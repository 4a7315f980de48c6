"""The pymavlink driver's message plumbing: the connection, its receive thread and the state.

:class:`PymavlinkConnection` opens a pymavlink connection in MAVLink 2, sends the companion's
HEARTBEAT and, from its receive thread, keeps what the vehicle sends (heartbeat, position,
attitude, landed state, home, COMMAND_ACKs, STATUSTEXTs, PARAM_VALUEs, camera streams) for
:class:`~companion.adapters.pymavlink_link.PymavlinkLink`, the vehicle link that owns it; the
wire protocol is in that module's docstring.

With a signing key (docs/mavlink.md, Signing) it signs every packet it sends (link id 0) and
ignores every packet that is unsigned or wrongly signed (pymavlink hands them over as BAD_DATA):
they are counted in :attr:`PymavlinkConnection.refused` and logged, at most every 5 s.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import math
import select
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from companion.adapters.connection import (
    DEFAULT_BAUD,
    ConnectionStringError,
    openable_connection,
)
from companion.adapters.mavlink_names import mode_name
from companion.adapters.pymavlink_params import PymavlinkParams
from companion.adapters.vehicle_link import (
    AutopilotKind,
    LinkError,
    LinkLost,
    NoHeartbeat,
    VehicleInfo,
)
from companion.adapters.vehicle_state import LANDED_ON_GROUND, VehicleState
from companion.clock import Clock
from redline_mavlink.signing import advance_timestamp, refusal, signing_timestamp

log = logging.getLogger(__name__)

MAV = mavlink2  # message ids, enums and encoders of MAVLink 2 (common + ardupilotmega)
COMPANION_COMPID = 191  # MAV_COMP_ID_ONBOARD_COMPUTER
_STATUSTEXT_CHUNK = 50  # characters in one STATUSTEXT
_REFUSED_LOG_PERIOD_S = 5.0  # ours: one warning per 5 s about packets ignored for signing
_NOT_VEHICLES = {MAV.MAV_TYPE_GCS, MAV.MAV_TYPE_ONBOARD_CONTROLLER, MAV.MAV_TYPE_CAMERA,
                 MAV.MAV_TYPE_GIMBAL, MAV.MAV_TYPE_ADSB}


@dataclass(frozen=True)
class Ack:
    """One COMMAND_ACK, numbered in arrival order from 1."""

    n: int
    t_s: float
    command: int
    result: int
    compid: int


def connection_hint(connection: str) -> str:
    """What to check when nothing answers on ``connection``."""
    kind = connection.split(":", 1)[0]
    if kind == "udpin":
        return ("is the autopilot sending there? PX4 SITL sends its offboard API link to UDP "
                "14540 (+ instance), simbridge too; check the port and that no other program "
                "(QGroundControl, MAVProxy, another companion) already listens on it")
    if kind == "udpout":
        return "is an autopilot listening at that address and port?"
    if kind in ("tcp", "tcpin"):
        return ("is the autopilot serving TCP there? ArduPilot SITL serves 5760 "
                "(simbridge --persona ardupilot too)")
    return ("check the device, its baud rate (ArduPilot SERIALn_BAUD, PX4 MAV_n_RATE / "
            "SER_TELn_BAUD) and that MAVLink 2 is enabled on that port")


def _open(connection: str, source_system: int, timeout_s: float, clock: Clock) -> Any:
    """A pymavlink connection switched to MAVLink 2; TCP connects are retried until the deadline."""
    deadline_s = clock.now() + timeout_s
    try:
        endpoint = openable_connection(connection)
    except ConnectionStringError as exc:
        raise LinkError(str(exc)) from None
    while True:
        try:
            conn = mavutil.mavlink_connection(
                endpoint.pymavlink_device, baud=endpoint.baud or DEFAULT_BAUD,
                source_system=source_system,
                source_component=COMPANION_COMPID, retries=0, autoreconnect=False,
            )
            break
        except (ConnectionRefusedError, TimeoutError) as exc:
            if clock.now() >= deadline_s:
                raise NoHeartbeat(connection, timeout_s, f"{exc.strerror or exc}; "
                                  + connection_hint(connection)) from None
            clock.sleep(0.2)
        except (OSError, ValueError) as exc:
            raise LinkError(f"cannot open MAVLink connection {connection!r}: {exc}") from None
    # mavutil picks MAVLink 1 unless an environment variable says otherwise; use 2 here only.
    conn.mav = MAV.MAVLink(conn, srcSystem=source_system, srcComponent=COMPANION_COMPID)
    conn.mav.robust_parsing = True
    conn.WIRE_PROTOCOL_VERSION = "2.0"
    conn.first_byte = False
    return conn


class PymavlinkConnection:
    """One vehicle over pymavlink: the connection, the receive thread and the newest state.

    The receive thread writes the state attributes under :attr:`cond` and notifies it on news;
    readers hold :attr:`cond` too. Its waits are on the wall clock: it blocks on the socket,
    and :meth:`connect` waits for it.
    """

    def __init__(self, connection: str, params: PymavlinkParams, clock: Clock,
                 packet_sink: Callable[[bytes], None] | None = None,
                 signing_key: bytes | None = None) -> None:
        self.connection, self.params, self._clock = connection, params, clock
        self._packet_sink = packet_sink  # sees every packet sent and received (the .tlog)
        self._signing_key = signing_key
        self.refused = 0  # packets ignored for a missing or wrong signature (rx thread)
        self._refused_logged_s = -math.inf
        self._conn: Any = None
        self._send_lock = threading.Lock()
        self.cond = threading.Condition()  # guards the state below; the rx thread notifies
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.kind: AutopilotKind | None = None  # set by the vehicle's first HEARTBEAT
        self.heartbeats = 0  # the vehicle's heartbeats so far
        self.sysid, self.compid = 0, 0
        self.base_mode, self.custom_mode, self.system_status = 0, 0, 0
        self.heard_s: float | None = None  # the autopilot's last message, of any kind
        self.lost_reason: str | None = None
        self.vehicle = VehicleState()
        self.acks: deque[Ack] = deque(maxlen=100)
        self.ack_count = 0
        self.params_seen: dict[str, float] = {}  # PARAM_VALUE echoes by name
        self.streams: dict[int, list[str]] = {}  # camera compid -> uris
        self.camera_compids: set[int] = set()
        self._chunks: dict[tuple[int, int], dict[int, str]] = {}  # STATUSTEXT being assembled

    @property
    def mav(self) -> Any:
        """The MAVLink 2 encoder of the open connection (``mav.heartbeat_encode`` ...);
        :class:`LinkLost` once closed."""
        if self._conn is None:
            raise LinkLost(f"MAVLink connection {self.connection!r} is closed")
        return self._conn.mav

    @property
    def signing_hint(self) -> str:
        """Why the vehicle may ignore us: it signs its packets and we do not (or "")."""
        conn = self._conn
        if self._signing_key is not None or conn is None or not conn.mav.signing.sig_count:
            return ""
        return ("; the vehicle signs its packets (MAVLink 2 signing) and may ignore unsigned "
                "ones: give its key with --signing-key")

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def landed(self) -> bool:
        landed_state = self.vehicle.landed_state
        if landed_state is not None:  # EXTENDED_SYS_STATE, when the vehicle sends it
            return landed_state == LANDED_ON_GROUND
        # no EXTENDED_SYS_STATE: ArduPilot's heartbeat says STANDBY on the ground
        return bool(self.system_status == MAV.MAV_STATE_STANDBY)

    @property
    def flight_mode(self) -> str:
        if self.kind is None:
            return "UNKNOWN"
        return mode_name(self.kind, self.custom_mode)

    def ack_after(self, n: int, command: int, compid: int) -> Ack | None:
        """The first ACK of ``command`` from ``compid`` (0: any) numbered after ``n``; hold
        :attr:`cond`."""
        return next((a for a in self.acks if a.n > n and a.command == command
                     and (compid == 0 or a.compid == compid)), None)

    # -- connection and receive thread -------------------------------------------------------

    def connect(self, timeout_s: float) -> VehicleInfo:
        """Open the connection, start the receive thread and wait for the vehicle's heartbeat."""
        deadline = time.monotonic() + timeout_s
        self._conn = _open(self.connection, self.params.source_system, timeout_s, self._clock)
        if self._signing_key is not None:
            self._conn.setup_signing(self._signing_key, sign_outgoing=True, link_id=0,
                                     initial_timestamp=signing_timestamp(time.time()))
        self._thread = threading.Thread(target=self._rx_loop, name="mavlink-rx", daemon=True)
        self._thread.start()
        with self.cond:
            self.cond.wait_for(lambda: self.kind is not None,
                               timeout=max(0.0, deadline - time.monotonic()))
            kind, sysid, compid = self.kind, self.sysid, self.compid
        if kind is None:
            self.close()
            hint = connection_hint(self.connection)
            if self.refused:
                hint = (f"{self.refused} packets ignored for a missing or wrong signature: "
                        "does the vehicle sign with the same key?")
            raise NoHeartbeat(self.connection, timeout_s, hint)
        self._conn.mav.srcSystem = sysid
        log.info("connected to %s on %s (sysid %d, compid %d), mode %s", kind.value,
                 self.connection, sysid, compid, self.flight_mode)
        return VehicleInfo(kind, sysid, compid, self.connection, "pymavlink")

    def close(self) -> None:
        """Stop the receive thread and close the connection. Safe to call twice."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        if self._conn is not None:
            with contextlib.suppress(OSError):
                self._conn.close()
            self._conn = None
            if self.refused:
                log.warning("%d packets ignored for a missing or wrong signature", self.refused)

    def _read(self) -> bytes:
        conn = self._conn
        if isinstance(conn, mavutil.mavtcp):
            try:
                data: bytes = conn.port.recv(65536)
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    return b""
                raise
            if not data:
                raise ConnectionResetError(errno.ECONNRESET, "closed by the vehicle")
            return data
        raw = conn.recv() if isinstance(conn, mavutil.mavudp) else conn.recv(4096)
        return raw.encode("latin-1") if isinstance(raw, str) else bytes(raw)

    def _rx_loop(self) -> None:
        next_heartbeat = 0.0
        while not self._stop.is_set():
            now = self._clock.now()
            if now >= next_heartbeat:
                self._send_heartbeat()
                next_heartbeat = now + self.params.heartbeat_period_s
            try:
                ready, _, _ = select.select([self._conn.fd], [], [], 0.05)
                data = self._read() if ready else b""
            except (OSError, ValueError) as exc:
                with self.cond:
                    self.lost_reason = f"connection failed ({exc})"
                    self.cond.notify_all()
                log.error("MAVLink connection %s failed: %s", self.connection, exc)
                return
            if data:
                try:
                    msgs = self._conn.mav.parse_buffer(data) or []
                except Exception as exc:  # a parser error must not kill the link
                    self.vehicle.corrupt += 1
                    log.warning("unparseable MAVLink bytes dropped: %s", exc)
                    continue
                for msg in msgs:
                    if self._packet_sink is not None and msg.get_type() != "BAD_DATA":
                        self._packet_sink(msg.get_msgbuf())
                    self._handle(msg)

    def _handle(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            what = refusal(msg)
            if what is None:
                self.vehicle.corrupt += 1
                return
            self.refused += 1
            if self._clock.now() - self._refused_logged_s >= _REFUSED_LOG_PERIOD_S:
                self._refused_logged_s = self._clock.now()
                log.warning("ignored %s (signing is on; %d ignored so far)", what, self.refused)
            return
        src_sys, src_comp, now = msg.get_srcSystem(), msg.get_srcComponent(), self._clock.now()
        with self.cond:
            if kind == "HEARTBEAT":
                self._on_heartbeat(msg, src_sys, src_comp, now)
            if self.kind is None or src_sys != self.sysid:
                return
            if src_comp == self.compid:
                self.heard_s = now
            if kind == "VIDEO_STREAM_INFORMATION":
                uris = self.streams.setdefault(src_comp, [])
                if msg.uri and msg.uri not in uris:
                    uris.append(msg.uri)
                    log.info("camera %d advertises stream %s", src_comp, msg.uri)
                self.cond.notify_all()
            elif kind == "COMMAND_ACK":
                if msg.target_system in (0, self._conn.mav.srcSystem):
                    self.ack_count += 1
                    self.acks.append(Ack(self.ack_count, now, msg.command, msg.result, src_comp))
                    self.cond.notify_all()
            elif kind == "STATUSTEXT":
                text = self._statustext(src_comp, msg)
                if text is not None:
                    self.vehicle.texts.append((now, text))
                    log.info("autopilot says: %s", text)
            elif src_comp != self.compid:
                return
            elif kind == "LOCAL_POSITION_NED":
                if self.vehicle.set_position((msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz), now):
                    self.cond.notify_all()
            elif kind == "ATTITUDE":
                self.vehicle.set_attitude(msg.roll, msg.pitch, msg.yaw)
            elif kind == "EXTENDED_SYS_STATE":
                self.vehicle.landed_state = int(msg.landed_state)
            elif kind == "HOME_POSITION":
                self.vehicle.home = True
            elif kind == "GPS_GLOBAL_ORIGIN":
                self.vehicle.origin = True
            elif kind in ("EKF_STATUS_REPORT", "ESTIMATOR_STATUS"):
                self.vehicle.estimator = (kind, int(msg.flags))
            elif kind == "PARAM_VALUE":
                self.params_seen[str(msg.param_id)] = float(msg.param_value)
                self.cond.notify_all()

    def _statustext(self, src_comp: int, msg: Any) -> str | None:
        """The whole text, or None while a chunked one (MAVLink 2 ``id`` != 0) is incomplete:
        chunks of 50 characters, the last one shorter."""
        text, text_id = str(msg.text), int(getattr(msg, "id", 0))
        if text_id == 0:
            return text
        key = (src_comp, text_id)
        parts = self._chunks.setdefault(key, {})
        parts[int(getattr(msg, "chunk_seq", 0))] = text
        if len(text) >= _STATUSTEXT_CHUNK:
            return None
        del self._chunks[key]
        return "".join(parts[k] for k in sorted(parts))

    def _on_heartbeat(self, msg: Any, src_sys: int, src_comp: int, now: float) -> None:
        if self.kind is None:
            if msg.type in _NOT_VEHICLES or msg.autopilot not in (
                MAV.MAV_AUTOPILOT_PX4, MAV.MAV_AUTOPILOT_ARDUPILOTMEGA
            ):
                return
            self.kind = (AutopilotKind.PX4 if msg.autopilot == MAV.MAV_AUTOPILOT_PX4
                         else AutopilotKind.ARDUPILOT)
            self.sysid, self.compid = src_sys, src_comp
        if src_sys != self.sysid:
            return
        if msg.type == MAV.MAV_TYPE_CAMERA:
            self.camera_compids.add(src_comp)
        if src_comp != self.compid:
            return
        self.base_mode, self.custom_mode = int(msg.base_mode), int(msg.custom_mode)
        self.system_status = int(msg.system_status)
        self.heartbeats += 1
        self.cond.notify_all()

    def send(self, msg: Any) -> None:
        """Send one encoded message (:class:`LinkLost` once closed); a socket error is dropped."""
        mav = self.mav
        with self._send_lock:
            if self._signing_key is not None:
                advance_timestamp(mav)
            try:
                mav.send(msg)
            except OSError as exc:
                log.debug("send failed: %s", exc)
            else:
                if self._packet_sink is not None:
                    self._packet_sink(msg.get_msgbuf())

    def _send_heartbeat(self) -> None:
        self.send(self._conn.mav.heartbeat_encode(
            MAV.MAV_TYPE_ONBOARD_CONTROLLER, MAV.MAV_AUTOPILOT_INVALID, 0, 0,
            MAV.MAV_STATE_ACTIVE))
