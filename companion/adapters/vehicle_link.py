"""The vehicle link: the one interface the mission flies, whatever the autopilot or library.

A :class:`VehicleLink` connects to one autopilot (PX4 or ArduPilot Copter), keeps its newest
telemetry, and turns the mission's few verbs (arm, take off, start offboard, stream a position
setpoint, land, hold) into each autopilot's own sequence. Drivers say their wire protocol in
their module docstring. Positions are local NED (metres), yaw clockwise from north (radians).

Errors are typed and carry a sentence a user can act on:

* :class:`NoHeartbeat`: nothing answered on the connection (says what was tried, what to check);
* :class:`NotReady`: a vehicle answered but never got healthy (no position estimate, no home);
* :class:`CommandRefused`: the autopilot refused or never acknowledged a command (which, the
  MAVLink result, and the autopilot's STATUSTEXT when it sent one);
* :class:`OffboardRejected`: the switch to OFFBOARD (PX4) / GUIDED (ArduPilot) was refused;
* :class:`LinkLost`: the vehicle's heartbeat stopped.
"""

from __future__ import annotations

import enum
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

from companion.core.types import Setpoint, Telemetry

HEARTBEAT_TIMEOUT_S = 3.0  # MAVSDK and QGroundControl drop a link after 3 s without heartbeat
CAMERA_COMPIDS = range(100, 106)  # MAV_COMP_ID_CAMERA .. CAMERA6: asked for video streams


class AutopilotKind(enum.Enum):
    """The flight stack on the other end, from its HEARTBEAT's ``autopilot`` field."""

    PX4 = "PX4"  # MAV_AUTOPILOT_PX4 (12)
    ARDUPILOT = "ArduPilot"  # MAV_AUTOPILOT_ARDUPILOTMEGA (3)


@dataclass(frozen=True)
class VehicleInfo:
    """Who answered: the autopilot kind and its MAVLink address."""

    autopilot: AutopilotKind
    sysid: int
    compid: int
    connection: str  # what the user gave (e.g. "udpin:0.0.0.0:14540")
    driver: str  # "pymavlink" or "mavsdk"


@dataclass(frozen=True)
class TelemetrySample:
    """The newest telemetry and when (link clock, seconds) its position arrived."""

    t_s: float
    telemetry: Telemetry


class LinkError(RuntimeError):
    """Anything that goes wrong between the companion and the autopilot."""


class NoHeartbeat(LinkError):  # noqa: N818 (the contract's names)
    """No autopilot heartbeat arrived on the connection."""

    def __init__(self, connection: str, waited_s: float, hint: str) -> None:
        self.connection = connection
        self.waited_s = waited_s
        super().__init__(
            f"no autopilot heartbeat on {connection!r} within {waited_s:g} s; {hint}"
        )


class NotReady(LinkError):  # noqa: N818 (the contract's names)
    """The vehicle answered but is not ready to fly (the message lists what is missing)."""


class CommandRefused(LinkError):  # noqa: N818 (the contract's names)
    """The autopilot refused a command, or never acknowledged it."""

    def __init__(self, command: str, result: str, statustext: str | None = None) -> None:
        self.command = command
        self.result = result
        self.statustext = statustext
        said = f" (autopilot says: {statustext!r})" if statustext else ""
        super().__init__(f"{command} refused: {result}{said}")


class OffboardRejected(CommandRefused):
    """The switch to offboard control (PX4 OFFBOARD, ArduPilot GUIDED) was refused."""


class LinkLost(LinkError):  # noqa: N818 (the contract's names)
    """The vehicle's heartbeat stopped for longer than the link timeout."""


def yaw_deg(yaw_rad: float) -> float:
    """Degrees in [-180, 180) for libraries that take degrees."""
    deg = math.degrees(yaw_rad)
    return (deg + 180.0) % 360.0 - 180.0


class VehicleLink(ABC):
    """One autopilot over one connection. Methods block until the autopilot has answered.

    Thread use: :meth:`send_setpoint` may be called from a streaming thread while the mission
    thread calls the other methods; drivers make that safe.
    """

    @abstractmethod
    def connect(self, timeout_s: float) -> VehicleInfo:
        """Open the connection and wait for the autopilot's heartbeat (:class:`NoHeartbeat`)."""

    @abstractmethod
    def wait_ready(self, timeout_s: float) -> None:
        """Wait for a position estimate, attitude and a home position (:class:`NotReady`)."""

    @abstractmethod
    def telemetry(self) -> TelemetrySample | None:
        """The newest position, velocity, yaw and landed state; None until all have arrived."""

    @abstractmethod
    def arm(self) -> None:
        """Arm, after whatever the autopilot needs first (ArduPilot: mode GUIDED)."""

    @abstractmethod
    def takeoff(self, altitude_m: float) -> None:
        """Command a take-off to ``altitude_m`` above the floor; returns once it is accepted."""

    @abstractmethod
    def start_offboard(self) -> None:
        """Enter offboard control (:class:`OffboardRejected`); setpoints must already stream."""

    @abstractmethod
    def send_setpoint(self, setpoint: Setpoint) -> None:
        """Send one position + yaw target, local NED, with its feed-forward velocity when it has
        one (else a position target alone). Never blocks on the autopilot."""

    @abstractmethod
    def land(self) -> None:
        """Land where the vehicle is (the autopilot's own landing)."""

    def precision_land(self) -> None:
        """Hand the descent to the autopilot's precision landing (PX4 AUTO.PRECLAND; ArduPilot
        LAND with PLND_ENABLED 1, PLND_TYPE 1): :class:`CommandRefused` when it will not."""
        raise CommandRefused("precision landing", "not supported by this link")

    def send_landing_target(self, marker_ne: tuple[float, float], telemetry: Telemetry) -> None:
        """Send the marker's floor position (north, east, m) as LANDING_TARGET, in the
        autopilot's form (:mod:`companion.adapters.landing_target`). Never blocks."""
        raise LinkError("LANDING_TARGET is not supported by this link")

    @abstractmethod
    def hold(self) -> None:
        """Hold position under the autopilot's own control (PX4 AUTO.LOITER, ArduPilot LOITER)."""

    @abstractmethod
    def disarm(self) -> None:
        """Disarm; autopilots refuse unless the vehicle is on the ground."""

    @abstractmethod
    def in_offboard(self) -> bool:
        """The heartbeat shows offboard control (PX4 OFFBOARD, ArduPilot GUIDED)."""

    @property
    @abstractmethod
    def armed(self) -> bool:
        """The heartbeat shows the vehicle armed."""

    @property
    @abstractmethod
    def landed(self) -> bool:
        """The autopilot's land detector says the vehicle is on the ground."""

    @property
    @abstractmethod
    def flight_mode(self) -> str:
        """The current flight mode's name, for reports (e.g. "OFFBOARD", "AUTO.LOITER")."""

    @abstractmethod
    def ensure_alive(self) -> None:
        """Raise :class:`LinkLost` when the heartbeat has stopped."""

    @abstractmethod
    def recent_statustexts(self, since_s: float | None = None) -> list[str]:
        """The autopilot's STATUSTEXT messages (oldest first), those after ``since_s`` if given."""

    @abstractmethod
    def video_stream_uris(self, timeout_s: float) -> list[str]:
        """Video stream URIs the vehicle's MAVLink camera components advertise (may be empty)."""

    @abstractmethod
    def close(self) -> None:
        """Stop the link's threads and close the connection. Safe to call twice."""
