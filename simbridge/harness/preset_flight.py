"""A lockstep mission flown by the companion core of a named preset, recorded or not."""

from __future__ import annotations

from pathlib import Path

from companion.core.params import preset
from simbridge.harness.companion_pilot import CompanionPilot
from simbridge.harness.fly import fly_recorded
from simbridge.lockstep.metrics import FlightRecord
from simbridge.lockstep.runner import LockstepParams, fly
from simbridge.world.track import Track


def fly_preset(track: Track, preset_name: str, sim: LockstepParams, *,
               log_file: Path | None = None, argv: list[str] | None = None) -> FlightRecord:
    """Fly ``track`` with the companion preset ``preset_name`` as the pilot; with ``log_file``
    (a new MCAP file) the flight is recorded, ``argv`` saying in its metadata how it was made."""
    params = preset(preset_name)
    if log_file is not None:
        return fly_recorded(track, params, sim, log_file, preset=preset_name, argv=argv)
    return fly(track, CompanionPilot(params, sim.camera.width_px, sim.camera.height_px), sim)
