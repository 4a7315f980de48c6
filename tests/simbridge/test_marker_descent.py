"""Redline centres on the marker while it descends (docs/algorithm.md, 'Redline's
trajectory'): the landing starts low, over the marker."""

from __future__ import annotations

import numpy as np

from companion.core.params import preset
from companion.core.pilot import Pilot
from simbridge.harness.companion_pilot import CompanionPilot
from simbridge.harness.flights import at_planner_rate
from simbridge.lockstep.metrics import compute_metrics
from simbridge.lockstep.runner import LockstepParams, fly
from simbridge.world.track import builtin_track


def test_the_default_track_lands_on_the_marker_from_the_centring_height() -> None:
    params = preset("redline")
    sim = at_planner_rate(LockstepParams(), params)
    track = builtin_track()
    rec = fly(track, CompanionPilot(Pilot(params, sim.camera.width_px, sim.camera.height_px)),
              sim)
    m = compute_metrics(rec)
    assert m.success, m.failure
    assert m.landing_error_m is not None and m.landing_error_m < 0.03
    state = np.array(rec.state)
    centring, landing = state == "END_MARKER", state == "LANDING"
    height = -rec.position_ned_m[:, 2]
    first_landing = int(np.argmax(landing))
    # the land command comes near the centring height, not the cruise height of 1.1 m
    assert height[first_landing] < params.tracking.marker_height_m + 0.2
    # while centring the setpoint never goes below that height, nor below the slope from the
    # marker (the marker stays in view; 5 cm for the pilot's estimate of where the marker is)
    t = params.tracking
    sp_height = -rec.setpoint_ned_m[centring, 2]
    to_marker = np.hypot(*(rec.position_ned_m[centring, :2] - track.marker.centre).T)
    slope = np.minimum(params.planner.height_m,
                       t.marker_height_m + t.marker_descent_slope * (to_marker - 0.05))
    assert sp_height.min() >= t.marker_height_m - 1e-9
    assert np.all(sp_height >= slope - 1e-9)
    assert sp_height[0] > t.marker_height_m + 0.1  # found off centre: not at the bottom at once
