"""The simulator's ground truth for the camera bridge, when the SITL offers it (pure: parses and
builds messages, decides on the times it is given).

PX4 SIH streams HIL_STATE_QUATERNION (115: ``time_usec``, the true attitude quaternion, lat/lon
in degE7, alt in mm AMSL, velocity in cm/s); ArduPilot SITL streams SIM_STATE (108: q1..q4, lat
and lon in degrees as floats and, in newer MAVLink, ``lat_int``/``lon_int`` in degE7, preferred
when not 0; alt in m AMSL; vn, ve, vd in m/s; no time stamp: its arrival time stands for it).
Both are asked for with SET_MESSAGE_INTERVAL. Their global positions become the vehicle's local
NED frame through HOME_POSITION (home's latitude, longitude, altitude and its local x, y, z),
asked with REQUEST_MESSAGE. :class:`GroundTruth` keeps the samples and says which pose the
bridge renders from: the truth once it arrives, the estimate when none came within ``wait_s``.
docs/sitl.md, 'The true world'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.follow.pose import AttitudeSample, PoseEstimator, PositionSample, TimingParams
from simbridge.follow.pose import normalise as normalised
from simbridge.follow.telemetry import set_message_interval
from simbridge.mavlink.geo import Home
from simbridge.mavlink.messages import Message

M = mavlink2
HIL_STATE_QUATERNION_ID: int = M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION
SIM_STATE_ID: int = M.MAVLINK_MSG_ID_SIM_STATE
TRUTH_NAMES = {HIL_STATE_QUATERNION_ID: "HIL_STATE_QUATERNION", SIM_STATE_ID: "SIM_STATE"}


def truth_message_of(ardupilot: bool) -> int:
    """The ground-truth message of the vehicle's SITL."""
    return SIM_STATE_ID if ardupilot else HIL_STATE_QUATERNION_ID


@dataclass(frozen=True)
class Reference:
    """The local NED frame on Earth: home's global position and its local position."""

    home: Home
    home_ned_m: tuple[float, float, float]

    @classmethod
    def from_home_position(cls, msg: Message) -> Reference:
        """From a HOME_POSITION (lat/lon degE7, alt mm AMSL, x/y/z m in local NED)."""
        return cls(Home(msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1e3),
                   (float(msg.x), float(msg.y), float(msg.z)))

    def to_local(self, lat_deg: float, lon_deg: float, alt_amsl_m: float
                 ) -> tuple[float, float, float]:
        n, e, d = self.home.to_local(lat_deg, lon_deg, alt_amsl_m)
        hn, he, hd = self.home_ned_m
        return hn + n, he + e, hd + d


def truth_samples(msg: Message, reference: Reference, t_local_s: float
                  ) -> tuple[PositionSample, AttitudeSample] | None:
    """The true position and attitude in a HIL_STATE_QUATERNION or SIM_STATE, in the local
    NED frame of ``reference``; None for another message or one not finite."""
    kind = msg.get_type()
    if kind == "HIL_STATE_QUATERNION":
        t_s = msg.time_usec / 1e6
        geo = (msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1e3)
        velocity = (msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0)
        quaternion = tuple(float(c) for c in msg.attitude_quaternion)
    elif kind == "SIM_STATE":
        t_s = t_local_s
        lat_int, lon_int = getattr(msg, "lat_int", 0), getattr(msg, "lon_int", 0)
        geo = (lat_int / 1e7 if lat_int else float(msg.lat),
               lon_int / 1e7 if lon_int else float(msg.lon), float(msg.alt))
        velocity = (float(msg.vn), float(msg.ve), float(msg.vd))
        quaternion = (float(msg.q1), float(msg.q2), float(msg.q3), float(msg.q4))
    else:
        return None
    if not all(math.isfinite(v) for v in (*geo, *velocity, *quaternion)):
        return None
    try:
        q = normalised(quaternion)
    except ValueError:
        return None
    position = reference.to_local(*geo)
    return PositionSample(t_s, position, velocity), AttitudeSample(t_s, q)


def request_home(target: tuple[int, int]) -> Message:
    """REQUEST_MESSAGE HOME_POSITION (answered on the asking link)."""
    return M.MAVLink_command_long_message(
        target[0], target[1], M.MAV_CMD_REQUEST_MESSAGE, 0,
        float(M.MAVLINK_MSG_ID_HOME_POSITION), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TruthParams:
    """How the bridge looks for the simulator's ground truth."""

    wait_s: float = 3.0  # none within this long of the vehicle's first heartbeat: the estimate;
    # 0: never ask (ours)
    rate_hz: float = 50.0  # asked rate, as the estimate's streams (ours)
    retry_s: float = 1.0  # ask again this often until it arrives (ours)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.wait_s) and self.wait_s >= 0):
            raise ValueError(f"truth wait must be >= 0 s, got {self.wait_s!r}")
        if not (0 < self.rate_hz <= 1000 and self.retry_s > 0):
            raise ValueError("truth rate must be in (0, 1000] Hz and its retry > 0 s")


class GroundTruth:
    """The truth's samples, the reference that places them, and the choice of pose source."""

    def __init__(self, params: TruthParams, timing: TimingParams, frame_period_s: float,
                 msg_id: int, found_s: float) -> None:
        self.params = params
        self.msg_id = msg_id
        self.name = TRUTH_NAMES[msg_id]
        self.estimator = PoseEstimator(timing, frame_period_s)
        self.reference: Reference | None = None
        self._found_s = found_s
        self._next_ask_s = found_s
        self.arrived = False  # a sample placed in the local frame has arrived

    def on_message(self, t_local_s: float, msg: Message) -> None:
        """HOME_POSITION sets the reference; the truth's messages become samples."""
        if msg.get_type() == "HOME_POSITION":
            try:
                self.reference = Reference.from_home_position(msg)
            except ValueError:
                return
        elif self.reference is not None and msg.get_type() == self.name:
            samples = truth_samples(msg, self.reference, t_local_s)
            if samples is not None:
                self.estimator.add_position(self.name, t_local_s, samples[0])
                self.estimator.add_attitude(self.name, t_local_s, samples[1])
                self.arrived = True

    def requests_due(self, t_local_s: float, target: tuple[int, int]) -> list[Message]:
        """The truth's SET_MESSAGE_INTERVAL and, without a reference, HOME_POSITION's request,
        every ``retry_s`` until the truth arrives."""
        if self.params.wait_s == 0 or self.arrived or t_local_s < self._next_ask_s:
            return []
        self._next_ask_s = t_local_s + self.params.retry_s
        out = [set_message_interval(target, self.msg_id, self.params.rate_hz)]
        if self.reference is None:
            out.append(request_home(target))
        return out

    def uses_truth(self, t_local_s: float) -> bool | None:
        """True: render from the truth; False: from the estimate; None: still waiting."""
        if self.arrived:
            return True
        if self.params.wait_s == 0 or t_local_s - self._found_s >= self.params.wait_s:
            return False
        return None
