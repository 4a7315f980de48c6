"""The real-time mission (companion.runtime) over an in-memory vehicle link, on a fast clock.

The fake link is a kinematic vehicle with an autopilot's rules (take-off, OFFBOARD needs a prior
stream, land, disarm only on the ground); the fake pilot says FOLLOWING once airborne and seeing
frames, then LANDING. These tests pin the runtime's sequencing and its reactions to trouble;
the end-to-end flights in tests/e2e prove the same over real sockets.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
from numpy.typing import NDArray

from companion.adapters.camera import CameraError, Frame
from companion.adapters.vehicle_link import (
    AutopilotKind,
    CommandRefused,
    NoHeartbeat,
    NotReady,
    OffboardRejected,
    TelemetrySample,
    VehicleInfo,
    VehicleLink,
)
from companion.core.params import PilotParams
from companion.core.types import Decision, MissionState, Setpoint, Telemetry
from companion.runtime.context import FrameSourceLike
from companion.runtime.mission import Mission
from companion.runtime.outcome import ExitCode, Outcome
from companion.runtime.params import RuntimeParams

SPEED = 20.0  # the fake clock runs this many times faster than the wall clock


class FastClock:
    def now(self) -> float:
        return time.monotonic() * SPEED

    def sleep(self, seconds: float) -> None:
        time.sleep(max(0.0, seconds) / SPEED)


@dataclass
class Faults:
    refuse_arm: bool = False
    refuse_offboard: bool = False
    refuse_land_times: int = 0
    leave_offboard_after_s: float | None = None  # seconds in OFFBOARD, then HOLD (failsafe)
    telemetry_stops_after_s: float | None = None  # seconds after take-off


@dataclass
class FakeLink(VehicleLink):
    clock: FastClock
    faults: Faults = field(default_factory=Faults)
    calls: list[tuple[float, str]] = field(default_factory=list)
    setpoints: list[tuple[float, Setpoint]] = field(default_factory=list)
    mode: str = "HOLD"
    _armed: bool = False
    height: float = 0.0
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _last_s: float | None = None
    _offboard_s: float | None = None
    _takeoff_s: float | None = None
    _target_h: float = 0.0
    _down_s: float | None = None

    def _call(self, name: str) -> float:
        now = self.clock.now()
        self._advance(now)
        self.calls.append((now, name))
        return now

    def _advance(self, now: float) -> None:
        with self._lock:
            dt = 0.0 if self._last_s is None else now - self._last_s
            self._last_s = now
            step = 1.0 * dt  # 1 m/s up and down
            if self.mode in ("TAKEOFF", "OFFBOARD", "HOLD") and self._armed:
                self.height += max(-step, min(step, self._target_h - self.height))
            elif self.mode == "LAND":
                self.height = max(0.0, self.height - step)
                if self.height == 0.0:  # PX4 COM_DISARM_LAND: auto-disarm 2 s after touch-down
                    self._down_s = now if self._down_s is None else self._down_s
                    self._armed = self._armed and now - self._down_s < 2.0
            f = self.faults
            if (self.mode == "OFFBOARD" and f.leave_offboard_after_s is not None
                    and self._offboard_s is not None
                    and now - self._offboard_s > f.leave_offboard_after_s):
                self.mode = "HOLD"

    def names(self) -> list[str]:
        return [n for _, n in self.calls]

    def connect(self, timeout_s: float) -> VehicleInfo:
        self._call("connect")
        return VehicleInfo(AutopilotKind.PX4, 1, 1, "fake", "fake")

    def wait_ready(self, timeout_s: float) -> None:
        self._call("wait_ready")

    def telemetry(self) -> TelemetrySample | None:
        now = self.clock.now()
        self._advance(now)
        stop = self.faults.telemetry_stops_after_s
        if stop is not None and self._takeoff_s is not None and now - self._takeoff_s > stop:
            now = self._takeoff_s + stop  # the last sample is getting old
        return TelemetrySample(now, Telemetry((0.0, 0.0, -self.height), (0.0, 0.0, 0.0), 0.0,
                                              self.landed))

    def arm(self) -> None:
        self._call("arm")
        if self.faults.refuse_arm:
            raise CommandRefused("COMPONENT_ARM_DISARM", "DENIED", "Arming denied: no fun")
        self._armed = True

    def takeoff(self, altitude_m: float) -> None:
        self._takeoff_s = self._call("takeoff")
        self.mode, self._target_h = "TAKEOFF", altitude_m

    def start_offboard(self) -> None:
        now = self._call("start_offboard")
        recent = [t for t, _ in self.setpoints if t > now - 1.0]
        if self.faults.refuse_offboard or len(recent) < 3:
            raise OffboardRejected("DO_SET_MODE OFFBOARD", "TEMPORARILY_REJECTED",
                                   "Offboard refused: no setpoint stream")
        self.mode, self._offboard_s = "OFFBOARD", now

    def send_setpoint(self, setpoint: Setpoint) -> None:
        self.setpoints.append((self.clock.now(), setpoint))

    def land(self) -> None:
        self._call("land")
        if self.faults.refuse_land_times > 0:
            self.faults.refuse_land_times -= 1
            raise CommandRefused("NAV_LAND", "TEMPORARILY_REJECTED")
        self.mode = "LAND"

    def hold(self) -> None:
        self._call("hold")
        self.mode = "HOLD"

    def disarm(self) -> None:
        self._call("disarm")
        if not self.landed:
            raise CommandRefused("COMPONENT_ARM_DISARM", "DENIED")
        self._armed = False

    def in_offboard(self) -> bool:
        self._advance(self.clock.now())
        return self.mode == "OFFBOARD"

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def landed(self) -> bool:
        return self.height <= 0.0

    @property
    def flight_mode(self) -> str:
        return self.mode

    def ensure_alive(self) -> None:
        pass

    def recent_statustexts(self, since_s: float | None = None) -> list[str]:
        return ["Failsafe: offboard lost"] if self.faults.leave_offboard_after_s else []

    def video_stream_uris(self, timeout_s: float) -> list[str]:
        return []

    def close(self) -> None:
        self.calls.append((self.clock.now(), "close"))


class FakeSource:
    """A 5 Hz camera on the fake clock."""

    def __init__(self, clock: FastClock) -> None:
        self.clock = clock
        self.t0 = clock.now()

    def latest(self) -> Frame | None:
        seq = int((self.clock.now() - self.t0) * 5) + 1
        return Frame(seq, self.t0 + (seq - 1) / 5, np.zeros((120, 160, 3), np.uint8))

    def wait_newer(self, seq: int, timeout_s: float) -> bool:
        due_s = self.t0 + seq / 5 - self.clock.now()  # when frame seq + 1 arrives
        self.clock.sleep(min(timeout_s, due_s))
        return due_s <= timeout_s

    def close(self) -> None:
        pass


class FakePilot:
    """TAKEOFF until 1 m up with frames, FOLLOWING for ``follow_s``, then ``end`` (a landing)."""

    def __init__(self, follow_s: float = 3.0, end: MissionState = MissionState.LANDING,
                 reason: str | None = None) -> None:
        self.state = MissionState.TAKEOFF
        self.follow_s, self.end, self.reason = follow_s, end, reason
        self._since = 0.0
        self._frames = 0

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> object:
        self._frames += 1
        return None

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        if self.state is MissionState.TAKEOFF and telemetry.height_m >= 1.0 and self._frames:
            self.state, self._since = MissionState.FOLLOWING, t_s
        elif self.state is MissionState.FOLLOWING and t_s - self._since >= self.follow_s:
            self.state = self.end
        elif self.state is self.end and telemetry.landed:
            self.state = MissionState.LANDED
        land = self.state in (self.end, MissionState.LANDED)
        return Decision(t_s, self.state, Setpoint(0.1 * t_s, 0.0, -1.1, 0.0), land,
                        self.reason if land else None)


def fly(link: FakeLink, pilot: FakePilot | None = None, on_interrupt: str = "land",
        interrupt_after: str | None = None, camera_error: bool = False) -> Outcome:
    clock = link.clock

    def camera(_: VehicleLink) -> tuple[FrameSourceLike, Frame]:
        if camera_error:
            raise CameraError("no camera here")
        source = FakeSource(clock)
        frame = source.latest()
        assert frame is not None
        return source, frame

    mission = Mission(link, camera, PilotParams(), RuntimeParams(on_interrupt=on_interrupt,
                      max_time_s=60.0), clock, lambda p, w, h: pilot or FakePilot())
    if interrupt_after is not None:
        def watch() -> None:
            while interrupt_after not in link.names():
                time.sleep(0.001)
            time.sleep(0.5 / SPEED)
            mission.interrupt()
        threading.Thread(target=watch, daemon=True).start()
    return mission.run()


def test_mission_sequence_streams_before_offboard_and_lands_disarmed() -> None:
    link = FakeLink(FastClock())
    out = fly(link)
    assert out.code is ExitCode.OK, out.summary_line()
    names = link.names()
    assert names[:4] == ["connect", "wait_ready", "arm", "takeoff"]
    assert names.index("start_offboard") < names.index("land") < names.index("disarm")
    assert names[-1] == "close"
    first_sp = link.setpoints[0][0]
    offboard_s = next(t for t, n in link.calls if n == "start_offboard")
    takeoff_s = next(t for t, n in link.calls if n == "takeoff")
    assert first_sp - takeoff_s >= 0.8  # streaming starts once the take-off reached ~1 m
    assert offboard_s - first_sp >= RuntimeParams().offboard_prestream_s
    land_s = next(t for t, n in link.calls if n == "land")
    assert all(t <= land_s + 0.05 for t, _ in link.setpoints)  # the stream stops at LAND
    rate = len([t for t, _ in link.setpoints if offboard_s < t < land_s]) / (land_s - offboard_s)
    assert rate >= 20.0  # PX4 needs > 2 Hz, MAVSDK-like clients send 20 Hz; we send 50
    assert out.touchdown_ne_m == (0.0, 0.0) and out.mission_time_s is not None
    assert "landed on the marker" in out.summary_line()


def test_offboard_refused_lands_and_exits_7_with_the_reason() -> None:
    link = FakeLink(FastClock(), Faults(refuse_offboard=True))
    out = fly(link)
    assert out.code is ExitCode.OFFBOARD_REJECTED
    assert "Offboard refused: no setpoint stream" in out.message
    assert "land" in link.names() and out.touchdown_ne_m is not None


def test_arm_refused_exits_6_and_never_takes_off() -> None:
    link = FakeLink(FastClock(), Faults(refuse_arm=True))
    out = fly(link)
    assert out.code is ExitCode.COMMAND_REFUSED
    assert "Arming denied: no fun" in out.message
    assert "takeoff" not in link.names() and not link.setpoints


def test_leaving_offboard_stops_commanding_and_exits_8() -> None:
    link = FakeLink(FastClock(), Faults(leave_offboard_after_s=0.3))
    out = fly(link, FakePilot(follow_s=30.0))
    assert out.code is ExitCode.LEFT_OFFBOARD
    assert "now HOLD" in out.message and "Failsafe: offboard lost" in out.message
    assert "land" not in link.names()  # the autopilot (or the pilot) is in charge now
    n = len(link.setpoints)
    time.sleep(0.5 / SPEED * 10)
    assert len(link.setpoints) == n, "setpoints kept streaming after the companion let go"


def test_ctrl_c_hold_hands_over_to_the_autopilot_and_exits_130() -> None:
    link = FakeLink(FastClock())
    out = fly(link, FakePilot(follow_s=30.0), on_interrupt="hold",
              interrupt_after="start_offboard")
    assert out.code is ExitCode.INTERRUPTED
    assert link.mode == "HOLD" and "land" not in link.names()
    assert "holding" in out.message and link.armed


def test_ctrl_c_land_lands_and_exits_130() -> None:
    link = FakeLink(FastClock())
    out = fly(link, FakePilot(follow_s=30.0), interrupt_after="start_offboard")
    assert out.code is ExitCode.INTERRUPTED
    assert "land" in link.names() and not link.armed


def test_telemetry_stopping_lands_and_exits_11() -> None:
    link = FakeLink(FastClock(), Faults(telemetry_stops_after_s=4.0))
    out = fly(link, FakePilot(follow_s=30.0))
    assert out.code is ExitCode.LINK_LOST
    assert "position telemetry stopped" in out.message
    assert "land" in link.names() and not link.armed


def test_land_refused_holds_with_setpoints_and_asks_again() -> None:
    link = FakeLink(FastClock(), Faults(refuse_land_times=1))
    out = fly(link)
    assert out.code is ExitCode.OK, out.summary_line()
    lands = [t for t, n in link.calls if n == "land"]
    assert len(lands) == 2 and lands[1] - lands[0] >= 1.9
    assert any(lands[0] < t < lands[1] for t, _ in link.setpoints), "no setpoints while refused"


def test_vision_landing_off_the_marker_is_not_success() -> None:
    link = FakeLink(FastClock())
    out = fly(link, FakePilot(end=MissionState.SAFE_LANDING, reason="line lost; landing"))
    assert out.code is ExitCode.LINE_LOST
    assert "landed off the marker" in out.message


@pytest.mark.parametrize(("error", "code"), [
    (NoHeartbeat("udpin:0.0.0.0:14540", 1.0, "check it"), ExitCode.NO_VEHICLE),
    (NotReady("no LOCAL_POSITION_NED"), ExitCode.NOT_READY),
])
def test_preflight_trouble_exits_before_arming(error: Exception, code: ExitCode) -> None:
    class Failing(FakeLink):
        def wait_ready(self, timeout_s: float) -> None:
            raise error

    link = Failing(FastClock())
    out = fly(link)
    assert out.code is code and str(error) in out.message
    assert "arm" not in link.names()


def test_camera_trouble_exits_5_before_arming() -> None:
    link = FakeLink(FastClock())
    out = fly(link, camera_error=True)
    assert out.code is ExitCode.CAMERA and "no camera here" in out.message
    assert "arm" not in link.names()
