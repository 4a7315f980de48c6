"""What the bridge reads from the vehicle and what it asks of it (pure: builds and parses messages).

Read (from the vehicle's autopilot component only):

* LOCAL_POSITION_NED (32): ``time_boot_ms``, position and velocity in local NED;
* ATTITUDE (30): ``time_boot_ms``, roll, pitch, yaw (ZYX, rad);
* ATTITUDE_QUATERNION (31): ``time_boot_ms``, q1..q4 = (w, x, y, z) body -> local NED;
* ODOMETRY (331) with ``frame_id`` LOCAL_NED (1) (others, e.g. LOCAL_FRD with an arbitrary
  heading, are ignored): ``time_usec``, position, quaternion, and the velocity in
  ``child_frame_id`` (BODY_FRD 12: rotated to NED; LOCAL_NED: as is; else not used).

Asked (the only messages the bridge sends to the autopilot; both only change what is streamed to
the bridge's own link, see docs/sitl.md): SET_MESSAGE_INTERVAL (COMMAND_LONG 511) for
LOCAL_POSITION_NED and ATTITUDE, re-sent every ``retry_s`` while a stream is missing or slower
than frames need, at half the rate after a refusal (never below what frames need); and for an
ArduPilot vehicle, after a first attempt did not help, REQUEST_DATA_STREAM POSITION (6) and
EXTRA1 (10), the stream groups of those two messages.
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.follow.pose import AttitudeSample, PositionSample, Vec3, normalise
from simbridge.mavlink.messages import Message
from simbridge.vehicle.rotation import quaternion_from_euler, rotation_from_quaternion

M = mavlink2
log = logging.getLogger(__name__)

POSITION_ID = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
ATTITUDE_ID = M.MAVLINK_MSG_ID_ATTITUDE
REQUESTED = (POSITION_ID, ATTITUDE_ID)
DATA_STREAM_OF = {  # ArduPilot's stream groups (MAV_DATA_STREAM) holding each message
    POSITION_ID: M.MAV_DATA_STREAM_POSITION,
    ATTITUDE_ID: M.MAV_DATA_STREAM_EXTRA1,
}
NAMES = {POSITION_ID: "LOCAL_POSITION_NED", ATTITUDE_ID: "ATTITUDE"}
_ODOMETRY_FRAMES = frozenset({M.MAV_FRAME_LOCAL_NED})


def position_sample(msg: Message) -> PositionSample | None:
    """The position in a LOCAL_POSITION_NED or ODOMETRY message, or None (other / unusable)."""
    kind = msg.get_type()
    if kind == "LOCAL_POSITION_NED":
        return PositionSample(msg.time_boot_ms / 1e3, (msg.x, msg.y, msg.z),
                              (msg.vx, msg.vy, msg.vz))
    if kind == "ODOMETRY" and msg.frame_id in _ODOMETRY_FRAMES:
        q = _odometry_quaternion(msg)
        if q is None:
            return None
        v: Vec3 | None = (float(msg.vx), float(msg.vy), float(msg.vz))
        if msg.child_frame_id == M.MAV_FRAME_BODY_FRD:
            v = _rotate(rotation_from_quaternion(*q), (float(msg.vx), float(msg.vy),
                                                       float(msg.vz)))
        elif msg.child_frame_id not in _ODOMETRY_FRAMES:
            v = None
        if v is not None and not all(math.isfinite(c) for c in v):
            v = None
        return PositionSample(msg.time_usec / 1e6, (msg.x, msg.y, msg.z), v)
    return None


def attitude_sample(msg: Message) -> AttitudeSample | None:
    """The attitude in an ATTITUDE, ATTITUDE_QUATERNION or ODOMETRY message, or None."""
    kind = msg.get_type()
    try:
        if kind == "ATTITUDE":
            return AttitudeSample(msg.time_boot_ms / 1e3,
                                  quaternion_from_euler(msg.roll, msg.pitch, msg.yaw))
        if kind == "ATTITUDE_QUATERNION":
            return AttitudeSample(msg.time_boot_ms / 1e3,
                                  normalise((msg.q1, msg.q2, msg.q3, msg.q4)))
    except ValueError:
        return None
    if kind == "ODOMETRY" and msg.frame_id in _ODOMETRY_FRAMES:
        q = _odometry_quaternion(msg)
        return None if q is None else AttitudeSample(msg.time_usec / 1e6, q)
    return None


def _rotate(r: tuple[Vec3, Vec3, Vec3], v: Vec3) -> Vec3:
    return (r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
            r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
            r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2])


def _odometry_quaternion(msg: Message) -> tuple[float, float, float, float] | None:
    try:
        return normalise(float(c) for c in msg.q)
    except ValueError:  # NaN quaternion: "unknown" in the ODOMETRY definition
        return None


def set_message_interval(target: tuple[int, int], msg_id: int, rate_hz: float) -> Message:
    """COMMAND_LONG SET_MESSAGE_INTERVAL: ``msg_id`` every 1/rate_hz s, to this link."""
    return M.MAVLink_command_long_message(
        target[0], target[1], M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
        float(msg_id), 1e6 / rate_hz, 0.0, 0.0, 0.0, 0.0, 0.0,  # p7 0: the stack's default target
    )


def request_data_stream(target: tuple[int, int], stream_id: int, rate_hz: float) -> Message:
    """REQUEST_DATA_STREAM (MAVLink 1 era; ArduPilot still honours it per link)."""
    return M.MAVLink_request_data_stream_message(
        target[0], target[1], stream_id, max(1, min(65535, round(rate_hz))), 1
    )


@dataclass(frozen=True)
class RequestParams:
    """How the bridge asks for telemetry."""

    rate_hz: float = 50.0  # asked rate; PX4 SITL's GCS link streams these two at 50 Hz (ours)
    retry_s: float = 2.0  # re-ask this often while a stream is missing or slow (ours)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 1000):
            raise ValueError(f"telemetry rate must be in (0, 1000] Hz, got {self.rate_hz!r}")
        if not (math.isfinite(self.retry_s) and self.retry_s > 0):
            raise ValueError(f"retry_s must be > 0, got {self.retry_s!r}")


@dataclass
class _Asked:
    rate_hz: float
    attempts: int = 0
    next_s: float = 0.0
    warned: bool = False


@dataclass
class StreamRequester:
    """Decides when to (re)ask for each stream; see the module docstring."""

    params: RequestParams
    needed_hz: float  # the slowest rate frames tolerate
    ardupilot: bool = False
    _asked: dict[int, _Asked] = field(default_factory=dict)
    _pending: deque[int] = field(default_factory=deque)  # SET_MESSAGE_INTERVALs not yet ACKed

    def __post_init__(self) -> None:
        for msg_id in REQUESTED:
            self._asked[msg_id] = _Asked(max(self.params.rate_hz, self.needed_hz))

    def due(self, t_s: float, target: tuple[int, int], rates_hz: dict[int, float]
            ) -> list[Message]:
        """Requests to send now, given each stream's measured rate (Hz) over the last second."""
        out: list[Message] = []
        for msg_id, asked in self._asked.items():
            rate = rates_hz.get(msg_id, 0.0)
            if rate >= self.needed_hz or t_s < asked.next_s:
                continue
            if asked.attempts == 3 and not asked.warned:
                asked.warned = True
                others_fine = any(rates_hz.get(m, 0.0) >= self.needed_hz
                                  for m in self._asked if m != msg_id)
                if rate == 0.0 and msg_id == POSITION_ID and others_fine:
                    log.info("no LOCAL_POSITION_NED yet while ATTITUDE streams: the autopilot "
                             "has no local position estimate yet (ArduPilot sends it once its "
                             "EKF has an origin, usually after GPS lock); still asking")
                else:
                    log.warning(
                        "%s arrives at %.1f Hz after %d requests for %.0f Hz; frames need >= "
                        "%.0f Hz: raise its rate on this link (ArduPilot: SRn_POSITION / "
                        "SRn_EXTRA1 of the port; PX4: 'mavlink stream -u PORT -s %s -r 50' in "
                        "the pxh shell)", NAMES[msg_id], rate, asked.attempts, asked.rate_hz,
                        self.needed_hz, NAMES[msg_id])
            elif asked.attempts == 0:
                log.info("asking for %s at %.0f Hz (SET_MESSAGE_INTERVAL)", NAMES[msg_id],
                         asked.rate_hz)
            if not out:
                self._pending.clear()  # a new batch: ACKs of an older one will not come now
            out.append(set_message_interval(target, msg_id, asked.rate_hz))
            self._pending.append(msg_id)
            if self.ardupilot and asked.attempts >= 1:
                out.append(request_data_stream(target, DATA_STREAM_OF[msg_id], asked.rate_hz))
            asked.attempts += 1
            asked.next_s = t_s + self.params.retry_s
        return out

    def on_ack(self, result: int) -> None:
        """A COMMAND_ACK for SET_MESSAGE_INTERVAL: the stack answers in order, so it is for the
        oldest request of the last batch. A refusal halves that stream's asked rate (never
        below what frames need)."""
        if not self._pending:
            return
        msg_id = self._pending.popleft()
        if result in (M.MAV_RESULT_ACCEPTED, M.MAV_RESULT_IN_PROGRESS):
            return
        asked = self._asked[msg_id]
        lower = max(self.needed_hz, asked.rate_hz / 2)
        log.info("SET_MESSAGE_INTERVAL %s at %.0f Hz refused (result %d); asking %.0f Hz next",
                 NAMES[msg_id], asked.rate_hz, result, lower)
        asked.rate_hz = lower

    def asked_hz(self, msg_id: int) -> float:
        return self._asked[msg_id].rate_hz
