"""What a driver keeps of the vehicle's telemetry, written by its receive thread under its lock."""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field

from companion.adapters.vehicle_link import TelemetrySample
from companion.core.types import Telemetry

log = logging.getLogger(__name__)

LANDED_ON_GROUND = 1  # MAV_LANDED_STATE_ON_GROUND; MAVSDK's LandedState.ON_GROUND too


@dataclass
class VehicleState:
    """The newest position, attitude, landed state and home, and the autopilot's messages."""

    position: tuple[float, ...] | None = None  # north, east, down (m), then velocity (m/s)
    position_s: float = 0.0  # when the position arrived (link clock)
    yaw_rad: float | None = None
    roll_pitch_rad: tuple[float, float] = (0.0, 0.0)
    landed_state: int | None = None  # MAV_LANDED_STATE, once the vehicle has sent one
    home: bool = False
    origin: bool = False  # GPS_GLOBAL_ORIGIN seen: the EKF has its origin (ArduPilot)
    estimator: tuple[str, int] | None = None  # (EKF_STATUS_REPORT or ESTIMATOR_STATUS, flags)
    local_position_ok: bool | None = None  # MAVSDK's health, with that driver
    texts: deque[tuple[float, str]] = field(default_factory=lambda: deque(maxlen=50))
    not_finite: int = 0  # position and attitude samples dropped for a NaN or an infinity
    corrupt: int = 0  # packets dropped as not MAVLink: garbage bytes, bad CRC (rx thread)

    def set_position(self, values: tuple[float, ...], t_s: float) -> bool:
        """Keep north, east, down and their velocities, arrived at ``t_s``, if all are
        finite; a sample that is not is dropped (and counted), so the position goes stale."""
        if not self._finite("position", values):
            return False
        self.position, self.position_s = tuple(float(v) for v in values), t_s
        return True

    def set_attitude(self, roll_rad: float, pitch_rad: float, yaw_rad: float) -> None:
        """Keep the attitude if it is finite; drop (and count) it otherwise."""
        if self._finite("attitude", (roll_rad, pitch_rad, yaw_rad)):
            self.roll_pitch_rad, self.yaw_rad = (float(roll_rad), float(pitch_rad)), float(yaw_rad)

    def _finite(self, what: str, values: tuple[float, ...]) -> bool:
        if all(math.isfinite(v) for v in values):
            return True
        self.not_finite += 1
        if self.not_finite in (1, 10, 100) or self.not_finite % 1000 == 0:
            log.warning("dropped a %s sample that is not finite %s (%d dropped so far)",
                        what, tuple(values), self.not_finite)
        return False

    def sample(self, landed: bool) -> TelemetrySample | None:
        """The telemetry (``landed`` as the driver judges it); None until position and yaw."""
        pos, yaw = self.position, self.yaw_rad
        if pos is None or yaw is None:
            return None
        tel = Telemetry((pos[0], pos[1], pos[2]), (pos[3], pos[4], pos[5]), yaw, landed,
                        *self.roll_pitch_rad)
        return TelemetrySample(self.position_s, tel)

    def statustexts(self, since_s: float | None = None) -> list[str]:
        """The STATUSTEXTs (oldest first), those that arrived at or after ``since_s`` if given."""
        return [text for t, text in self.texts if since_s is None or t >= since_s]

    def text_since(self, t_s: float) -> str | None:
        """The newest STATUSTEXT since a command sent at ``t_s`` (50 ms of slack), for the
        ``statustext`` of its refusal."""
        texts = self.statustexts(t_s - 0.05)
        return texts[-1] if texts else None
