"""The companion core as a lockstep :class:`simbridge.lockstep.runner.Pilot`.

This adapter turns the simulator's telemetry into the companion's and the companion's
decisions into the simulator's commands. The companion never imports simbridge.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from companion.core.pilot import CorePilot
from companion.core.types import MissionState, Telemetry
from simbridge.autopilot.modes import LandedState
from simbridge.autopilot.telemetry import VehicleTelemetry
from simbridge.lockstep.runner import PilotOutput


def companion_telemetry(tel: VehicleTelemetry) -> Telemetry:
    """The companion's view of the simulated vehicle, as its MAVLink link would give it."""
    return Telemetry(
        position_ned_m=tel.position_ned_m,
        velocity_ned_m_s=tel.velocity_ned_m_s,
        yaw_rad=tel.yaw_rad,
        landed=tel.landed_state is LandedState.ON_GROUND,
        roll_rad=tel.roll_rad,
        pitch_rad=tel.pitch_rad,
    )


class CompanionPilot:
    """The companion core (:class:`companion.core.pilot.Pilot`, or a wrapper of it such as the
    flight recorder's) flying the simulator."""

    def __init__(self, core: CorePilot) -> None:
        self.core = core

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> None:
        self.core.on_frame(t_s, frame_rgb)

    def step(self, t_s: float, telemetry: VehicleTelemetry) -> PilotOutput:
        d = self.core.step(t_s, companion_telemetry(telemetry))
        sp = d.setpoint
        off_marker = d.state is MissionState.SAFE_LANDING or (
            d.state is MissionState.LANDED and d.reason is not None
        )
        return PilotOutput(
            position_ned_m=(sp.north_m, sp.east_m, sp.down_m),
            yaw_rad=sp.yaw_rad,
            land=d.land,
            state=d.state.name,
            following=d.state is MissionState.FOLLOWING,
            failure=d.reason if off_marker else None,
        )
