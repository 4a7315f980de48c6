"""An in-memory vehicle, camera and pilot for the real-time mission (companion.runtime).

The vehicle is kinematic with an autopilot's rules (take-off, OFFBOARD needs a prior stream,
land, disarm only on the ground); the camera delivers 5 Hz frames on the mission's clock; the
pilot says FOLLOWING once airborne and seeing frames, then LANDING.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from companion.adapters import vehicle_link as vl
from companion.adapters.camera import Frame
from companion.clock import Clock
from companion.core.types import Decision, MissionState, Setpoint, Telemetry


@dataclass
class Faults:
    refuse_arm: bool = False
    refuse_offboard: bool = False
    refuse_land_times: int = 0
    leave_offboard_after_s: float | None = None  # seconds in OFFBOARD, then HOLD (failsafe)
    telemetry_stops_after_s: float | None = None  # seconds after take-off
    telemetry_gap_s: tuple[float, float] | None = None  # (from, to) s after take-off: no samples
    wait_ready_error: Exception | None = None  # what wait_ready raises (NotReady, NoHeartbeat)
    takeoff_ack_lost: bool = False  # takes off, but the resent NAV_TAKEOFF is DENIED after 0.5 s
    offboard_shown_after_s: float = 0.0  # start_offboard returns this late (PX4's 1 Hz heartbeat)


@dataclass
class FakeVehicleLink(vl.VehicleLink):
    """A vehicle link to a kinematic vehicle (1 m/s up and down) on ``clock``."""

    clock: Clock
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
    _timers: list[tuple[str, float, Callable[[], None]]] = field(default_factory=list)

    def after(self, call: str, delay_s: float, action: Callable[[], None]) -> None:
        """Do ``action`` ``delay_s`` after the first ``call`` (e.g. a Ctrl-C after take-off)."""
        self._timers.append((call, delay_s, action))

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
        for timer in list(self._timers):
            call, delay_s, action = timer
            called = next((t for t, n in self.calls if n == call), None)
            if called is not None and now >= called + delay_s:
                self._timers.remove(timer)
                action()

    def names(self) -> list[str]:
        return [n for _, n in self.calls]

    def connect(self, timeout_s: float) -> vl.VehicleInfo:
        self._call("connect")
        return vl.VehicleInfo(vl.AutopilotKind.PX4, 1, 1, "fake", "fake")

    def wait_ready(self, timeout_s: float) -> None:
        self._call("wait_ready")
        if self.faults.wait_ready_error is not None:
            raise self.faults.wait_ready_error

    def telemetry(self) -> vl.TelemetrySample | None:
        now = self.clock.now()
        self._advance(now)
        stop = self.faults.telemetry_stops_after_s
        if stop is not None and self._takeoff_s is not None and now - self._takeoff_s > stop:
            now = self._takeoff_s + stop  # the last sample is getting old
        gap = self.faults.telemetry_gap_s
        if gap is not None and self._takeoff_s is not None and (
                gap[0] < now - self._takeoff_s < gap[1]):
            now = self._takeoff_s + gap[0]
        return vl.TelemetrySample(now, Telemetry((0.0, 0.0, -self.height), (0.0, 0.0, 0.0), 0.0,
                                                 self.landed))

    def arm(self) -> None:
        self._call("arm")
        if self.faults.refuse_arm:
            raise vl.CommandRefused("COMPONENT_ARM_DISARM", "DENIED", "Arming denied: no fun")
        self._armed = True

    def takeoff(self, altitude_m: float) -> None:
        self._takeoff_s = self._call("takeoff")
        self.mode, self._target_h = "TAKEOFF", altitude_m
        if self.faults.takeoff_ack_lost:
            self.clock.sleep(0.5)  # the first ACK lost; the resend finds the vehicle climbing
            self._advance(self.clock.now())
            raise vl.CommandRefused("NAV_TAKEOFF", "DENIED", "Takeoff denied: already flying")

    def start_offboard(self) -> None:
        now = self._call("start_offboard")
        recent = [t for t, _ in self.setpoints if t > now - 1.0]
        if self.faults.refuse_offboard or len(recent) < 3:
            raise vl.OffboardRejected("DO_SET_MODE OFFBOARD", "TEMPORARILY_REJECTED",
                                      "Offboard refused: no setpoint stream")
        if self.faults.offboard_shown_after_s > 0:
            self.clock.sleep(self.faults.offboard_shown_after_s)
            now = self.clock.now()
        self.mode, self._offboard_s = "OFFBOARD", now

    def send_setpoint(self, setpoint: Setpoint) -> None:
        self.setpoints.append((self.clock.now(), setpoint))

    def land(self) -> None:
        self._call("land")
        if self.faults.refuse_land_times > 0:
            self.faults.refuse_land_times -= 1
            raise vl.CommandRefused("NAV_LAND", "TEMPORARILY_REJECTED")
        self.mode = "LAND"

    def hold(self) -> None:
        self._call("hold")
        self.mode = "HOLD"

    def disarm(self) -> None:
        self._call("disarm")
        if not self.landed:
            raise vl.CommandRefused("COMPONENT_ARM_DISARM", "DENIED")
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


class FakeCamera:
    """A 5 Hz camera of blank frames on ``clock``."""

    def __init__(self, clock: Clock) -> None:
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


class ScriptedPilot:
    """TAKEOFF until 1 m up with frames, FOLLOWING for ``follow_s``, then ``end`` (a landing)."""

    def __init__(self, follow_s: float = 3.0, end: MissionState = MissionState.LANDING,
                 reason: str | None = None, safety_fault: str | None = None) -> None:
        self.state = MissionState.TAKEOFF
        self.follow_s, self.end, self.reason = follow_s, end, reason
        self.safety_fault = safety_fault
        self.frames_stopped = False
        self.marker_ne: tuple[float, float] | None = None
        self.hold = Setpoint(0.0, 0.0, -1.1, 0.0)
        self._since = 0.0
        self._frames = 0

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> object:
        self._frames += 1
        return None

    def hold_setpoint(self) -> Setpoint | None:
        return self.hold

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
