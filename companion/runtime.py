"""The real-time mission: the companion core flying a vehicle over a link, on the wall clock.

Sequence: connect, wait for a healthy vehicle, open the camera (first frame), arm, take off;
once the take-off has climbed to within 0.1 m of its altitude, stream setpoints (a steady
``setpoint_rate_hz`` from their own thread), and after ``offboard_prestream_s`` of them enter
offboard (PX4 OFFBOARD, ArduPilot GUIDED). The IPS runs on every new frame and the pilot every
planner period (5 ms); when the pilot says land, the autopilot's landing is commanded, the
stream stops, and the mission ends once the vehicle is on the ground and disarmed (the companion
disarms it itself after ``disarm_after_landed_s`` on the ground).

With a :class:`~companion.flightlog.FlightRecorder`, every call of the companion core (each
frame with its arrival time, each step's telemetry and decision) and the companion's log
messages are recorded as the flight goes, for ``companion replay``; the MAVLink traffic goes
to the .tlog beside it through the link (see ``companion.cli``).

Trouble is handled and said. Once armed, the companion never leaves the vehicle flying without
setpoints: it lands it (or, on Ctrl-C with ``--on-interrupt hold``, hands it to the autopilot's
hold mode) and exits with one of these codes:

    0   OK                 landed on the marker and disarmed
    1   ERROR              unexpected error (a bug: the log has the traceback)
    2   USAGE              bad command line
    3   NO_VEHICLE         no autopilot heartbeat on the connection (or it cannot be opened)
    4   NOT_READY          the vehicle never had a position estimate, attitude and home
    5   CAMERA             the camera cannot be found or opened, or gives no frames
    6   COMMAND_REFUSED    arm, take-off or land refused or unanswered, or take-off incomplete
    7   OFFBOARD_REJECTED  the autopilot refused offboard control; the vehicle was landed
    8   LEFT_OFFBOARD      the vehicle left offboard (failsafe, pilot); the companion let go
    9   LINE_LOST          line lost with no marker: held, then landed off the marker
    10  FRAMES_STOPPED     camera frames stopped: held, then landed off the marker
    11  LINK_LOST          heartbeat or position telemetry stopped
    12  TIMEOUT            the mission took longer than max_time_s; the vehicle was landed
    130 INTERRUPTED        Ctrl-C: landed (default) or left holding, as asked
"""

from __future__ import annotations

import enum
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from companion.camera_source import CameraError, Frame
from companion.core.params import PilotParams
from companion.core.types import Decision, MissionState, Setpoint, Telemetry
from companion.flightlog import FlightRecorder, RecorderLogHandler, RecordingPilot
from companion.link.base import (
    CommandRefused,
    LinkError,
    LinkLost,
    NoHeartbeat,
    NotReady,
    OffboardRejected,
    VehicleLink,
)

log = logging.getLogger(__name__)


class ExitCode(enum.IntEnum):
    """The process exit codes of ``companion run`` (see the module docstring)."""

    OK = 0
    ERROR = 1
    USAGE = 2
    NO_VEHICLE = 3
    NOT_READY = 4
    CAMERA = 5
    COMMAND_REFUSED = 6
    OFFBOARD_REJECTED = 7
    LEFT_OFFBOARD = 8
    LINE_LOST = 9
    FRAMES_STOPPED = 10
    LINK_LOST = 11
    TIMEOUT = 12
    INTERRUPTED = 130


EXIT_CODES_HELP = "\n".join(
    line.strip() for line in (__doc__ or "").splitlines() if line[:8].strip().isdigit()
)


