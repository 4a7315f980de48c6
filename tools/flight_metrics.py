#!/usr/bin/env python3
"""Print a flight's metrics from its flight log (DESIGN.md "Metrics": one definition).

    python tools/flight_metrics.py LOG [--track NAME_OR_CSV [--offset N,E] [--yaw DEG]] [--json]

LOG is a log folder or its flight.mcap. The path and landing errors need the track: lockstep
logs carry it; for a real flight pass --track (a built-in name or a CSV). Positions are the
autopilot's estimate as the companion received it (the telemetry), not ground truth.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from companion.flightlog import FlightLog, FlightLogError, read_flight_log
from companion.flightlog.series import FlightSeries, flight_series
from simbridge.cli.options import north_east_arg
from simbridge.lockstep.metrics import FlightRecord, compute_metrics
from simbridge.world.track import Track, TrackError, parse_track_csv, resolve_track


def add_track_arguments(ap: argparse.ArgumentParser) -> None:
    """--track, and where ``simbridge camera`` put it in the vehicle's frame (--offset, --yaw)."""
    ap.add_argument("--track", help="track for path/landing errors (built-in name or CSV); "
                                    "default: the one in the log, if any")
    ap.add_argument("--offset", metavar="N,E", type=north_east_arg, default=(0.0, 0.0),
                    help="local north,east (m) of the track's origin: the vehicle's position "
                    "when `simbridge camera` started, as its log says (default: 0,0)")
    ap.add_argument("--yaw", metavar="DEG", type=float, default=0.0,
                    help="the track's north axis, degrees clockwise from local north "
                    "(`simbridge camera --yaw`)")


def flight_track(flight: FlightLog, args: argparse.Namespace) -> Track | None:
    """The track of --track, else the one the log carries (lockstep), else None; placed in
    the vehicle's local frame by --offset and --yaw."""
    track = None
    if args.track:
        track = resolve_track(args.track)
    elif flight.track_csv:
        name = flight.metadata.get("redline.track", {}).get("name", "recorded")
        track = parse_track_csv(flight.track_csv, name, source=f"{flight.path} (redline.track)")
    if track is None or (args.offset == (0.0, 0.0) and args.yaw == 0.0):
        return track
    return track.placed(args.offset, math.radians(args.yaw))


def _pilot_failure(series: FlightSeries) -> str | None:
    for state, reason in zip(series.state, series.reason, strict=True):
        if reason and state in ("SAFE_LANDING", "LANDED"):
            return reason
    return None


def flight_record(flight: FlightLog, series: FlightSeries, track: Track) -> FlightRecord:
    """The log as simbridge's :class:`FlightRecord`, so the metrics are the simulator's."""
    td = series.touchdown()
    outcome = flight.outcome or {}
    failsafe = None
    code = outcome.get("code_name")
    if code not in (None, "OK"):  # a real flight that ended in trouble
        failsafe = f"{code}: {outcome.get('message')}"
    return FlightRecord(
        track=track, t_s=series.t_s, position_ned_m=series.position_ned_m,
        velocity_ned_m_s=series.velocity_ned_m_s, setpoint_ned_m=series.setpoint_ned_m,
        state=series.state, following=series.following, takeoff_s=0.0,
        touchdown_s=td[0] if td else None, touchdown_ne_m=(td[1], td[2]) if td else None,
        failsafe=failsafe, pilot_failure=_pilot_failure(series), timed_out=td is None,
        sim_time_s=flight.duration_s, wall_time_s=math.nan, frames=len(series.frame_t_s))


def _time_in_state(series: FlightSeries) -> dict[str, float]:
    out: dict[str, float] = {}
    if len(series.t_s) > 1:
        dt = np.diff(series.t_s, append=series.t_s[-1])
        for st, d in zip(series.state, dt, strict=True):
            out[st] = round(out.get(st, 0.0) + float(d), 3)
    return out


def flight_metrics(flight: FlightLog, track: Track | None) -> dict[str, Any]:
    """Every metric the log supports (path and landing errors only with a track)."""
    series = flight_series(flight)
    td = series.touchdown()
    follow_frames = np.isin(np.searchsorted(series.t_s, series.frame_t_s, side="right") - 1,
                            np.flatnonzero(series.following))
    period = np.diff(series.t_s)
    out: dict[str, Any] = {
        "log": str(flight.path),
        "source": flight.flight.get("source"),
        "truncated": flight.truncated,
        "duration_s": round(flight.duration_s, 3),
        "mission_time_s": round(td[0], 3) if td else None,
        "touchdown_ne_m": [round(td[1], 4), round(td[2], 4)] if td else None,
        "final_state": series.state[-1] if series.state else None,
        "pilot_failure": _pilot_failure(series),
        "frames": len(series.frame_t_s),
        "steps": len(series.t_s),
        "planner_period_mean_s": float(period.mean()) if period.size else None,
        "planner_period_max_s": float(period.max()) if period.size else None,
        "vtp_found_while_following": (float(series.flag_vtp[follow_frames].mean())
                                      if follow_frames.any() else None),
        "vtp_e_y_px_rms_following": (
            float(np.sqrt(np.nanmean(series.error_px[follow_frames, 1] ** 2)))
            if follow_frames.any() and series.flag_vtp[follow_frames].any() else None),
        "marker_frames": int(series.flag_marker.sum()),
        "time_in_state_s": _time_in_state(series),
        "outcome": flight.outcome,
    }
    if track is not None:
        m = compute_metrics(flight_record(flight, series, track))
        out["track"] = track.name
        out.update({k: m.as_dict()[k] for k in (
            "success", "failure", "path_error_mean_m", "path_error_rms_m", "path_error_max_m",
            "landing_error_m")})
    return out


def format_metrics(m: dict[str, Any]) -> str:
    lines = [f"flight log {m['log']} ({m['source']})"]
    if m["truncated"]:
        lines.append(f"  cut short: {m['truncated']}")
    skip = {"log", "source", "truncated", "time_in_state_s", "outcome"}
    for key, value in m.items():
        if key in skip:
            continue
        text = f"{value:.4f}" if isinstance(value, float) else str(value)
        lines.append(f"  {key:<32}{text}")
    for state, t in m["time_in_state_s"].items():
        lines.append(f"  {'t in ' + state + ' [s]':<32}{t:.2f}")
    if m["outcome"] and "message" in m["outcome"]:
        lines.append(f"  {'outcome':<32}{m['outcome'].get('code_name')}: "
                     f"{m['outcome']['message']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0],
                                 epilog="exit codes: 0 printed, 2 bad log or track")
    ap.add_argument("log", help="flight log folder or .mcap file")
    add_track_arguments(ap)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    try:
        flight = read_flight_log(args.log)
        metrics = flight_metrics(flight, flight_track(flight, args))
    except (FlightLogError, TrackError) as exc:
        print(f"flight_metrics: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(metrics, indent=2) if args.json else format_metrics(metrics))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
