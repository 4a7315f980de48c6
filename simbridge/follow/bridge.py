"""The camera bridge's loop: one thread, the wall clock injected, no locks.

Each :meth:`FollowBridge.step`:

1. reads every waiting MAVLink message: the first HEARTBEAT naming an autopilot chooses the
   vehicle (its system id becomes ours); the vehicle's LOCAL_POSITION_NED, ATTITUDE,
   ATTITUDE_QUATERNION and ODOMETRY feed the :class:`~simbridge.follow.pose.PoseEstimator`;
   camera-protocol commands addressed to our component (or broadcast camera requests) go to
   :class:`simbridge.mavlink.camera_component.CameraComponent`; a HEARTBEAT of another camera
   with our component id is a :class:`CameraConflictError`; everything else is ignored;
2. sends the camera's 1 Hz HEARTBEAT and, while telemetry is missing or slow, the stream
   requests of :class:`~simbridge.follow.telemetry.StreamRequester` (the only messages sent to
   the autopilot: the bridge never commands the vehicle);
3. at every capture time (every ``1 / rate_hz`` s of the local clock) queues a frame, and
   ``latency_s`` later renders it from the pose interpolated at the capture time and publishes
   it. When the pose cannot be trusted (telemetry missing, stale or too slow for the frame rate)
   the frame is withheld: no fresh frames are served, and the log says why, when it starts,
   every ``report_period_s`` while it lasts, and when frames resume.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from pymavlink.dialects.v20 import all as mavlink2

from simbridge.follow.landing import TouchdownWatch
from simbridge.follow.pose import (
    FollowError,
    NoTelemetryError,
    PoseEstimator,
    TelemetryUnavailableError,
    TimingParams,
    TrackPlacement,
)
from simbridge.follow.telemetry import (
    ATTITUDE_ID,
    POSITION_ID,
    RequestParams,
    StreamRequester,
    attitude_sample,
    position_sample,
)
from simbridge.follow.truth import GroundTruth, TruthParams, truth_message_of
from simbridge.mavlink.camera_component import CameraComponent, is_camera_command
from simbridge.mavlink.messages import Message
from simbridge.sensors.camera import Camera, RenderError
from simbridge.sensors.frame_queue import FrameQueue, FrameSink

M = mavlink2
log = logging.getLogger(__name__)

_TELEMETRY = frozenset({"LOCAL_POSITION_NED", "ATTITUDE", "ATTITUDE_QUATERNION", "ODOMETRY"})
_AUTOPILOT_NAMES = {M.MAV_AUTOPILOT_PX4: "PX4", M.MAV_AUTOPILOT_ARDUPILOTMEGA: "ArduPilot"}


class NoVehicleError(FollowError):
    """No autopilot HEARTBEAT on the connection within the timeout."""


class CameraConflictError(FollowError):
    """Another camera component already uses our (system, component) id on this link."""


class VehicleLinkLostError(FollowError):
    """The vehicle closed the connection (or it failed)."""


class Link(Protocol):
    """What the bridge needs of its link (:class:`simbridge.mavlink.link.MavlinkLink`, which
    raises :class:`VehicleLinkLostError` when opened with it as ``tcp_lost_error``)."""

    name: str

    def poll(self) -> list[Message]: ...

    def send(self, msg: Message, compid: int) -> None: ...

    def set_sysid(self, sysid: int) -> None: ...


@dataclass(frozen=True)
class FollowParams:
    """Everything the bridge decides besides the camera (CameraParams) and the track."""

    timing: TimingParams = field(default_factory=TimingParams)
    requests: RequestParams = field(default_factory=RequestParams)
    truth: TruthParams = field(default_factory=TruthParams)  # the SITL's ground truth
    # Track's (0, 0) in the vehicle's local frame, m; None: where the vehicle is at start.
    origin_ne_m: tuple[float, float] | None = None
    yaw_rad: float = 0.0  # the track's north axis, clockwise from local north
    floor_down_m: float = 0.0  # local down of the floor: PX4/ArduPilot's local origin height
    compid: int = M.MAV_COMP_ID_CAMERA  # 100, the first camera id (docs/mavlink.md)
    sysid: int | None = None  # None: the vehicle's (a camera shares its autopilot's id)
    heartbeat_period_s: float = 1.0  # MAVLink heartbeat convention
    vehicle_timeout_s: float = 3.0  # silence after which the vehicle is said lost (MAVSDK's 3 s)
    report_period_s: float = 10.0  # statistics and "still not serving" reminders (ours)
    max_sleep_s: float = 0.002  # read the link at least this often (ours; << 50 Hz telemetry)

    def __post_init__(self) -> None:
        if not 100 <= self.compid <= 105:
            raise ValueError(f"camera component id must be in 100..105 (MAV_COMP_ID_CAMERA.."
                             f"CAMERA6), got {self.compid}")
        if self.sysid is not None and not 1 <= self.sysid <= 255:
            raise ValueError(f"system id must be in 1..255, got {self.sysid}")
        for name in ("heartbeat_period_s", "vehicle_timeout_s", "report_period_s",
                     "max_sleep_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        TrackPlacement(self.origin_ne_m or (0.0, 0.0), self.yaw_rad, self.floor_down_m)


@dataclass
class FollowStats:
    """What a run did (the exit log line, tests)."""

    frames_served: int = 0
    frames_interpolated: int = 0
    frames_withheld: int = 0
    camera_requests: int = 0
    stream_requests: int = 0
    messages: int = 0
    last_refusal: str | None = None  # why the last withheld frame was withheld
    refusal_kinds: dict[str, int] = field(default_factory=dict)


class FollowBridge:
    """See the module docstring. ``clock`` is local monotonic time in seconds."""

    def __init__(
        self,
        params: FollowParams,
        link: Link,
        camera: Camera,
        frame_sink: FrameSink,
        component: CameraComponent,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.params = params
        self.link = link
        self.camera = camera
        self.frame_sink = frame_sink
        self.component = component
        self._clock = clock
        self._sleep = sleep
        self.period_s = camera.params.period_s
        self.latency_s = camera.params.latency_s
        self.estimator = PoseEstimator(params.timing, self.period_s)
        self.requester = StreamRequester(params.requests, 1.0 / self.estimator.max_gap_s)
        self.stats = FollowStats()
        self.vehicle: tuple[int, int] | None = None
        self.autopilot = "autopilot"
        self.placement: TrackPlacement | None = None
        self.truth: GroundTruth | None = None  # from the vehicle's first HEARTBEAT
        marker = camera.floor_map.track.marker.centre
        self.landing = TouchdownWatch((marker[0], marker[1]))  # judged on the rendered pose
        self._source: PoseEstimator | None = None  # the one frames are rendered from
        if params.origin_ne_m is not None:
            self.placement = TrackPlacement(params.origin_ne_m, params.yaw_rad,
                                            params.floor_down_m)
        self._sysid = params.sysid
        self._t0 = clock()
        self._next_heartbeat = self._t0
        self._frame_queue: FrameQueue[None] | None = None  # from the vehicle's first HEARTBEAT
        self._vehicle_seen_s = self._t0
        self._vehicle_silent = False
        self._serving = False
        self._withheld_since: float | None = None
        self._withheld_kind: str | None = None
        self._next_reminder = 0.0
        self._next_report = self._t0 + params.report_period_s

    # -- the loop ---------------------------------------------------------------------------

    def run(self, stop: threading.Event, duration_s: float | None = None,
            connect_timeout_s: float = 30.0) -> FollowStats:
        """Step until ``stop`` is set or ``duration_s`` passed; raises :class:`NoVehicleError`."""
        start = self._clock()
        while not stop.is_set():
            now = self._clock()
            if duration_s is not None and now - start >= duration_s:
                break
            if self.vehicle is None and now - start > connect_timeout_s:
                raise NoVehicleError(
                    f"no autopilot HEARTBEAT on {self.link.name!r} within "
                    f"{connect_timeout_s:.0f} s: is the vehicle running, and is this a spare "
                    "port of it (ArduPilot SITL: tcp:127.0.0.1:5762; PX4 SITL: "
                    "udpin:127.0.0.1:14550 with no ground station on it)?"
                )
            due = self.step(now)
            self._sleep(min(self.params.max_sleep_s, max(0.0, due - self._clock())))
        return self.stats

    def step(self, now: float) -> float:
        """One turn at local time ``now``; returns when the next frame event is due."""
        for msg in self.link.poll():
            self.stats.messages += 1
            self._on_message(now, msg)
        if self._sysid is not None and now >= self._next_heartbeat:
            self.link.send(self.component.heartbeat(), self.params.compid)
            self._next_heartbeat = max(self._next_heartbeat + self.params.heartbeat_period_s,
                                       now)
        if self.vehicle is None:
            return now + self.params.max_sleep_s
        self._watch_vehicle(now)
        pos_hz, att_hz = self.estimator.rate_hz(now)
        rates = {POSITION_ID: pos_hz, ATTITUDE_ID: att_hz}
        if not self._vehicle_silent:  # asking a silent vehicle proves nothing about rates
            # the truth's requests after the estimate's: their ACKs come in that order
            assert self.truth is not None
            for m in [*self.requester.due(now, self.vehicle, rates),
                      *self.truth.requests_due(now, self.vehicle)]:
                self.stats.stream_requests += 1
                self.link.send(m, self.params.compid)
        self._frames(now)
        if now >= self._next_report:
            self._report(now)
        return self._frame_queue.next_event() if self._frame_queue is not None else now

    # -- messages ---------------------------------------------------------------------------

    def _on_message(self, now: float, msg: Message) -> None:
        kind = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "HEARTBEAT":
            self._on_heartbeat(now, msg, src)
            return
        if self.vehicle is None:
            return
        if src == self.vehicle and self.truth is not None:
            self.truth.on_message(now, msg)
        if src == self.vehicle and kind in _TELEMETRY:
            p = position_sample(msg)
            if p is not None:
                self.estimator.add_position(kind, now, p)
            q = attitude_sample(msg)
            if q is not None:
                self.estimator.add_attitude(kind, now, q)
        elif kind == "COMMAND_ACK":
            if (src == self.vehicle and msg.command == M.MAV_CMD_SET_MESSAGE_INTERVAL
                    and msg.target_system == self._sysid
                    and msg.target_component == self.params.compid):
                self.requester.on_ack(int(msg.result))
        elif kind in ("COMMAND_LONG", "COMMAND_INT") and self._for_camera(msg):
            self.stats.camera_requests += 1
            compid = self.params.compid
            self.component.handle(now - self._t0, msg, lambda m: self.link.send(m, compid))

    def _for_camera(self, msg: Message) -> bool:
        if msg.target_system not in (0, self._sysid):
            return False
        return bool(msg.target_component == self.params.compid
                    or (msg.target_component == 0 and is_camera_command(msg)))

    def _on_heartbeat(self, now: float, msg: Message, src: tuple[int, int]) -> None:
        if (msg.type == M.MAV_TYPE_CAMERA and src[1] == self.params.compid
                and src[0] in (self._sysid, self.vehicle[0] if self.vehicle else None)):
            raise CameraConflictError(
                f"another camera component already answers as {src[0]}/{src[1]} on "
                f"{self.link.name!r}: if it is simbridge serve's own camera, start serve with "
                "--no-video; else give this bridge another --compid (101..105)"
            )
        if self.vehicle is None and msg.autopilot != M.MAV_AUTOPILOT_INVALID:
            self.vehicle = src
            self.autopilot = _AUTOPILOT_NAMES.get(int(msg.autopilot),
                                                  f"autopilot type {msg.autopilot}")
            self.requester.ardupilot = msg.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
            self.truth = GroundTruth(self.params.truth, self.params.timing, self.period_s,
                                     truth_message_of(self.requester.ardupilot), now)
            if self._sysid is None:
                self._sysid = src[0]
            self.link.set_sysid(self._sysid)
            self.component.sysid = self._sysid
            period = self.period_s
            self._frame_queue = FrameQueue(lambda n: now + n * period, self.latency_s,
                                           slack=1e-9)
            log.info("following the %s vehicle %d/%d on %s; camera component %d/%d",
                     self.autopilot, src[0], src[1], self.link.name, self._sysid,
                     self.params.compid)
        if src == self.vehicle:
            self._vehicle_seen_s = now

    def _watch_vehicle(self, now: float) -> None:
        silent = now - self._vehicle_seen_s > self.params.vehicle_timeout_s
        if silent and not self._vehicle_silent:
            log.warning("no HEARTBEAT from the vehicle for %.1f s on %s",
                        now - self._vehicle_seen_s, self.link.name)
        elif self._vehicle_silent and not silent:
            log.info("the vehicle's HEARTBEAT is back")
        self._vehicle_silent = silent

    # -- frames -----------------------------------------------------------------------------

    def _frames(self, now: float) -> None:
        assert self._frame_queue is not None
        for captured, _ in self._frame_queue.step(now, _nothing):
            self._deliver(captured, now)

    def _deliver(self, t_capture: float, now: float) -> None:
        try:
            source = self._pose_source(now)
            if self.placement is None:
                self.placement = self._place_track(source)
            pose = source.pose_at(t_capture)
            position, rotation = self.placement.to_track(pose.position_ned_m,
                                                         pose.rotation_body_to_ned())
            frame = self.camera.render(position, rotation)
            error = self.landing.add((position[0], position[1], position[2]), pose.sources[0])
            if error is not None:
                log.info("touch-down (pose from %s): %.1f cm from the marker's centre",
                         pose.sources[0], 100 * error)
        except TelemetryUnavailableError as exc:
            self._withhold(now, exc.kind, exc.reason)
            return
        except RenderError as exc:
            self._withhold(now, "unrenderable", f"pose not renderable: {exc}")
            return
        self.frame_sink(frame, t_capture - self._t0)
        self.stats.frames_served += 1
        if pose.extrapolated_s == 0.0:
            self.stats.frames_interpolated += 1
        if not self._serving:
            if self._withheld_since is None or self.stats.frames_served == 1:
                log.info("serving frames (pose from %s + %s)", *pose.sources)
            else:
                log.info("serving frames again after %.1f s without", now - self._withheld_since)
            self._serving = True
            self._withheld_since = None
            self._withheld_kind = None

    def _pose_source(self, now: float) -> PoseEstimator:
        """The simulator's ground truth once it arrives, the estimate if none came in time."""
        assert self.truth is not None
        truth = self.truth.uses_truth(now)
        if truth is None:
            raise NoTelemetryError(f"waiting up to {self.params.truth.wait_s:g} s for the "
                                   f"simulator's ground truth ({self.truth.name})")
        source = self.truth.estimator if truth else self.estimator
        if source is not self._source:
            log.info("rendering from %s", f"the simulator's ground truth ({self.truth.name})"
                     if truth else f"the autopilot's estimate: no {self.truth.name} within "
                     f"{self.params.truth.wait_s:g} s")
            self._source = source
        return source

    def _place_track(self, source: PoseEstimator) -> TrackPlacement:
        first = source.newest_position()
        if first is None:
            raise NoTelemetryError("waiting for the vehicle's first position to place the track "
                              "under it")
        p = self.params
        placement = TrackPlacement((first.position_ned_m[0], first.position_ned_m[1]),
                                   p.yaw_rad, p.floor_down_m)
        log.info("track origin at the vehicle's position: local N %.2f m, E %.2f m; yaw "
                 "%.1f deg; floor at local down %.2f m", *placement.origin_ne_m,
                 math.degrees(p.yaw_rad), p.floor_down_m)
        return placement

    def _withhold(self, now: float, kind: str, reason: str) -> None:
        s = self.stats
        s.frames_withheld += 1
        s.last_refusal = reason
        s.refusal_kinds[kind] = s.refusal_kinds.get(kind, 0) + 1
        started = s.frames_served == 0
        if self._serving or self._withheld_since is None:
            self._withheld_since = now
        if self._serving or kind != self._withheld_kind or now >= self._next_reminder:
            level = logging.INFO if started and kind == "missing" else logging.WARNING
            since = now - self._withheld_since
            log.log(level, "not serving frames%s: %s",
                    f" ({since:.1f} s so far)" if since >= 1.0 else "", reason)
            self._next_reminder = now + min(5.0, self.params.report_period_s)
        self._serving = False
        self._withheld_kind = kind

    def _report(self, now: float) -> None:
        s = self.stats
        pos_hz, att_hz = self.estimator.rate_hz(now)
        log.info("frames: %d served (%d interpolated), %d withheld; telemetry: position "
                 "%.0f Hz, attitude %.0f Hz; %d camera requests answered", s.frames_served,
                 s.frames_interpolated, s.frames_withheld, pos_hz, att_hz, s.camera_requests)
        self._next_report = now + self.params.report_period_s


def _nothing(_: float) -> None:
    """The bridge renders a frame when it is delivered (the pose needs later telemetry)."""