class Clock(Protocol):
    """Monotonic seconds and a way to wait; the wall clock in flight, a fast one in tests."""

    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class WallClock:
    """``time.monotonic`` and ``time.sleep``."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        time.sleep(max(0.0, seconds))


class PilotLike(Protocol):
    """What the runtime needs of :class:`companion.core.pilot.Pilot`."""

    @property
    def state(self) -> MissionState: ...

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> object: ...

    def step(self, t_s: float, telemetry: Telemetry) -> Decision: ...


class FrameSourceLike(Protocol):
    """What the runtime needs of :class:`companion.camera_source.FrameSource`."""

    def latest(self) -> Frame | None: ...

    def wait_newer(self, seq: int, timeout_s: float) -> bool: ...

    def close(self) -> None: ...


PilotFactory = Callable[[PilotParams, int, int], PilotLike]
CameraOpener = Callable[[VehicleLink], tuple[FrameSourceLike, Frame]]


def core_pilot(params: PilotParams, width_px: int, height_px: int) -> PilotLike:
    """The companion core's :class:`~companion.core.pilot.Pilot`."""
    from companion.core.pilot import Pilot

    return Pilot(params, width_px, height_px)


@dataclass(frozen=True)
class RuntimeParams:
    """Timing of a real-time mission."""

    takeoff_altitude_m: float = 1.1  # z_H of the authors' model (camera 1 m above the floor)
    setpoint_rate_hz: float = 50.0  # >= 20 Hz (MAVSDK streams 20 Hz; PX4 needs > 2 Hz)
    offboard_prestream_s: float = 1.2  # PX4 wants > 1 s of setpoints before OFFBOARD
    takeoff_done_margin_m: float = 0.1  # take-off counts as done within this of its altitude
    connect_timeout_s: float = 10.0  # ours
    ready_timeout_s: float = 20.0  # ours
    camera_timeout_s: float = 5.0  # discovery, and the first frame; ours
    takeoff_timeout_s: float = 20.0  # ours; a 1.1 m climb takes a few seconds
    telemetry_timeout_s: float = 0.5  # no position for this long: trouble; ours
    land_timeout_s: float = 30.0  # from the land command to disarmed; ours
    disarm_after_landed_s: float = 1.0  # on the ground this long: disarm (ArduPilot waits 10 s)
    max_time_s: float = 300.0  # take-off to landing; ours
    on_interrupt: str = "land"  # Ctrl-C: "land" or "hold"

    def __post_init__(self) -> None:
        if not 0.3 <= self.takeoff_altitude_m <= 10.0:
            raise ValueError(f"take-off altitude {self.takeoff_altitude_m} m not in 0.3..10")
        if not 1.0 <= self.setpoint_rate_hz <= 200.0:
            raise ValueError(f"setpoint rate {self.setpoint_rate_hz} Hz not in 1..200")
        if self.on_interrupt not in ("land", "hold"):
            raise ValueError(f"on_interrupt must be 'land' or 'hold', not {self.on_interrupt!r}")
        if min(self.connect_timeout_s, self.ready_timeout_s, self.camera_timeout_s,
               self.takeoff_timeout_s, self.telemetry_timeout_s, self.land_timeout_s,
               self.max_time_s) <= 0:
            raise ValueError("timeouts must be > 0")


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


