"""The real-time mission's set-up: connect, wait for a healthy vehicle, open the camera, arm and
take off; then :class:`~companion.runtime.flight.Flight` flies it down to the ground."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from companion.adapters.camera import CameraError, Frame
from companion.adapters.vehicle_link import (
    CommandRefused,
    LinkError,
    LinkLost,
    NoHeartbeat,
    NotReady,
    VehicleLink,
)
from companion.clock import Clock, WallClock
from companion.core.params import PilotParams
from companion.core.types import Decision, MissionState, Telemetry
from companion.flightlog import FlightRecorder, RecorderLogHandler, RecordingPilot
from companion.runtime.flight import Flight
from companion.runtime.outcome import ExitCode, Outcome
from companion.runtime.setpoint_streamer import SetpointStreamer

log = logging.getLogger(__name__)


class PilotLike(Protocol):
    """What the runtime needs of :class:`companion.core.pilot.Pilot`."""

    @property
    def state(self) -> MissionState: ...

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> object: ...

    def step(self, t_s: float, telemetry: Telemetry) -> Decision: ...


class FrameSourceLike(Protocol):
    """What the runtime needs of :class:`companion.adapters.camera.FrameSource`."""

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
        """Fly the mission; never raises for trouble :mod:`companion.runtime.outcome` lists."""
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
        return Flight(self, pilot).fly()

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
