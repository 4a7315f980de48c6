"""What the real-time mission's set-up hands its flight loop: the parts it flies with
(:class:`FlightContext`) and the status both keep for the outcome (:class:`MissionStatus`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

from companion.adapters.camera import Frame
from companion.adapters.vehicle_link import VehicleLink
from companion.clock import Clock
from companion.core.params import PilotParams
from companion.core.pilot import CorePilot
from companion.core.types import MissionState
from companion.runtime.outcome import ExitCode, Outcome
from companion.runtime.params import RuntimeParams
from companion.runtime.setpoint_streamer import SetpointStreamer


class FrameSourceLike(Protocol):
    """What the runtime needs of :class:`companion.adapters.camera.FrameSource`."""

    def latest(self) -> Frame | None: ...

    def wait_newer(self, seq: int, timeout_s: float) -> bool: ...

    def close(self) -> None: ...


@dataclass
class MissionStatus:
    """How far the mission has got; the set-up, the flight loop and the signal handler keep it,
    and every :class:`Outcome` reports it."""

    autopilot: str | None = None  # the vehicle's, once it has answered
    frames: int = 0  # frames the core has taken
    state: MissionState | None = None  # the core's newest mission state
    interrupts: int = 0  # Ctrl-C (or SIGTERM) while flying, so far

    def outcome(self, code: ExitCode, message: str, **extra: Any) -> Outcome:
        """The mission's :class:`Outcome` with this status; ``extra``: its other fields."""
        return Outcome(code, message, autopilot=self.autopilot, frames=self.frames,
                       final_state=self.state.name if self.state else None, **extra)


@dataclass(frozen=True)
class FlightContext:
    """What the flight loop flies with, from the take-off command to the ground."""

    link: VehicleLink
    pilot: CorePilot
    source: FrameSourceLike
    streamer: SetpointStreamer
    clock: Clock
    params: PilotParams
    runtime: RuntimeParams
    takeoff_s: float  # when the take-off was commanded, on the clock
    status: MissionStatus
