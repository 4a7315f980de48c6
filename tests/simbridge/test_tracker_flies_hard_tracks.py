"""Lockstep: the hard tracks only Redline's tracker flies (the README's Scoreboard), and its
search for a lost line: bounded in height and time, then the line-lost landing."""

from __future__ import annotations

import numpy as np
import pytest

from companion.core.params import preset
from companion.core.pilot import Pilot
from simbridge.harness.companion_pilot import CompanionPilot
from simbridge.harness.flights import at_planner_rate
from simbridge.lockstep.metrics import FlightRecord, compute_metrics
from simbridge.lockstep.runner import LockstepParams, fly
from simbridge.world.track import Marker, Strip, Track, builtin_track

SEARCH_HEIGHT_M = preset("redline").tracking.search_height_m


def flight(track: Track) -> FlightRecord:
    sim = at_planner_rate(LockstepParams(), preset("redline"))
    return fly(track, CompanionPilot(Pilot(preset("redline"), sim.camera.width_px,
                                           sim.camera.height_px)), sim)


@pytest.mark.parametrize("name", ["hairpin_170", "zigzag_03", "start_behind",
                                  "corner_out_of_view"])
def test_redline_follows_the_hard_track_to_its_marker(name: str) -> None:
    m = compute_metrics(flight(builtin_track(name)))
    assert m.success, m.failure
    assert m.line_covered >= 0.9


def test_a_corner_out_of_view_is_found_by_climbing() -> None:
    rec = flight(builtin_track("corner_out_of_view"))
    heights = -rec.position_ned_m[:, 2]
    held = np.array([s == "HOLDING" for s in rec.state])
    assert heights[held].max() > 1.5  # it climbed while it searched ...
    assert heights.max() < SEARCH_HEIGHT_M + 0.1  # ... no higher than the search height


def test_a_line_that_ends_without_a_marker_ends_the_search_in_a_landing() -> None:
    """Nothing to find: the search climbs over where the line was lost, then lands there,
    saying the line was lost, within the search's hold."""
    end = (-1.0, 0.0)
    rec = flight(Track("no_marker", (Strip((0.0, 0.0), end),), Marker((3.0, 3.0))))
    assert rec.pilot_failure == "line lost with no marker in view; landing after the hold"
    assert rec.touchdown_ne_m is not None
    assert np.hypot(*np.subtract(rec.touchdown_ne_m, end)) < 0.3
    heights = -rec.position_ned_m[:, 2]
    assert 1.5 < heights.max() < SEARCH_HEIGHT_M + 0.1
    held = np.array([s == "HOLDING" for s in rec.state])
    hold_s = rec.t_s[held][-1] - rec.t_s[held][0]
    assert 5.0 < hold_s <= preset("redline").tracking.search_hold_s + 0.01
