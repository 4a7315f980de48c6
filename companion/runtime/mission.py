"""The real-time mission's set-up: connect, wait for a healthy vehicle, open the camera, arm and
take off; then :class:`~companion.runtime.flight.Flight` flies it down to the ground."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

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
from companion.core.pilot import CorePilot
from companion.flightlog import FlightRecorder, RecorderLogHandler, RecordingPilot
from companion.runtime.context import FlightContext, FrameSourceLike, MissionStatus
from companion.runtime.flight import Flight, try_command
from companion.runtime.outcome import ExitCode, Outcome
from companion.runtime.params import RuntimeParams
from companion.runtime.setpoint_streamer import SetpointStreamer
from companion.view.live import LiveFeed, LivePilot

log = logging.getLogger(__name__)

PilotFactory = Callable[[PilotParams, int, int], CorePilot]
CameraOpener = Callable[[VehicleLink], tuple[FrameSourceLike, Frame]]


def core_pilot(params: PilotParams, width_px: int, height_px: int) -> CorePilot:
    """The companion core's :class:`~companion.core.pilot.Pilot`, with the OpenCV kernels: no
    numba in the companion process (its footprint; docs/design.md, "Two kernel sets")."""
    from companion.core.kernel_set import opencv
    from companion.core.pilot import Pilot

    return Pilot(params, width_px, height_px, opencv())


class Mission:
    """One real-time mission; :meth:`run` returns its :class:`Outcome`."""

    def __init__(self, link: VehicleLink, open_camera: CameraOpener, params: PilotParams,
                 runtime: RuntimeParams | None = None, clock: Clock | None = None,
                 pilot_factory: PilotFactory = core_pilot,
                 flight_log: FlightRecorder | None = None, live: LiveFeed | None = None) -> None:
        self.link = link
        self.flight_log = flight_log
        self.live = live  # the live views' feed (companion/view/live.py), if any are open
        self._open_camera = open_camera
        self.params = params
        self.runtime = runtime or RuntimeParams()
        self.clock = clock or WallClock()
        self._pilot_factory = pilot_factory
        self._status = MissionStatus()
        self._flying = False
        self.streamer = SetpointStreamer(link, self.runtime.setpoint_rate_hz, self.clock)
        self._source: FrameSourceLike | None = None
        self._takeoff_s: float | None = None
        self._wall_minus_clock_s = time.time() - self.clock.now()  # log times: Unix time

    @property
    def flying(self) -> bool:
        """Armed by the companion: from here on an interrupt is handled, not raised."""
        return self._flying

    def interrupt(self) -> None:
        """Ctrl-C (from a signal handler): the mission loop reacts within a planner period."""
        self._status.interrupts += 1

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
        status = self._status
        try:
            outcome = self._run()
        except KeyboardInterrupt:
            outcome = status.outcome(ExitCode.INTERRUPTED, "interrupted before take-off; "
                                     "nothing was armed")
        except Exception as exc:  # a bug: say so, and do not leave the vehicle flying
            log.exception("unexpected error")
            if self._flying:
                self.streamer.stop()
                try_command(self.link.land)
            outcome = status.outcome(ExitCode.ERROR, f"unexpected error {exc!r}" + (
                "; landing was commanded" if self._flying else ""))
        finally:
            self.streamer.stop()
            if self._source is not None:
                self._source.close()
            self.link.close()
        outcome.stream = self.streamer.stats()
        if self.streamer.sent:
            log.info("setpoint stream: %d sent, longest gap between two %.0f ms",
                     self.streamer.sent, 1000 * self.streamer.gap_max_s)
        log.info("%s", outcome.summary_line())
        return outcome

    def _run(self) -> Outcome:
        runtime, status = self.runtime, self._status
        try:
            log.info("waiting up to %.0f s for the autopilot's heartbeat, then up to %.0f s for "
                     "it to be ready", runtime.connect_timeout_s, runtime.ready_timeout_s)
            info = self.link.connect(runtime.connect_timeout_s)
            status.autopilot = info.autopilot.value
            if self.flight_log is not None:
                self.flight_log.metadata("redline.vehicle", {
                    "autopilot": info.autopilot.value, "sysid": str(info.sysid),
                    "compid": str(info.compid), "connection": info.connection,
                    "driver": info.driver})
            self.link.wait_ready(runtime.ready_timeout_s)
        except NoHeartbeat as exc:
            return status.outcome(ExitCode.NO_VEHICLE, str(exc))
        except NotReady as exc:
            return status.outcome(ExitCode.NOT_READY, str(exc))
        except LinkLost as exc:
            return status.outcome(ExitCode.LINK_LOST, str(exc))
        except LinkError as exc:
            return status.outcome(ExitCode.NO_VEHICLE, str(exc))
        try:
            self._source, first = self._open_camera(self.link)
        except CameraError as exc:
            return status.outcome(ExitCode.CAMERA, str(exc))
        height_px, width_px = first.rgb.shape[:2]
        pilot = self._pilot_factory(self.params, width_px, height_px)
        if self.flight_log is not None:
            pilot = RecordingPilot(pilot, self.flight_log, self.params, width_px, height_px,
                                   frame_time="arrival", time_ns=self._log_time_ns)
        if self.live is not None:
            pilot = LivePilot(pilot, self.live, self._log_time_ns)
        self._flying = True
        try:
            self.link.arm()
            takeoff_s = self._takeoff_s = self.clock.now()
            self.link.takeoff(runtime.takeoff_altitude_m)
        except CommandRefused as exc:
            sample = self.link.telemetry()
            if sample is not None and not sample.telemetry.landed:  # e.g. a resent take-off
                try_command(self.link.land)
                return status.outcome(ExitCode.COMMAND_REFUSED, f"{exc}, but the vehicle is in "
                                      "the air: landing was commanded")
            try_command(self.link.disarm)
            return status.outcome(ExitCode.COMMAND_REFUSED, f"{exc}; the vehicle stayed on "
                                  "the ground")
        except LinkLost as exc:
            return status.outcome(ExitCode.LINK_LOST, str(exc))
        return Flight(FlightContext(
            link=self.link, pilot=pilot, source=self._source, streamer=self.streamer,
            clock=self.clock, params=self.params, runtime=runtime, takeoff_s=takeoff_s,
            status=status)).fly()

    def _log_time_ns(self, t_s: float) -> int:
        """Unix time in ns of flight time ``t_s`` (seconds since the take-off command)."""
        return round(((self._takeoff_s or 0.0) + t_s + self._wall_minus_clock_s) * 1e9)

