"""Lockstep passes a setpoint's velocity to the autopilot: the companion's decision through
:class:`CompanionPilot`, the pilot's output through the runner (docs/algorithm.md, 'Velocity
feed-forward')."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from companion.core.types import Decision, MissionState, Setpoint, Telemetry
from simbridge.autopilot.autopilot import Autopilot
from simbridge.autopilot.telemetry import VehicleTelemetry
from simbridge.harness.companion_pilot import CompanionPilot
from simbridge.lockstep.runner import LockstepParams, PilotOutput, fly
from simbridge.world.track import builtin_track

HOVER = (0.0, 0.0, -1.1)
FF = 0.3  # m/s north
P_OVER_D = 0.24 / 0.1  # the Minidrone's position P over its D (docs/algorithm.md)


class HoverWithVelocity:
    """Takes off, then holds HOVER with a northward feed-forward (or none) for 6 s, and lands."""

    def __init__(self, velocity: tuple[float, float, float] | None) -> None:
        self.velocity = velocity

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> None:
        pass

    def step(self, t_s: float, telemetry: VehicleTelemetry) -> PilotOutput:
        if t_s < 2.0:
            return PilotOutput(HOVER, 0.0, False, "TAKEOFF", False)
        return PilotOutput(HOVER, 0.0, t_s > 8.0, "HOLD", False, None, self.velocity)


def _north_offset(velocity: tuple[float, float, float] | None) -> float:
    record = fly(builtin_track(), HoverWithVelocity(velocity), LockstepParams(max_time_s=12.0))
    k = int(np.searchsorted(record.t_s, 8.0))
    return float(record.position_ned_m[k, 0] - HOVER[0])


def test_the_runner_flies_the_pilots_velocity_as_a_feed_forward() -> None:
    # A fixed position with a velocity: the loop settles where P x error balances D x the
    # feed-forward, FF / (P / D) past the position; without one it holds the position.
    assert _north_offset((FF, 0.0, 0.0)) == pytest.approx(FF / P_OVER_D, abs=0.03)
    assert _north_offset(None) == pytest.approx(0.0, abs=0.01)


class OneDecision:
    """A core whose every step decides ``setpoint``."""

    state = MissionState.FOLLOWING
    safety_fault = None
    marker_ne = None

    def __init__(self, setpoint: Setpoint) -> None:
        self.setpoint = setpoint

    def on_frame(self, t_s: float, frame_rgb: NDArray[np.uint8]) -> None:
        pass

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        return Decision(t_s, MissionState.FOLLOWING, self.setpoint, False)


@pytest.mark.parametrize("velocity", [(0.4, -0.1, 0.0), None])
def test_the_companions_setpoint_velocity_reaches_the_pilot_output(
        velocity: tuple[float, float, float] | None) -> None:
    core = OneDecision(Setpoint(1.0, 2.0, -1.1, 0.0, velocity))
    out = CompanionPilot(core).step(0.0, Autopilot().telemetry())  # type: ignore[arg-type]
    assert out.position_ned_m == (1.0, 2.0, -1.1) and out.velocity_ned_m_s == velocity
