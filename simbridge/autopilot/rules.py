"""The autopilot's parameters: :class:`AutopilotRules`, where PX4 and ArduPilot Copter differ
(docs/mavlink.md), and :class:`EstimateNoise`, the noise on its estimate; :class:`AutopilotError`
for a bad configuration."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from simbridge.autopilot.modes import CommandResult, FlightMode


class AutopilotError(ValueError):
    """Bad autopilot configuration or a call that breaks the clock's order."""


def _positive(value: float) -> bool:
    return math.isfinite(value) and value > 0


@dataclass(frozen=True)
class AutopilotRules:
    """Where PX4 and ArduPilot Copter behave differently (defaults: PX4; docs/mavlink.md)."""

    name: str = "px4"
    offboard_requires_stream: bool = True  # PX4: setpoints must stream before OFFBOARD
    offboard_stream_rate_hz: float = 2.0  # PX4: faster than 2 Hz ...
    offboard_stream_window_s: float = 1.0  # ... over the last second (newer PX4: > 1 s of them)
    offboard_uses_streamed_target: bool = True  # PX4 flies the last streamed setpoint at once;
    # ArduPilot GUIDED starts by holding position and ignores targets sent outside GUIDED
    offboard_loss_timeout_s: float | None = 1.0  # PX4 COM_OF_LOSS_T; None: targets persist
    offboard_loss_action: FlightMode = FlightMode.HOLD  # PX4 COM_OBL_RC_ACT 0 (position hold)
    feed_forward_timeout_s: float | None = None  # a target's velocity is dropped (its position
    # kept) this long after it came; PX4: None (it lasts as the target does); ArduPilot
    # GUID_TIMEOUT 3 s (docs/mavlink.md, 'ArduPilot Copter')
    offboard_can_takeoff: bool = True  # PX4 lifts off to an OFFBOARD setpoint above the floor;
    # ArduPilot needs NAV_TAKEOFF in GUIDED
    takeoff_in_offboard: bool = False  # ArduPilot: NAV_TAKEOFF only in GUIDED, which it stays
    # in, holding the take-off point; PX4: AUTO.TAKEOFF, then AUTO.LOITER (HOLD)
    takeoff_refusal: CommandResult = CommandResult.DENIED  # PX4 denies; ArduPilot: FAILED
    takeoff_altitude_m: float = 1.1  # MIS_TAKEOFF_ALT, the mission's z_H (docs/algorithm.md)
    takeoff_speed_m_s: float = 1.5  # PX4 MPC_TKO_SPEED
    land_speed_m_s: float = 0.7  # PX4 MPC_LAND_SPEED
    land_detect_s: float = 0.5  # still on the floor this long = landed (ours; PX4's detector
    # takes a few hundred ms)
    disarm_preflight_s: float | None = 10.0  # PX4 COM_DISARM_PRFLT; None: never
    disarm_after_land_s: float | None = 2.0  # PX4 COM_DISARM_LAND; None: never

    def __post_init__(self) -> None:
        bad = []
        if not all(map(_positive, (self.offboard_stream_rate_hz, self.offboard_stream_window_s))):
            bad.append("offboard stream rate and window must be finite and > 0")
        if self.offboard_loss_timeout_s is not None and not _positive(self.offboard_loss_timeout_s):
            bad.append("offboard_loss_timeout_s must be finite and > 0, or None")
        if self.feed_forward_timeout_s is not None and not _positive(self.feed_forward_timeout_s):
            bad.append("feed_forward_timeout_s must be finite and > 0, or None")
        if self.offboard_loss_action not in (FlightMode.HOLD, FlightMode.LAND):
            bad.append("offboard_loss_action must be FlightMode.HOLD or FlightMode.LAND")
        if not 0.1 <= self.takeoff_altitude_m <= 10.0:
            bad.append(f"takeoff_altitude_m {self.takeoff_altitude_m} not in 0.1..10")
        if not all(map(_positive, (self.takeoff_speed_m_s, self.land_speed_m_s))):
            bad.append("takeoff_speed_m_s and land_speed_m_s must be finite and > 0")
        if not (math.isfinite(self.land_detect_s) and self.land_detect_s >= 0):
            bad.append("land_detect_s must be finite and >= 0")
        for v in (self.disarm_preflight_s, self.disarm_after_land_s):
            if v is not None and not (math.isfinite(v) and v >= 0):
                bad.append("disarm delays must be finite and >= 0, or None")
        if bad:
            raise AutopilotError(f"AutopilotRules {self.name!r}: " + "; ".join(bad))

    def takeoff_denied(self, armed: bool, on_ground: bool, in_offboard: bool,
                       altitude_m: float) -> str | None:
        """Why a take-off to ``altitude_m`` is refused now, if it is."""
        if not armed:
            return "Takeoff denied: arm the vehicle first"
        if not on_ground:
            return "Takeoff denied: already flying"
        if self.takeoff_in_offboard and not in_offboard:
            return "Takeoff denied: switch to GUIDED (offboard) mode first"
        if not (math.isfinite(altitude_m) and 0.1 <= altitude_m <= 10.0):
            return f"Takeoff denied: altitude {altitude_m} m must be 0.1..10 m above the floor"
        return None

    @classmethod
    def px4(cls, **overrides: Any) -> AutopilotRules:
        """PX4 (around v1.14) defaults; keyword arguments override fields."""
        return replace(cls(), **overrides)

    @classmethod
    def ardupilot(cls, **overrides: Any) -> AutopilotRules:
        """ArduPilot Copter defaults; keyword arguments override fields."""
        base = cls(
            name="ardupilot",
            offboard_requires_stream=False,  # GUIDED needs no prior stream
            offboard_uses_streamed_target=False,
            offboard_loss_timeout_s=None,  # GUID_TIMEOUT applies to velocity targets only
            feed_forward_timeout_s=3.0,  # GUID_TIMEOUT
            offboard_can_takeoff=False,
            takeoff_in_offboard=True,
            takeoff_refusal=CommandResult.FAILED,
            takeoff_speed_m_s=2.5,  # WPNAV_SPEED_UP 250 cm/s
            land_speed_m_s=0.5,  # LAND_SPEED 50 cm/s
            disarm_preflight_s=10.0,  # DISARM_DELAY 10 s
            disarm_after_land_s=10.0,  # DISARM_DELAY 10 s
        )
        return replace(base, **overrides)


@dataclass(frozen=True)
class EstimateNoise:
    """Gauss-Markov noise on the position/velocity estimate the controller and telemetry see."""

    position_std_m: float = 0.0  # 0 = off (default)
    velocity_std_m_s: float = 0.0
    correlation_time_s: float = 0.5  # how slowly the error wanders (ours)

    def __post_init__(self) -> None:
        if self.position_std_m < 0 or self.velocity_std_m_s < 0 or self.correlation_time_s <= 0:
            raise AutopilotError("EstimateNoise: std must be >= 0, correlation_time_s > 0")

    @property
    def enabled(self) -> bool:
        return self.position_std_m > 0 or self.velocity_std_m_s > 0
