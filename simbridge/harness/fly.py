"""``simbridge fly``: one lockstep mission (or an alpha sweep) with the companion as the pilot.

Every flight is recorded (``--log DIR``, default ``flight-YYYYmmdd-HHMMSS/`` in the current
directory; ``--no-log`` to skip) as a companion flight log: every frame, IPS result and
decision, replayable with ``companion replay DIR``. Lockstep flights have no MAVLink traffic,
so the folder holds ``flight.mcap`` only (no ``mavlink.tlog``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from pathlib import Path

from companion.core.params import (
    DEFAULT_PRESET,
    PRESETS,
    ParamError,
    PilotParams,
    override,
    paper_alpha,
    preset,
)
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
from simbridge.lockstep.metrics import FlightRecord, Metrics, compute_metrics, format_table
from simbridge.lockstep.runner import LockstepParams, fly
from simbridge.sensors.camera import CameraParams
from simbridge.vehicle.controller_params import CONTROLLER_PRESETS
from simbridge.world.track import Track, TrackError, random_track, resolve_track, track_to_csv

log = logging.getLogger(__name__)


def add_fly_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--track", default="mathworks_default",
                   help="built-in track name or a CSV file (default: %(default)s)")
    p.add_argument("--random-track", type=int, metavar="SEED",
                   help="fly a random track generated from SEED instead of --track")
    p.add_argument("--preset", default=DEFAULT_PRESET, choices=sorted(PRESETS),
                   help="companion parameters: 'paper' (Table I, Algorithm 2 as published), "
                        "'authors' (their Simulink model), 'redline' (the paper plus Redline's "
                        "tracker for hairpins and busy views) "
                        "(default: %(default)s)")
    p.add_argument("--alpha", type=float, metavar="A",
                   help="the paper's alpha (0.03, 0.04, 0.05); mapped to metres of lead per "
                        "pixel as the README explains (default: the preset's)")
    p.add_argument("--sweep-alpha", metavar="A,A,...",
                   help="fly one mission per paper alpha and print the paper's comparison table")
    p.add_argument("--controller", default="simulink", choices=sorted(CONTROLLER_PRESETS),
                   help="autopilot controller preset (default: %(default)s)")
    p.add_argument("--camera-rate", type=float, default=5.0, metavar="HZ",
                   help="camera frame rate (default: %(default)s Hz, the competition's)")
    p.add_argument("--seed", type=int, default=0, help="simulation seed (default: %(default)s)")
    p.add_argument("--max-time", type=float, default=180.0, metavar="S",
                   help="simulated seconds before giving up (default: %(default)s)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="write trajectory.csv and the track and velocity plots to DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--log", type=Path, metavar="DIR",
                   help="write the flight log (frames, IPS results, decisions; replay it with "
                        "`companion replay DIR`) to DIR (default: flight-YYYYmmdd-HHMMSS in "
                        "the current directory; a sweep writes one sub-folder per alpha)")
    p.add_argument("--no-log", action="store_true", help="do not write a flight log")


def _pilot_params(args: argparse.Namespace, alpha: float | None) -> PilotParams:
    params = preset(args.preset)
    if alpha is not None:
        planner = override(params.planner, alpha_m_per_px=paper_alpha(alpha))
        params = dataclasses.replace(params, planner=planner)
    return params


def fly_once(track: Track, args: argparse.Namespace, alpha: float | None,
             log_dir: Path | None = None) -> FlightRecord:
    """One mission with the options of ``simbridge fly``; recorded into ``log_dir`` if given."""
    params = _pilot_params(args, alpha)
    sim = LockstepParams(
        controller=args.controller,
        camera=CameraParams(rate_hz=args.camera_rate),
        max_time_s=args.max_time,
        seed=args.seed,
    )
    if log_dir is None:
        return fly(track, CompanionPilot(params, sim.camera.width_px, sim.camera.height_px), sim)
    return fly_recorded(track, params, sim, prepare_log_dir(log_dir) / LOG_FILE,
                        preset=args.preset, argv=sys.argv[1:])


def fly_recorded(track: Track, params: PilotParams, sim: LockstepParams, log_file: Path, *,
                 preset: str | None = None, argv: list[str] | None = None) -> FlightRecord:
    """Fly one lockstep mission and record it into the MCAP file ``log_file`` (new)."""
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
        rec = fly(track, CompanionPilot(params, w, h, core=core), sim)
        outcome = compute_metrics(rec).as_dict() | {"track": track.name}
    finally:
        recorder.close(outcome)
    log.info("flight log: %s", log_file)
    return rec


def run_fly(args: argparse.Namespace) -> int:
    try:
        track = random_track(args.random_track) if args.random_track is not None else (
            resolve_track(args.track))
        alphas = _parse_alphas(args.sweep_alpha) if args.sweep_alpha else [args.alpha]
        log_root = None if args.no_log else prepare_log_dir(args.log)
        rows: list[tuple[str, Metrics]] = []
        for alpha in alphas:
            log_dir = log_root / f"alpha-{alpha}" if log_root and len(alphas) > 1 else log_root
            rec = fly_once(track, args, alpha, log_dir)
            rows.append((f"alpha={alpha}" if alpha is not None else track.name,
                         compute_metrics(rec)))
            if args.out:
                out = args.out / f"alpha-{alpha}" if len(alphas) > 1 else args.out
                _write_outputs(out, rec)
    except (TrackError, ParamError, ValueError, FlightLogError) as exc:
        print(f"simbridge fly: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        payload = [m.as_dict() | {"name": n} for n, m in rows]
        print(json.dumps(payload[0] if len(payload) == 1 else payload, indent=2))
    else:
        print(f"track {track.name}: {len(track.strips)} strips, {track.length_m:.2f} m; "
              f"preset {args.preset}, controller {args.controller}, seed {args.seed}")
        print(format_table(rows))
        for n, m in rows:
            print(f"{n}: {m.sim_time_s:.1f} s simulated in {m.wall_time_s:.2f} s wall "
                  f"({m.real_time_factor:.0f}x real time)", file=sys.stderr)
    return 0 if all(m.success for _, m in rows) else 1


def _parse_alphas(text: str) -> list[float | None]:
    try:
        return [float(a) for a in text.split(",") if a.strip()]
    except ValueError:
        raise ParamError(f"--sweep-alpha wants numbers separated by commas, not {text!r}") from None


def _write_outputs(out: Path, rec: FlightRecord) -> None:
    from simbridge.lockstep.plots import plot_flight, write_trajectory_csv

    out.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(rec, out / "trajectory.csv")
    try:
        plot_flight(rec, out)
    except ImportError:
        log.warning("matplotlib is not installed: wrote %s/trajectory.csv but no plots "
                    "(pip install 'redline[plots]')", out)
