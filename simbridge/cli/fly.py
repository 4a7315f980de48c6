"""``simbridge fly``: one lockstep mission (or an alpha sweep) with the companion as the pilot.

Every flight is recorded (``--log DIR``, default ``flight-YYYYmmdd-HHMMSS/`` in the current
directory; ``--no-log`` to skip) as a companion flight log: every frame, IPS result and
decision, replayable with ``companion replay DIR``. Lockstep flights have no MAVLink traffic,
so the folder holds ``flight.mcap`` only (no ``mavlink.tlog``).

Wiring: :func:`add_fly_arguments` fills a parser, :func:`run_fly` flies (through
:mod:`simbridge.harness.flights`) and prints the metrics, returning the exit code: 0 when every
mission succeeded, 1 when one failed, 2 for a configuration error.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from simbridge.cli.options import (
    add_camera_rate_argument,
    add_condition_argument,
    add_floor_image_arguments,
    add_track_arguments,
    chosen_floor,
    chosen_track,
    positive_arg,
)
from simbridge.eval.conditions import under
from simbridge.harness.flights import (
    DEFAULT_PRESET,
    PRESET_NAMES,
    SETUP_ERRORS,
    fly_preset,
    log_file_in,
    prepare_log_dir,
)
from simbridge.lockstep.metrics import FlightRecord, Metrics, compute_metrics, format_table
from simbridge.lockstep.runner import LockstepParams
from simbridge.sensors.camera import CameraParams
from simbridge.vehicle.controller_params import CONTROLLER_PRESETS
from simbridge.world.track import TrackError

log = logging.getLogger(__name__)

_CONFIG_ERRORS: tuple[type[Exception], ...] = (TrackError, ValueError, *SETUP_ERRORS)


def add_fly_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``simbridge fly`` (help texts name their defaults)."""
    add_track_arguments(p)
    p.add_argument("--preset", default=DEFAULT_PRESET, choices=PRESET_NAMES,
                   help="companion parameters: 'paper' (Table I, Algorithm 2 as published), "
                        "'authors' (their Simulink model), 'redline' (the paper plus Redline's "
                        "tracker for hairpins and busy views), 'hough' (the peer baseline: "
                        "a common open-source follower) "
                        "(default: %(default)s)")
    p.add_argument("--alpha", type=float, metavar="A",
                   help="the paper's alpha (0.03, 0.04, 0.05); mapped to metres of lead per "
                        "pixel as the README explains (default: the preset's)")
    p.add_argument("--sweep-alpha", metavar="A,A,...",
                   help="fly one mission per paper alpha and print the paper's comparison table")
    p.add_argument("--controller", default="simulink", choices=sorted(CONTROLLER_PRESETS),
                   help="autopilot controller preset (default: %(default)s)")
    add_camera_rate_argument(p)
    add_condition_argument(p)
    add_floor_image_arguments(p)
    p.add_argument("--seed", type=int, default=0, help="simulation seed (default: %(default)s)")
    p.add_argument("--max-time", type=positive_arg, default=180.0, metavar="S",
                   help="simulated seconds before giving up (default: %(default)s)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="write trajectory.csv and the track and velocity plots to DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--log", type=Path, metavar="DIR",
                   help="write the flight log (frames, IPS results, decisions; replay it with "
                        "`companion replay DIR`) to DIR (default: flight-YYYYmmdd-HHMMSS in "
                        "the current directory; a sweep writes one sub-folder per alpha)")
    p.add_argument("--no-log", action="store_true", help="do not write a flight log")
    p.add_argument("--precision-landing", action="store_true",
                   help="send the marker as landing targets and hand the descent to the PX4 "
                   "autopilot's precision landing, as companion run --precision-landing does")


def run_fly(args: argparse.Namespace) -> int:
    """Fly every mission the options ask for and print their metrics."""
    try:
        track = chosen_track(args)
        alphas = _parse_alphas(args.sweep_alpha) if args.sweep_alpha else [args.alpha]
        log_root = None if args.no_log else prepare_log_dir(args.log)
        sim = under(LockstepParams(controller=args.controller,
                                   camera=CameraParams(rate_hz=args.camera_rate),
                                   floor=chosen_floor(args),
                                   max_time_s=args.max_time, seed=args.seed,
                                   precision_landing=args.precision_landing), args.condition)
        rows: list[tuple[str, Metrics]] = []
        for alpha in alphas:
            log_dir = log_root / f"alpha-{alpha}" if log_root and len(alphas) > 1 else log_root
            log_file = log_file_in(log_dir) if log_dir is not None else None
            rec = fly_preset(track, sim, args.preset, alpha, log_file=log_file, argv=sys.argv[1:])
            rows.append((f"alpha={alpha}" if alpha is not None else track.name,
                         compute_metrics(rec)))
            if args.out:
                out = args.out / f"alpha-{alpha}" if len(alphas) > 1 else args.out
                _write_outputs(out, rec)
    except _CONFIG_ERRORS as exc:
        print(f"simbridge fly: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        payload = [m.as_dict() | {"name": n} for n, m in rows]
        print(json.dumps(payload[0] if len(payload) == 1 else payload, indent=2))
    else:
        print(f"track {track.name}: {len(track.strips)} strips, {track.length_m:.2f} m; "
              f"preset {args.preset}, controller {args.controller}, seed {args.seed}, "
              f"condition {'+'.join(args.condition) or 'clean'}")
        print(format_table(rows))
        for n, m in rows:
            print(f"{n}: {m.sim_time_s:.1f} s simulated in {m.wall_time_s:.2f} s wall "
                  f"({m.real_time_factor:.0f}x real time)", file=sys.stderr)
    return 0 if all(m.success for _, m in rows) else 1


def _parse_alphas(text: str) -> list[float | None]:
    try:
        return [float(a) for a in text.split(",") if a.strip()]
    except ValueError:
        raise ValueError(f"--sweep-alpha wants numbers separated by commas, not {text!r}") from None


def _write_outputs(out: Path, rec: FlightRecord) -> None:
    from simbridge.lockstep.plots import plot_flight, write_trajectory_csv

    out.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(rec, out / "trajectory.csv")
    try:
        plot_flight(rec, out)
    except ImportError:
        log.warning("matplotlib is not installed: wrote %s/trajectory.csv but no plots "
                    "(pip install 'redline[plots]')", out)
