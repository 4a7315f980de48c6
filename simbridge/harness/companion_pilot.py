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

# A mission state's name, looked up: an enum's ``name`` is a descriptor call, once every step.
_STATE_NAMES = {s: s.name for s in MissionState}
# Read once, not off the enum every step (docs/design.md, "Two ways to fly the simulator").
_ON_GROUND = LandedState.ON_GROUND
_SAFE_LANDING, _LANDED = MissionState.SAFE_LANDING, MissionState.LANDED
_FOLLOWING = MissionState.FOLLOWING
_new = tuple.__new__  # builds a named tuple from all its fields, in order, without its __new__


def companion_telemetry(tel: VehicleTelemetry) -> Telemetry:
    """The companion's view of the simulated vehicle, as its MAVLink link would give it."""
    # In the fields' order (position, velocity, yaw, landed, roll, pitch): one every step,
    # built by tuple.__new__, half the time of the named tuple's own __new__ (a Python frame).
    return _new(Telemetry, (tel.position_ned_m, tel.velocity_ned_m_s, tel.yaw_rad,
                            tel.landed_state is _ON_GROUND, tel.roll_rad, tel.pitch_rad))


class CompanionPilot:
    """The companion core (:class:`companion.core.pilot.Pilot`, or a wrapper of it such as the
    flight recorder's) flying the simulator."""

    def __init__(self, core: CorePilot) -> None:
        self.core = core

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> None:
        self.core.on_frame(t_s, frame_rgb)

    def step(self, t_s: float, telemetry: VehicleTelemetry) -> PilotOutput:
        d = self.core.step(t_s, companion_telemetry(telemetry))
        sp, state = d.setpoint, d.state
        off_marker = state is _SAFE_LANDING or (
            state is _LANDED and d.reason is not None
        )
        # position, yaw, land, state, following, failure, velocity, marker
        return _new(PilotOutput, ((sp.north_m, sp.east_m, sp.down_m), sp.yaw_rad, d.land,
                                  _STATE_NAMES[state], state is _FOLLOWING,
                                  d.reason if off_marker else None, sp.velocity_ned_m_s,
                                  self.core.marker_ne))
