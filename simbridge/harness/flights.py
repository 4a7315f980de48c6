"""Lockstep missions with the companion core as the pilot, recorded as companion flight logs.

A recorded flight's folder holds ``flight.mcap`` only (frames, IPS results, decisions; replay it
with ``companion replay DIR``): lockstep flights have no MAVLink traffic, so no ``mavlink.tlog``.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from companion.core.params import DEFAULT_PRESET, PRESETS, ParamError, PilotParams, preset_params
from companion.core.pilot import Pilot
from companion.flightlog import (
    LOG_FILE,
    FlightLogError,
    FlightRecorder,
    RecordingPilot,
    flight_info,
    prepare_log_dir,
)
from companion.flightlog.schema import META_SETUP, META_TRACK, dumps
from simbridge.harness.companion_pilot import CompanionPilot
from simbridge.lockstep.metrics import FlightRecord, compute_metrics
from simbridge.lockstep.runner import LockstepParams, fly
from simbridge.world.track import Track, track_to_csv

__all__ = [
    "DEFAULT_PRESET",
    "PRESET_NAMES",
    "SETUP_ERRORS",
    "fly_preset",
    "fly_recorded",
    "log_file_in",
    "prepare_log_dir",
]

log = logging.getLogger(__name__)

PRESET_NAMES = tuple(sorted(PRESETS))  # the companion's parameter presets
# What setting a flight up raises: an unknown preset or a bad alpha, a log folder in use.
SETUP_ERRORS: tuple[type[Exception], ...] = (ParamError, FlightLogError)


def fly_preset(track: Track, sim: LockstepParams, preset: str, alpha: float | None = None, *,
               log_file: Path | None = None, argv: list[str] | None = None) -> FlightRecord:
    """One mission with the companion's ``preset`` (flying the paper's ``alpha`` if given);
    recorded into the new MCAP file ``log_file`` if given, with ``argv`` as the command line."""
    params = preset_params(preset, alpha)
    sim = at_planner_rate(sim, params)
    if log_file is None:
        return fly(track, CompanionPilot(Pilot(params, sim.camera.width_px, sim.camera.height_px)),
                   sim)
    return fly_recorded(track, params, sim, log_file, preset=preset, argv=argv)


def at_planner_rate(sim: LockstepParams, params: PilotParams) -> LockstepParams:
    """``sim`` with the pilot called every planner period of the core's ``params``, as
    ``companion run`` ticks it (docs/algorithm.md, "Redline's trajectory")."""
    return dataclasses.replace(sim, planner_period_s=params.planner.period_s)


def log_file_in(folder: Path | None) -> Path:
    """The flight log file to write in ``folder`` (created; None: a new dated folder)."""
    return prepare_log_dir(folder) / LOG_FILE


def fly_recorded(track: Track, params: PilotParams, sim: LockstepParams, log_file: Path, *,
                 preset: str | None = None, argv: list[str] | None = None) -> FlightRecord:
    """Fly one lockstep mission and record it into the MCAP file ``log_file`` (new)."""
    sim = at_planner_rate(sim, params)
    w, h = sim.camera.width_px, sim.camera.height_px
    recorder = FlightRecorder(log_file, background=False)
    recorder.metadata("redline.flight", flight_info(
        "simbridge fly", "simulated",
        "none: lockstep flights have no MAVLink traffic (frames and decisions only)",
        argv=dumps(argv if argv is not None else []), track=track.name))
    recorder.metadata(META_TRACK, {"name": track.name, "csv": track_to_csv(track)})
    recorder.metadata(META_SETUP, {"lockstep_params": dumps(dataclasses.asdict(sim))})
    core = RecordingPilot(Pilot(params, w, h), recorder, params, w, h, frame_time="capture",
                          latency_s=sim.camera.latency_s,
                          time_ns=lambda t_s: round(t_s * 1e9), preset=preset)
    outcome: dict[str, object] = {"error": "the simulation raised"}
    try:
        rec = fly(track, CompanionPilot(core), sim)
        outcome = compute_metrics(rec).as_dict() | {"track": track.name}
    finally:
        recorder.close(outcome)
    log.info("flight log: %s", log_file)
    return rec
