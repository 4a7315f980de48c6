"""The redline preset's trajectory (docs/algorithm.md, 'Redline's trajectory') in lockstep
flights of the default track: faster than the paper's planner, as accurate, at 5 and 30 Hz."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.core.params import preset_params
from companion.core.pilot import Pilot
from companion.core.types import Decision, MissionState, Telemetry
from simbridge.harness.companion_pilot import CompanionPilot
from simbridge.harness.flights import at_planner_rate
from simbridge.lockstep.metrics import Metrics, compute_metrics
from simbridge.lockstep.runner import LockstepParams, fly
from simbridge.sensors.camera import CameraParams
from simbridge.world.track import builtin_track


class Recording(Pilot):
    """A pilot that keeps every decision it makes."""

    decisions: list[Decision]

    def step(self, t_s: float, telemetry: Telemetry) -> Decision:
        d = super().step(t_s, telemetry)
        self.decisions.append(d)
        return d


def flight(preset: str, rate_hz: float = 5.0) -> tuple[Metrics, list[Decision]]:
    sim = at_planner_rate(LockstepParams(camera=CameraParams(rate_hz=rate_hz)),
                          preset_params(preset))
    pilot = Recording(preset_params(preset), sim.camera.width_px, sim.camera.height_px)
    pilot.decisions = []
    return compute_metrics(fly(builtin_track(), CompanionPilot(pilot), sim)), pilot.decisions


@pytest.mark.parametrize("rate_hz", [5.0, 30.0])
def test_redline_flies_the_default_track_fast_and_on_the_line(rate_hz: float) -> None:
    m, _ = flight("redline", rate_hz)
    assert m.success, m.failure
    assert m.mission_time_s is not None and m.mission_time_s < 22.0  # the paper's: 34 s
    assert m.landing_error_m is not None and m.landing_error_m < 0.03
    assert m.path_error_mean_m < 0.03 and m.path_error_max_m < 0.10
    assert m.line_covered >= 0.99


def test_the_setpoints_carry_the_carrots_velocity_and_the_papers_none() -> None:
    _, decisions = flight("redline")
    following = [d.setpoint for d in decisions if d.state is MissionState.FOLLOWING]
    speeds = [math.hypot(*sp.velocity_ned_m_s[:2]) for sp in following if sp.velocity_ned_m_s]
    assert len(speeds) > 0.95 * len(following)  # all but the hand-overs at a map's end
    params = preset_params("redline").trajectory
    assert max(speeds) <= params.speed_max_m_s + 1e-9
    assert np.median(speeds) > 0.5 * params.speed_max_m_s  # mostly at speed
    assert min(speeds) < params.corner_speed_m_s + 0.05  # and slowed for the corners
    _, paper = flight("paper")
    assert all(d.setpoint.velocity_ned_m_s is None for d in paper)