class SetpointStreamer:
    """Sends the newest setpoint at a steady rate from its own thread.

    Its own thread keeps the stream steady while the mission thread waits on a command's ACK
    (PX4 falls out of OFFBOARD after 1 s without setpoints). A setpoint planned on a new frame
    does not wait for the next period: it is sent at once, from the caller's thread. The
    streamer measures the stream's intervals and the frame-to-setpoint latency.
    """

    def __init__(self, link: VehicleLink, rate_hz: float, clock: Clock) -> None:
        self._link = link
        self._period_s = 1.0 / rate_hz
        self._clock = clock
        self._lock = threading.Lock()
        self._setpoint: Setpoint | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.sent = 0
        self.first_sent_s: float | None = None
        self.intervals_s: list[float] = []
        self.latencies_s: list[float] = []

    @property
    def running(self) -> bool:
        return self._thread is not None

    def update(self, setpoint: Setpoint, frame_s: float | None = None) -> None:
        """The setpoint to stream from now on; ``frame_s`` (its frame's arrival) sends it now."""
        with self._lock:
            self._setpoint = setpoint
        if frame_s is not None and self._thread is not None:  # only while streaming
            self._send(setpoint)
            self.latencies_s.append(self._clock.now() - frame_s)

    def _send(self, setpoint: Setpoint) -> None:
        try:
            self._link.send_setpoint(setpoint)
        except LinkError as exc:
            log.debug("setpoint not sent: %s", exc)

    def start(self) -> None:
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._loop, name="setpoints", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        """Stop sending (the mission no longer commands the vehicle)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        self._thread = None

    def _loop(self) -> None:
        next_s = self._clock.now()
        last_s: float | None = None
        while not self._stop.is_set():
            with self._lock:
                sp = self._setpoint
            now = self._clock.now()
            if sp is not None:
                self._send(sp)
                self.sent += 1
                if self.first_sent_s is None:
                    self.first_sent_s = now
                if last_s is not None:
                    self.intervals_s.append(now - last_s)
                last_s = now
            next_s += self._period_s
            if next_s < now - self._period_s:  # fell behind (paused): restart the schedule
                next_s = now + self._period_s
            self._clock.sleep(next_s - self._clock.now())

    def stats(self) -> dict[str, float | int | None]:
        iv = self.intervals_s
        return {
            "setpoints_sent": self.sent,
            "setpoint_interval_mean_s": float(np.mean(iv)) if iv else None,
            "setpoint_interval_std_s": float(np.std(iv)) if iv else None,
            "setpoint_interval_max_s": max(iv) if iv else None,
            "frame_to_setpoint_median_s": _percentile(self.latencies_s, 50),
            "frame_to_setpoint_p99_s": _percentile(self.latencies_s, 99),
        }


@dataclass
class Outcome:
    """How a mission ended, for the summary line, the exit code and ``--summary-json``."""

    code: ExitCode
    message: str
    autopilot: str | None = None
    mission_time_s: float | None = None  # take-off command to touch-down
    touchdown_ne_m: tuple[float, float] | None = None
    final_state: str | None = None
    frames: int = 0
    stream: dict[str, float | int | None] = field(default_factory=dict)
    log_dir: str | None = None  # the flight log's folder, if one was written

    def summary_line(self) -> str:
        where = (f", touched down at N {self.touchdown_ne_m[0]:+.3f} m E "
                 f"{self.touchdown_ne_m[1]:+.3f} m" if self.touchdown_ne_m else "")
        took = f" after {self.mission_time_s:.1f} s" if self.mission_time_s is not None else ""
        lat = self.stream.get("frame_to_setpoint_median_s")
        lat_text = f", frame-to-setpoint {1000 * lat:.0f} ms median" if lat is not None else ""
        return (f"companion: {self.code.name} (exit {int(self.code)}): {self.message}{took}"
                f"{where}; {self.frames} frames{lat_text}")

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["code"] = int(self.code)
        data["code_name"] = self.code.name
        return data


_STALL_S = 0.1  # a planner loop gap longer than this is a stall of this process (ours)


class _Phase(enum.Enum):
    TAKING_OFF = 1
    PRESTREAM = 2  # streaming setpoints before the offboard request
    OFFBOARD = 3
    LANDING = 4


class Mission:
    """One real-time mission; :meth:`run` returns its :class:`Outcome`."""

    def __init__(self, link: VehicleLink, open_camera: CameraOpener, params: PilotParams,
                 runtime: RuntimeParams | None = None, clock: Clock | None = None,
                 pilot_factory: PilotFactory = core_pilot,
                 flight_log: FlightRecorder | None = None) -> None:
        self.link = link
        self.flight_log = flight_log
        self._open_camera = open_camera
        self.params = params
        self.rt = runtime or RuntimeParams()
        self.clock = clock or WallClock()
        self._pilot_factory = pilot_factory
        self._interrupts = 0
        self._flying = False
        self.streamer = SetpointStreamer(link, self.rt.setpoint_rate_hz, self.clock)
        self._source: FrameSourceLike | None = None
        self._autopilot: str | None = None
        self._frames = 0
        self._takeoff_s: float | None = None
        self._state: MissionState | None = None
        self._wall_minus_clock_s = time.time() - self.clock.now()  # log times: Unix time

    @property
    def flying(self) -> bool:
        """Armed by the companion: from here on an interrupt is handled, not raised."""
        return self._flying

    def interrupt(self) -> None:
        """Ctrl-C (from a signal handler): the mission loop reacts within a planner period."""
        self._interrupts += 1

    def run(self) -> Outcome:
        """Fly the mission; never raises for trouble the module docstring lists."""
        if self.flight_log is None:
            return self._run_mission()
        handler = RecorderLogHandler(self.flight_log)
        logging.getLogger("companion").addHandler(handler)
        try:
            outcome = self._run_mission()
        finally:
            logging.getLogger("companion").removeHandler(handler)
        outcome.log_dir = str(self.flight_log.path.parent)
        return outcome

    def _run_mission(self) -> Outcome:
        try:
            outcome = self._run()
        except KeyboardInterrupt:
            outcome = self._outcome(ExitCode.INTERRUPTED, "interrupted before take-off; "
                                    "nothing was armed")
        except Exception as exc:  # a bug: say so, and do not leave the vehicle flying
            log.exception("unexpected error")
            if self._flying:
                self.streamer.stop()
                self._try(self.link.land)
            outcome = self._outcome(ExitCode.ERROR, f"unexpected error {exc!r}" + (
                "; landing was commanded" if self._flying else ""))
        finally:
            self.streamer.stop()
            if self._source is not None:
                self._source.close()
            self.link.close()
        outcome.stream = self.streamer.stats()
        log.info("%s", outcome.summary_line())
        return outcome

    def _outcome(self, code: ExitCode, message: str, **extra: Any) -> Outcome:
        return Outcome(code, message, autopilot=self._autopilot, frames=self._frames,
                       final_state=self._state.name if self._state else None, **extra)

    def _run(self) -> Outcome:
        rt = self.rt
        try:
            info = self.link.connect(rt.connect_timeout_s)
            self._autopilot = info.autopilot.value
            if self.flight_log is not None:
                self.flight_log.metadata("redline.vehicle", {
                    "autopilot": info.autopilot.value, "sysid": str(info.sysid),
                    "compid": str(info.compid), "connection": info.connection,
                    "driver": info.driver})
            self.link.wait_ready(rt.ready_timeout_s)
        except NoHeartbeat as exc:
            return self._outcome(ExitCode.NO_VEHICLE, str(exc))
        except NotReady as exc:
            return self._outcome(ExitCode.NOT_READY, str(exc))
        except LinkLost as exc:
            return self._outcome(ExitCode.LINK_LOST, str(exc))
        except LinkError as exc:
            return self._outcome(ExitCode.NO_VEHICLE, str(exc))
        try:
            self._source, first = self._open_camera(self.link)
        except CameraError as exc:
            return self._outcome(ExitCode.CAMERA, str(exc))
        height_px, width_px = first.rgb.shape[:2]
        pilot = self._pilot_factory(self.params, width_px, height_px)
        if self.flight_log is not None:
            pilot = RecordingPilot(pilot, self.flight_log, self.params, width_px, height_px,
                                   frame_time="arrival", time_ns=self._log_time_ns)
        self._flying = True
        try:
            self.link.arm()
            self._takeoff_s = self.clock.now()
            self.link.takeoff(rt.takeoff_altitude_m)
        except CommandRefused as exc:
            self._try(self.link.disarm)
            return self._outcome(ExitCode.COMMAND_REFUSED, f"{exc}; the vehicle stayed on the "
                                 "ground")
        except LinkLost as exc:
            return self._outcome(ExitCode.LINK_LOST, str(exc))
        return _Flight(self, pilot).fly()

    def _log_time_ns(self, t_s: float) -> int:
        """Unix time in ns of flight time ``t_s`` (seconds since the take-off command)."""
        return round(((self._takeoff_s or 0.0) + t_s + self._wall_minus_clock_s) * 1e9)

    def _try(self, action: Callable[[], None]) -> bool:
        try:
            action()
            return True
        except LinkError as exc:
            log.warning("%s", exc)
            return False


class _Flight:
    """The loop from take-off to the ground; one per mission."""

    def __init__(self, mission: Mission, pilot: PilotLike) -> None:
        self.m = mission
        self.pilot = pilot
        self.link = mission.link
        self.rt = mission.rt
        self.clock = mission.clock
        self.t0 = mission._takeoff_s or self.clock.now()
        self.phase = _Phase.TAKING_OFF
        self.phase_s = self.t0
        self.last_seq = 0
        self.last_frame_s: float | None = None
        self.seen_interrupts = 0
        self.pending: tuple[ExitCode, str] | None = None
        self.landed_since: float | None = None
        self.touchdown: tuple[float, float, float] | None = None  # t, north, east
        self.land_retry_s: float | None = None
        self.frame_error_logged = False
        self.last_tick_s: float | None = None
        self.grace_until_s = -1.0  # after a stall of this process: let the link catch up

    def fly(self) -> Outcome:
        """Tick every planner period, and at once when a frame arrives (off the schedule)."""
        period = self.m.params.planner.period_s
        next_s = self.clock.now()
        on_frame = False
        while True:
            outcome = self._tick(self.clock.now())
            if outcome is not None:
                return outcome
            if not on_frame:
                next_s += period
            now = self.clock.now()
            if next_s < now - period:
                next_s = now  # late (a blocking command): keep stepping on the clock
            on_frame = self._wait(next_s - now)

    def _wait(self, seconds: float) -> bool:
        """Sleep ``seconds``, or less if a new frame arrives first (then True)."""
        source = self.m._source
        if source is None:
            self.clock.sleep(seconds)
            return False
        return source.wait_newer(self.last_seq, seconds) and seconds > 0

    def _outcome(self, code: ExitCode, message: str) -> Outcome:
        t = self.touchdown
        return self.m._outcome(code, message, touchdown_ne_m=(t[1], t[2]) if t else None,
                               mission_time_s=(t[0] - self.t0) if t else None)

    def _enter(self, phase: _Phase, now: float) -> None:
        log.info("phase %s -> %s", self.phase.name, phase.name)
        self.phase, self.phase_s = phase, now

    def _tick(self, now: float) -> Outcome | None:
        if self.last_tick_s is not None and now - self.last_tick_s > _STALL_S:
            # This process was not scheduled (or stopped): the link's receive thread has
            # buffered messages to catch up on before their ages mean anything.
            log.warning("companion loop stalled for %.2f s", now - self.last_tick_s)
            self.grace_until_s = now + self.rt.telemetry_timeout_s
        self.last_tick_s = now
        grace = now < self.grace_until_s
        try:
            if not grace:
                self.link.ensure_alive()
        except LinkLost as exc:
            self.m.streamer.stop()
            return self._outcome(ExitCode.LINK_LOST, f"{exc}; the autopilot's own link-loss "
                                 "failsafe is in charge")
        if self.m._interrupts > self.seen_interrupts:
            self.seen_interrupts = self.m._interrupts
            out = self._on_interrupt(now)
            if out is not None:
                return out
        frame = self.m._source.latest() if self.m._source else None
        new_frame_s = None
        if frame is not None and frame.seq != self.last_seq:
            self.last_seq, self.last_frame_s = frame.seq, frame.t_s
            try:
                self.pilot.on_frame(frame.t_s - self.t0, frame.rgb)
                self.m._frames += 1
                new_frame_s = frame.t_s
            except ValueError as exc:  # FrameError: a frame of another size or kind
                if not self.frame_error_logged:
                    log.error("frame rejected by the IPS: %s", exc)
                    self.frame_error_logged = True
        sample = self.link.telemetry()
        if sample is None or (not grace and now - sample.t_s > self.rt.telemetry_timeout_s):
            if self.phase is _Phase.LANDING:
                return self._landing(now, None)
            age = "never" if sample is None else f"{now - sample.t_s:.1f} s ago"
            return self._trouble(now, ExitCode.LINK_LOST,
                                 f"position telemetry stopped (last sample {age})")
        tel = sample.telemetry
        decision = self.pilot.step(now - self.t0, tel)
        if decision.state is not self.m._state:
            log.info("mission %s -> %s%s", self.m._state.name if self.m._state else "-",
                     decision.state.name, f" ({decision.reason})" if decision.reason else "")
            self.m._state = decision.state
        if self.phase is _Phase.LANDING:
            return self._landing(now, tel)
        if self.phase is _Phase.OFFBOARD and not self.link.in_offboard():
            return self._left_offboard()
        if decision.land:
            return self._land(now, *self._why_landing(decision, now))
        if now - self.t0 > self.rt.max_time_s:
            return self._trouble(now, ExitCode.TIMEOUT,
                                 f"mission took longer than {self.rt.max_time_s:.0f} s")
        # Off-schedule sends only once in offboard: before it, the autopilot judges the steady
        # stream alone (PX4 wants > 2 Hz of it before it accepts OFFBOARD).
        following = self.phase is _Phase.OFFBOARD
        self.m.streamer.update(decision.setpoint, new_frame_s if following else None)
        if self.phase is _Phase.TAKING_OFF:
            return self._taking_off(now, tel)
        first_s = self.m.streamer.first_sent_s
        if (self.phase is _Phase.PRESTREAM and first_s is not None
                and now - first_s >= self.rt.offboard_prestream_s):
            return self._start_offboard(now)
        return None

    def _taking_off(self, now: float, tel: Telemetry) -> Outcome | None:
        if tel.height_m >= self.rt.takeoff_altitude_m - self.rt.takeoff_done_margin_m:
            log.info("take-off done at %.2f m; streaming setpoints at %.0f Hz", tel.height_m,
                     self.rt.setpoint_rate_hz)
            self.m.streamer.start()
            self._enter(_Phase.PRESTREAM, now)
        elif not self.link.armed and now - self.t0 > 1.0:
            return self._outcome(ExitCode.COMMAND_REFUSED, "the vehicle disarmed during "
                                 f"take-off (mode {self.link.flight_mode}){self._said()}")
        elif now - self.t0 > self.rt.takeoff_timeout_s:
            return self._trouble(now, ExitCode.COMMAND_REFUSED,
                                 f"take-off did not reach {self.rt.takeoff_altitude_m:.2f} m in "
                                 f"{self.rt.takeoff_timeout_s:.0f} s (height "
                                 f"{tel.height_m:.2f} m, mode {self.link.flight_mode})")
        return None

    def _start_offboard(self, now: float) -> Outcome | None:
        try:
            self.link.start_offboard()
        except OffboardRejected as exc:
            return self._trouble(now, ExitCode.OFFBOARD_REJECTED, str(exc))
        except LinkLost as exc:
            return self._outcome(ExitCode.LINK_LOST, str(exc))
        log.info("offboard control (mode %s)", self.link.flight_mode)
        self._enter(_Phase.OFFBOARD, now)
        return None

    def _left_offboard(self) -> Outcome:
        self.m.streamer.stop()
        return self._outcome(ExitCode.LEFT_OFFBOARD, "the vehicle left offboard control (now "
                             f"{self.link.flight_mode}){self._said()}; the companion stopped "
                             "commanding and left it to the autopilot")

    def _said(self) -> str:
        texts = self.link.recent_statustexts(since_s=self.clock.now() - 5.0)
        return f"; autopilot says: {texts[-1]!r}" if texts else ""

    def _why_landing(self, decision: Decision, now: float) -> tuple[ExitCode, str]:
        if decision.state is not MissionState.SAFE_LANDING:
            return ExitCode.OK, "landed on the marker"
        stale = self.last_frame_s is None or (
            now - self.last_frame_s > self.m.params.mission.frame_timeout_s)
        code = ExitCode.FRAMES_STOPPED if stale else ExitCode.LINE_LOST
        return code, f"{decision.reason or 'vision lost'}; landed off the marker"

    def _trouble(self, now: float, code: ExitCode, message: str) -> Outcome | None:
        """Land because of ``message``; the mission ends once the vehicle is down."""
        log.error("%s: landing", message)
        return self._land(now, code, message)

    def _land(self, now: float, code: ExitCode, message: str) -> Outcome | None:
        self.pending = self.pending or (code, message)
        try:
            self.link.land()
        except CommandRefused as exc:
            log.error("%s; holding position and asking again in 2 s", exc)
            tel = self.link.telemetry()
            if tel is not None:
                n, e, d = tel.telemetry.position_ned_m
                self.m.streamer.update(Setpoint(n, e, d, tel.telemetry.yaw_rad))
            self.m.streamer.start()
            self.land_retry_s = now + 2.0
        except LinkLost as exc:
            return self._outcome(ExitCode.LINK_LOST, f"{message}; then {exc}")
        else:
            self.m.streamer.stop()
            self.land_retry_s = None
        self._enter(_Phase.LANDING, now)
        return None

    def _landing(self, now: float, tel: Telemetry | None) -> Outcome | None:
        """Wait for touch-down and disarm; ``tel`` is None while position telemetry is stale."""
        code, message = self.pending or (ExitCode.OK, "landed")
        if self.land_retry_s is not None and now >= self.land_retry_s:
            return self._land(now, code, message)
        if tel is None:
            if not self.link.armed:
                return self._outcome(code, message)
        elif tel.landed:
            if self.landed_since is None:
                self.landed_since = now
                self.touchdown = (now, tel.position_ned_m[0], tel.position_ned_m[1])
                log.info("touch-down at N %.3f E %.3f", *self.touchdown[1:])
            if not self.link.armed:
                return self._outcome(code, message)
            if now - self.landed_since >= self.rt.disarm_after_landed_s:
                self.m._try(self.link.disarm)
                self.landed_since = now  # ask again after another interval
        else:
            self.landed_since = None
        if now - self.phase_s > self.rt.land_timeout_s:
            return self._outcome(code, f"{message}; touch-down and disarm not confirmed "
                                 f"within {self.rt.land_timeout_s:.0f} s (mode "
                                 f"{self.link.flight_mode})")
        return None

    def _on_interrupt(self, now: float) -> Outcome | None:
        if self.phase is _Phase.LANDING:
            if self.seen_interrupts >= 2:
                return self._outcome(ExitCode.INTERRUPTED, "interrupted again while landing; "
                                     "the autopilot continues its landing")
            log.warning("Ctrl-C while landing: waiting for touch-down (Ctrl-C again to leave)")
            return None
        if self.rt.on_interrupt == "hold":
            try:
                self.link.hold()
            except LinkError as exc:
                log.error("hold refused (%s): landing instead", exc)
                return self._land(now, ExitCode.INTERRUPTED, "interrupted (Ctrl-C); hold "
                                  "refused, so landed")
            self.m.streamer.stop()
            tel = self.link.telemetry()
            where = ""
            if tel is not None:
                n, e, _ = tel.telemetry.position_ned_m
                where = f" at N {n:+.2f} E {e:+.2f}, {tel.telemetry.height_m:.2f} m up"
            return self._outcome(ExitCode.INTERRUPTED, f"interrupted (Ctrl-C): vehicle left "
                                 f"holding{where} in {self.link.flight_mode}")
        log.warning("Ctrl-C: landing (--on-interrupt land)")
        return self._land(now, ExitCode.INTERRUPTED, "interrupted (Ctrl-C); landed")

